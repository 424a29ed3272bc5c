"""kb_param and kb_topic (ros2 param / ros2 topic of this suite) against real running nodes."""
from __future__ import annotations

import math
import re
import signal
import subprocess

import pytest
import yaml

from bag_io import custom_data
from cli_calls import settled, start_controller
from sim_clock import clock  # noqa: F401 - the fixture: /clock from this test, 1 ms of sim time per tick
from node_procs import BIN, next_domain, wait_for
from kb_ros2cli.verb import param as param_cli

CTRL = "adaptive_force_controller"


def kb(procs, tool, *args, timeout=30.0):
    return procs.run(tool, *args, timeout=timeout)


def kb_parallel(procs, *argvs, tool="kb_param", timeout=60.0):
    """Run several CLI calls at once; their CompletedProcess in the order given."""
    started = [procs.start([BIN / tool, *argv]) for argv in argvs]
    results = []
    for proc in started:
        out, err = proc.communicate(timeout=timeout)
        results.append(subprocess.CompletedProcess(proc.args, proc.returncode, out, err))
    return results


def ok(result):
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    return result.stdout


def error(result, *fragments):
    """Exit 1 with one line `kb_...: error: ...` (DDS may add its own log lines on stderr)."""
    assert result.returncode == 1, (result.stdout, result.stderr)
    assert "Traceback" not in result.stderr, result.stderr
    ours = [line for line in result.stderr.splitlines() if line.startswith(("kb_param:", "kb_topic:", "kb_lifecycle:"))]
    assert len(ours) == 1 and re.match(r"kb_(param|topic|lifecycle): error: ", ours[0]), result.stderr
    for fragment in fragments:
        assert fragment in ours[0], result.stderr
    return ours[0]


@pytest.mark.process
def test_param_list_get_set_describe(procs):
    _, listing = start_controller(procs)
    names = listing.split()
    assert {"k", "a", "L1", "L2", "L3", "theta_hat_0", "regressor", "control_rate", "use_sim_time"} <= set(names)

    # Independent calls run side by side: each one's cost is mostly discovery, not CPU.
    (slash, k, theta, negative, read_only, wrong_type, get_typo, set_typo, describe_k,
     describe_rate) = kb_parallel(procs, ["list", "/" + CTRL], ["get", CTRL, "k"],
                                  ["get", "/" + CTRL, "theta_hat_0", "--hide-type"], ["set", CTRL, "k", "-1.0"],
                                  ["set", CTRL, "control_rate", "500"], ["set", CTRL, "k", "fast"],
                                  ["get", CTRL, "k_typo"], ["set", CTRL, "k_typo", "1.0"], ["describe", CTRL, "k"],
                                  ["describe", CTRL, "control_rate"])
    assert ok(slash).split() == names  # with the leading slash too
    assert ok(k) == "Double value is: 0.5\n"
    assert ok(theta) == "[0.04, 0.5, 50.0]\n"
    error(negative, f"/{CTRL} refused k=-1.0", "out of range")
    error(read_only, "read-only")
    error(wrong_type, "refused k='fast'", "type")
    error(get_typo, f"node /{CTRL} has no parameter k_typo")
    error(set_typo, "has no parameter k_typo")
    described = ok(describe_k)
    assert "Type: Double" in described and "Min value: 0.0" in described and "Max value: 100.0" in described
    assert "Read only: true" in ok(describe_rate)

    assert ok(kb(procs, "kb_param", "set", "/" + CTRL, "k", "0.8")) == "Set parameter successful\n"
    k, regressor = kb_parallel(procs, ["get", CTRL, "k", "--hide-type"], ["set", CTRL, "regressor", "sliding"])
    assert ok(k) == "0.8\n" and ok(regressor) == "Set parameter successful\n"
    assert ok(kb(procs, "kb_param", "set", CTRL, "k", "1")) == "Set parameter successful\n"  # an int for a double
    k, regressor, bad = kb_parallel(procs, ["get", CTRL, "k"], ["get", CTRL, "regressor"],
                                    ["set", CTRL, "regressor", "other"])
    assert ok(k) == "Double value is: 1.0\n" and ok(regressor) == "String value is: sliding\n"
    error(bad, "not one of")


