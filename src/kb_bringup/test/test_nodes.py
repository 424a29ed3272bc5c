"""Each node alone, ros2-run style: usable defaults, parameter services, strict parameter files."""
import contextlib
import signal
import threading
import time

import pytest
import rclpy

from node_procs import CONFIG, wait_for
from kb_ros2cli.api.lifecycle_client import LifecycleClient
from kb_ros2cli.api.param_client import ParamClient, ParamError
from kb_suite.suite import NODES

pytestmark = pytest.mark.process

rclpy_ready = pytest.mark.usefixtures("ros_env")
# Limits that only a stuck node reaches on a loaded 2-core machine (none is a speed requirement): a
# node's start (`time nice -n 19 force_filter --help`, its imports alone, takes a few s of CPU and can
# take several times that in wall time beside other work) and one service call (a reply can be lost
# while the node matches a new client: ParamClient asks again).
STARTUP_S = 120.0
SERVICE_S = 30.0


@pytest.fixture
def client(ros_env):
    rclpy.init()
    node = rclpy.create_node("test_param_client")
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    yield ParamClient(node, executor, timeout=2.0)
    node.destroy_node()
    rclpy.shutdown()


@pytest.fixture
def lifecycle(client):
    return LifecycleClient(client.node, client.executor, timeout=SERVICE_S)


def dump_when_up(client, name, proc):
    def attempt():
        assert proc.poll() is None, proc.communicate()[1]
        try:
            return client.dump(name)
        except ParamError:
            return None
    return wait_for(attempt, STARTUP_S, f"{name} to answer its parameter services")


@pytest.mark.parametrize("node", NODES, ids=lambda n: n.name)
def test_every_node_starts_alone_with_defaults_and_ends_on_sigint(procs, client, node):
    proc = procs.node("ros2run", node.package, node.executable)
    params = dump_when_up(client, node.name, proc)
    assert {p.name for p in node.specs} <= set(params)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(10) == 0


def test_the_paper_file_is_accepted_and_a_set_is_validated(procs, client):
    proc = procs.node("ros2run", "kb_force_control", "adaptive_force_controller", "--ros-args", "--params-file",
                      CONFIG / "paper.yaml")
    params = dump_when_up(client, "adaptive_force_controller", proc)
    assert params["k"] == 0.5 and params["regressor"] == "reference"
    client.set("/adaptive_force_controller", "k", 0.8)
    assert client.get("adaptive_force_controller", ["k"])["k"] == 0.8
    with pytest.raises(ParamError, match="refused k=-2.0: .*out of range"):
        client.set("adaptive_force_controller", "k", -2.0)
    with pytest.raises(ParamError, match="refused L1=nan"):
        client.set("adaptive_force_controller", "L1", float("nan"))
    with pytest.raises(ParamError, match="read-only|read only"):
        client.set("adaptive_force_controller", "control_rate", 500.0)
    assert client.get("adaptive_force_controller", ["k", "L1"]) == {"k": 0.8, "L1": 0.2}
    client.set("adaptive_force_controller", "theta_max", [2.0, 20.0, 300.0])  # a double array, live
    assert list(client.get("adaptive_force_controller", ["theta_max"])["theta_max"]) == [2.0, 20.0, 300.0]
    with pytest.raises(ParamError, match="theta_min must be below theta_max"):
        client.set("adaptive_force_controller", "theta_max", [-5.0, 20.0, 300.0])
    with pytest.raises(ParamError, match="has no parameter"):
        client.get("adaptive_force_controller", ["k_typo"])


def test_the_plants_duration_cannot_change_during_a_run(procs, client):
    """kb_run checks the run against its planned duration: a live change would make the plant stop
    early and the runner blame the controller."""
    proc = procs.node("ros2run", "kb_tissue_sim", "d2m2_plant", "--ros-args", "-p", "duration:=2.0")
    assert dump_when_up(client, "d2m2_plant", proc)["duration"] == 2.0
    with pytest.raises(ParamError, match="read-only|read only"):
        client.set("d2m2_plant", "duration", 0.5)
    assert client.get("d2m2_plant", ["duration"]) == {"duration": 2.0}