@pytest.mark.process
def test_a_dump_starts_a_second_node_with_the_same_parameters(procs, tmp_path):
    start_controller(procs)
    ok(kb(procs, "kb_param", "set", CTRL, "k", "0.8"))  # 2 tripped the robot's speed guard at the start of the run below
    ok(kb(procs, "kb_param", "set", CTRL, "L3", "2.5"))
    path = tmp_path / "dump.yaml"
    ok(kb(procs, "kb_param", "dump", CTRL, "--output", path))
    printed = ok(kb(procs, "kb_param", "dump", "/" + CTRL))
    assert printed == path.read_text()
    doc = yaml.safe_load(printed)
    params = doc[f"/{CTRL}"]["ros__parameters"]
    assert params["k"] == 0.8 and params["L3"] == 2.5 and params["theta_hat_0"] == [0.04, 0.5, 50.0]
    assert "start_type_description_service" not in params and "use_sim_time" in params

    # The same node name in a domain of its own, started from the dump.
    other = dict(procs.env, ROS_DOMAIN_ID=next_domain())
    second, _ = start_controller(procs, "--ros-args", "--params-file", path, env=other)
    dump2 = procs.start([BIN / "kb_param", "dump", CTRL, "--timeout", "20"], env=other)
    out, err = dump2.communicate(timeout=30)
    assert dump2.returncode == 0, err
    again = yaml.safe_load(out)[f"/{CTRL}"]["ros__parameters"]
    assert again == params, {k: (params.get(k), again.get(k)) for k in set(params) | set(again)
                             if params.get(k) != again.get(k)}
    assert second.poll() is None

    # ... and is a scenario for kb_run: tune live, dump, run again.
    run = procs.run("kb_run", "--scenario", path, "--engine", "inprocess", "--duration", "0.1", "--bag", tmp_path / "b")
    assert run.returncode == 0, run.stderr
    assert custom_data(tmp_path / "b")["kb.parameters"][CTRL]["k"] == 0.8
    path.write_text(printed.replace("use_sim_time: false", "use_sim_time: true"))
    run = procs.run("kb_run", "--scenario", path, "--engine", "inprocess", "--duration", "0.1", "--bag", tmp_path / "c")
    assert run.returncode == 2 and "use_sim_time=True is not supported" in run.stderr, run.stderr


@pytest.mark.process
def test_a_node_or_topic_that_is_not_there_is_an_error_within_the_timeout(procs, capsys):
    calls = [procs.start([BIN / "kb_param", "get", "nobody", "k", "--timeout", "2"]),
             procs.start([BIN / "kb_param", "dump", "/nobody", "--timeout", "1"]),
             procs.start([BIN / "kb_topic", "echo", "/nothing", "--timeout", "1"]),
             procs.start([BIN / "kb_topic", "hz", "/nothing", "--timeout", "1"])]
    # main(argv) in this process too: a context of its own, the status returned.
    assert param_cli.main(["list", "/nobody", "--timeout", "1"]) == 1
    err = capsys.readouterr().err
    assert err == "kb_param: error: node /nobody does not answer (no service /nobody/list_parameters)\n"
    get, dump, echo, hz = [subprocess.CompletedProcess(p.args, p.wait(30), *p.communicate()) for p in calls]
    error(get, "node /nobody does not answer")
    error(dump, "node /nobody does not answer")
    error(echo, "topic /nothing does not exist (no publisher) within 1 s")
    error(hz, "topic /nothing")


def fd(t: float) -> float:
    """Fd(t) of force_reference with its defaults (eq. 26): 3.0 N at t = 0."""
    return 3.0 + 1.2 * math.sin(1.5 * t) + 0.5 * math.sin(t) + 0.8 * math.sin(2.0 * t)