# One case per layer of the node's checks (the file, its parameters, the rules across them): each
# file or value error itself is kb_common's and kb_force_control's unit tests' (test_parameters.py,
# test_controller_config.py).
@pytest.mark.parametrize("text, message", [
    ("adaptive_force_controller:\n  ros__parameters:\n    k_typo: 1.0\n", "unknown parameter(s) for node "
     "adaptive_force_controller: k_typo (parameter file: {path})"),
    ("adaptive_force_controller:\n  ros__parameters:\n    theta_hat_0: [1.0, 2.0]\n", "theta_hat_0 must have 3"),
    ("adaptive_force_controller: [not, a, mapping\n", "parameter file {path} is not valid YAML"),
])
def test_a_bad_parameter_file_stops_the_node_with_a_clear_error(procs, tmp_path, text, message):
    path = tmp_path / "params.yaml"
    path.write_text(text)
    proc = procs.node("adaptive_force_controller", "--ros-args", "--params-file", path)
    out, err = proc.communicate(timeout=STARTUP_S)
    assert proc.returncode == 2
    assert err.startswith("adaptive_force_controller: error:") and "Traceback" not in err
    assert message.format(path=path) in err


def test_an_unknown_command_line_parameter_stops_the_node(procs):
    proc = procs.node("force_filter", "--ros-args", "-p", "jerk_densty:=1.0")
    _, err = proc.communicate(timeout=STARTUP_S)
    assert proc.returncode == 2 and "jerk_densty (command line -p)" in err


def test_ros2run_lists_and_refuses(procs):
    listing = procs.run("ros2run", "kb_tissue_sim")
    assert listing.returncode == 0
    assert listing.stdout.split("\n")[:3] == ["kb_tissue_sim d2m2_plant", "kb_tissue_sim driver_emulator",
                                            "kb_tissue_sim tissue_sim"]
    missing = procs.run("ros2run", "kb_tissue_sim", "no_node")
    assert missing.returncode == 2 and "no executable 'no_node'" in missing.stderr
    unknown = procs.run("ros2run", "no_package")
    assert unknown.returncode == 2 and "package 'no_package' not found" in unknown.stderr


@pytest.mark.parametrize("executable", ["force_filter", "adaptive_force_controller"])
def test_managed_nodes_go_through_their_lifecycle(procs, client, lifecycle, executable):
    proc = procs.node("ros2run", "kb_force_control", executable, "--ros-args", "-p", "autostart:=false")
    dump_when_up(client, executable, proc)
    assert lifecycle.state(executable) == "unconfigured"
    lifecycle.change(executable, "configure")
    assert lifecycle.state(executable) == "inactive"
    lifecycle.change(executable, "activate")
    assert lifecycle.state(executable) == "active"
    with pytest.raises(ParamError, match="could not configure"):
        lifecycle.change(executable, "configure")  # not a transition from active
    lifecycle.change(executable, "deactivate")
    lifecycle.change(executable, "cleanup")
    assert lifecycle.state(executable) == "unconfigured"


def test_autostart_activates_a_node_started_alone(procs, client, lifecycle):
    proc = procs.node("ros2run", "kb_force_control", "force_filter")
    dump_when_up(client, "force_filter", proc)
    assert lifecycle.state("force_filter") == "active"


@contextlib.contextmanager
def served_by_hand(node, answer):
    """node's services served from a thread, not spun: answer(srv, request) is the reply to send, or
    None to drop it (as Fast DDS does with a reply to a client whose reply reader it has not matched
    yet); a request the node refuses by raising gets the default reply, as kb_common.lean answers."""
    stop = threading.Event()

    def serve():
        while not stop.is_set():
            taken = [(srv, *srv.handle.service_take_request(srv.srv_type.Request)) for srv in node.services]
            for srv, request, header in taken:
                if header is not None:
                    reply = answer(srv, request)
                    if reply is not None:
                        srv.send_response(reply, header)
            if all(header is None for _, _, header in taken):
                time.sleep(0.01)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()
        node.destroy_node()


def test_a_query_whose_reply_is_lost_is_asked_again(client):
    """A node whose first list_parameters request goes unanswered (a request or reply lost while
    discovery completes): the client asks again within its timeout and gets the answer."""
    from rcl_interfaces.msg import ListParametersResult
    from rcl_interfaces.srv import ListParameters

    node = rclpy.create_node("lossy", start_parameter_services=False)
    node.create_service(ListParameters, "/lossy/list_parameters", lambda request, response: response)
    taken = []

    def answer(srv, request):
        taken.append(request)
        return ListParameters.Response(result=ListParametersResult(names=["x"])) if len(taken) > 1 else None

    with served_by_hand(node, answer):
        client.timeout = 6.0
        assert client.list("lossy") == ["x"]
        assert len(taken) == 2