@pytest.mark.process
def test_topic_list_echo_hz_on_a_running_node(procs, clock):
    reference = procs.node("ros2run", "kb_force_control", "force_reference")
    # Up first (its imports take seconds on a busy machine): a list must not run before it exists.
    settled(procs, (["kb_param", "list", "force_reference", "--timeout", "20"], lambda out: "offset" in out.split(),
                    "force_reference's parameters"), timeout=120.0)
    # Independent looks at the running system, side by side (each one's cost is mostly discovery;
    # some participants are found only at Fast DDS's next announcement, 3 s: hence --wait 3.5); the
    # listings are polled until they show every topic.
    echo, clock3 = kb_parallel(procs, ["echo", "/force_reference", "--once", "--timeout", "20"],
                               ["echo", "/clock", "-n", "3"], tool="kb_topic")
    topics = {"/clock", "/force_reference", "/force_reference/rate", "/force_reference/accel"}
    typed, plain = settled(
        procs, (["kb_topic", "list", "-t", "--wait", "3.5"],
                lambda out: {line.split()[0] for line in out.splitlines() if line} >= topics, f"all of {topics}"),
        (["kb_topic", "list", "--wait", "3.5"], lambda out: set(out.split()) >= topics, f"all of {topics}"))

    text = ok(echo)
    assert text.endswith("\n---\n") and text.count("---") == 1
    body = yaml.safe_load(text.split("---")[0])
    stamp = body["header"]["stamp"]
    t = stamp["sec"] + stamp["nanosec"] * 1e-9
    assert t < 10.0  # the oldest message the transient-local publisher keeps: t = 0 unless CI is very slow
    assert body["wrench"]["force"]["z"] == pytest.approx(fd(t))
    if t == 0.0:
        assert re.search(r"^  force:\n    x: 0\.0\n    y: 0\.0\n    z: 3\.0$", text, re.M)  # Fd(0) = 3.0 N

    ticks = [int(sec) * 1000 + int(ns) / 1e6 for sec, ns in re.findall(r"^clock:\n  sec: (\d+)\n  nanosec: (\d+)$",
                                                                        ok(clock3), re.M)]
    assert ok(clock3).count("---\n") == 3 and len(ticks) == 3  # whenever echo joined: later ticks, 1 ms apart
    assert all(t == int(t) for t in ticks) and ticks == sorted(ticks), ticks

    assert "/force_reference [geometry_msgs/msg/WrenchStamped]" in ok(typed).splitlines()
    assert "/clock [rosgraph_msgs/msg/Clock]" in ok(typed).splitlines()
    assert {"/clock", "/force_reference", "/force_reference/rate", "/force_reference/accel"} <= set(ok(plain).split())

    rates = ok(kb(procs, "kb_topic", "hz", "/force_reference", "-n", "50"))  # alone: rates are wall time
    wall = re.search(r"average rate: ([\d.]+) \(wall time", rates)
    stamps = re.search(r"average rate: ([\d.]+) \(header stamps", rates)
    assert wall and 20.0 < float(wall.group(1)) < 1000.0, rates  # ~100 Hz, loosely: CI machines are noisy
    assert stamps and float(stamps.group(1)) == pytest.approx(1000.0, rel=1e-3), rates  # 1 ms sim time per tick
    assert "window: 49" in rates
    assert reference.poll() is None


@pytest.mark.process
@pytest.mark.parametrize("inherited", [signal.SIG_DFL, signal.SIG_IGN], ids=["sigint-default", "sigint-ignored"])
def test_ctrl_c_ends_the_topic_tools_quietly(procs, clock, inherited):
    # SIG_IGN: as a background job of a non-interactive shell starts it (CI)
    hz = procs.start([BIN / "kb_topic", "hz", "/clock"], preexec_fn=lambda: signal.signal(signal.SIGINT, inherited))
    first = wait_for(lambda: hz.stdout.readline(), 20.0, "kb_topic hz to print a rate")
    assert first.startswith("average rate:")
    hz.send_signal(signal.SIGINT)
    out, err = hz.communicate(timeout=10)
    assert hz.returncode == 0 and "Traceback" not in err, err


@pytest.mark.unit
def test_echo_prints_a_single_byte_field_as_its_number():
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    from kb_ros2cli.api.messages import message_text
    msg = DiagnosticArray(status=[DiagnosticStatus(level=DiagnosticStatus.ERROR, name="n", message="m")])
    status = yaml.safe_load(message_text(msg))["status"][0]
    assert status["level"] == 2 and status["name"] == "n"


@pytest.mark.process
def test_kb_lifecycle_gets_and_sets_a_managed_nodes_state(procs):
    start_controller(procs)  # autostart: configured and activated
    assert ok(kb(procs, "kb_lifecycle", "get", CTRL)) == "active\n"
    assert ok(kb(procs, "kb_lifecycle", "set", "/" + CTRL, "deactivate")) == "Transitioning successful\n"
    assert ok(kb(procs, "kb_lifecycle", "get", CTRL)) == "inactive\n"
    error(kb(procs, "kb_lifecycle", "set", CTRL, "deactivate"), f"/{CTRL} could not deactivate (state: inactive)")
    assert ok(kb(procs, "kb_lifecycle", "set", CTRL, "shutdown")) == "Transitioning successful\n"  # from inactive
    assert ok(kb(procs, "kb_lifecycle", "get", CTRL)) == "finalized\n"
    error(kb(procs, "kb_lifecycle", "get", "d2m2_plant", "--timeout", "1"), "does not answer",
          "the managed nodes are force_filter, adaptive_force_controller")
    bad = kb(procs, "kb_lifecycle", "set", CTRL, "explode")
    assert bad.returncode == 2 and "invalid choice: 'explode'" in bad.stderr
    for tool, *args in (("kb_lifecycle", "get", CTRL), ("kb_param", "list", CTRL), ("kb_topic", "echo", "/clock")):
        bad = kb(procs, tool, *args, "--timeout", "nan")
        assert bad.returncode == 2 and "--timeout must be a positive number of seconds" in bad.stderr