def test_a_transition_whose_reply_is_lost_is_asked_once_and_seen_in_the_state(client, lifecycle):
    """A managed node that configures but whose reply is lost (a new client on a loaded machine): the
    client sent configure again after 2 s, the node, inactive by then, refused it, and the client
    reported 'could not configure' (test_managed_nodes_go_through_their_lifecycle, kb_run's start).
    It asks once and reads the transition's outcome from the node's state."""
    from lifecycle_msgs.msg import Transition
    from rclpy.impl.implementation_singleton import rclpy_implementation
    from rclpy.lifecycle import LifecycleNode

    node = LifecycleNode("lossy_lifecycle")
    transitions = []

    def answer(srv, request):
        try:
            reply = srv.callback(request, srv.srv_type.Response())
        except rclpy_implementation.RCLError:  # not a transition from the node's state
            reply = srv.srv_type.Response()
        if srv.srv_name.endswith("/change_state"):
            transitions.append(request.transition.id)
            return reply if len(transitions) > 1 else None
        return reply

    with served_by_hand(node, answer):
        lifecycle.change("lossy_lifecycle", "configure")
        assert lifecycle.state("lossy_lifecycle") == "inactive"
        assert transitions == [Transition.TRANSITION_CONFIGURE]
        with pytest.raises(ParamError, match="could not configure .state: inactive"):
            lifecycle.change("lossy_lifecycle", "configure")  # refused, and said so


@pytest.mark.parametrize("executable", ["force_reference", "kb_composed"])
def test_an_argument_that_is_not_a_ros_argument_stops_the_node(procs, executable):
    proc = procs.node(executable, "--duration", "5", "--ros-args", "-p", "offset:=2.0")
    _, err = proc.communicate(timeout=STARTUP_S)
    assert proc.returncode == 2, err
    assert "unexpected argument(s) --duration 5: a node takes ROS arguments only" in err and "Traceback" not in err


@pytest.mark.parametrize("executable, says", [("force_reference", "force_reference: "),
                                              ("kb_composed", "every node of the suite in one process")])
def test_help_prints_the_usage_and_starts_nothing(procs, executable, says):
    proc = procs.node(executable, "--help")
    out, err = proc.communicate(timeout=STARTUP_S)
    assert proc.returncode == 0, err
    assert out.startswith(f"usage: {executable} [--ros-args") and says in out and "kb_param list" in out


@pytest.mark.parametrize("executable", ["adaptive_force_controller", "kb_composed"])
def test_a_p_value_the_params_file_shadows_is_named_and_composed_takes_any_nodes_parameter(procs, executable):
    """rcl can apply a node's own section of a file over -p; kb_composed's -p reaches every node
    that declares the name (duration: the plant only) instead of being refused by the others."""
    extra = ("-p", "duration:=30.0") if executable == "kb_composed" else ()
    proc = procs.node(executable, "--ros-args", "--params-file", CONFIG / "paper.yaml", "-p", "k:=0.7", *extra)
    lines = []
    wait_for(lambda: lines.append(proc.stderr.readline()) or "-p k:=0.7 is not used" in lines[-1]
             or proc.poll() is not None, STARTUP_S, "the warning")
    assert "the node runs with k = 0.5 from its parameter file" in lines[-1], "".join(lines)
    assert proc.poll() is None, "".join(lines) + proc.stderr.read()
    proc.send_signal(signal.SIGINT)
    assert proc.wait(30) == 0


def test_ctrl_c_while_a_node_starts_ends_it_with_status_0(procs):
    """rclpy's signal handler shuts the context down while the node's own shutdown runs: that
    race gave 'rcl_shutdown already called' as a traceback, exit 1 (about one start in five)."""
    for _ in range(6):
        proc = procs.node("adaptive_force_controller", "--ros-args", "--params-file", CONFIG / "paper.yaml",
                          "-p", "k:=0.7")
        first = proc.stderr.readline()  # the -p warning: the node is declaring its parameters
        proc.send_signal(signal.SIGINT)
        rest = proc.stderr.read()
        assert proc.wait(30) == 0, first + rest
        assert "Traceback" not in rest
