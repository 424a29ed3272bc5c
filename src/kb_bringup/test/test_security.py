"""Another participant on the ROS graph cannot move the robot past the hard limit, loosen a
limit or clear a safe stop; it is named by kb_run, on /diagnostics and in the bag."""
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from analysis_cli import cli
from bag_io import read_topics
from cli_calls import parallel, start_controller
from node_procs import ROOT, wait_for
from kb_common import topics
from kb_common.publishers import UNKNOWN, UNNAMED_S, Publisher, PublisherWatch, participant, prefix_pid

HOSTILE = ROOT / "testing" / "hostile_node.py"
SQUATTER = ROOT / "testing" / "squatter_node.py"
HOSTILE_PROTOCOL = ROOT / "testing" / "hostile_protocol.py"
HARD_LIMIT = 8.5  # N (docs/SAFETY.md: the robot guard's 8.2 N and its margin)


@pytest.mark.unit
def test_a_publisher_of_another_node_or_a_second_one_under_the_suites_name_is_foreign():
    watch = PublisherWatch((topics.WRENCH_COMMAND, topics.CONTACT_WRENCH))
    own = Publisher(topics.CONTROLLER, "/", "aa01")
    assert watch.check(topics.WRENCH_COMMAND, [own], 0.0) == []
    found = watch.check(topics.WRENCH_COMMAND, [own, Publisher("hostile", "/", "bb02")], 0.1)
    assert [f.describe() for f in found] == [
        "/d2m2/wrench_command from node /hostile (gid bb02): not /adaptive_force_controller, the suite's "
        "publisher of this topic"]
    impostor = Publisher(topics.CONTROLLER, "/", "cc03")  # the suite's name, another endpoint
    found = watch.check(topics.WRENCH_COMMAND, [own, impostor, Publisher("hostile", "/", "bb02")], 0.2)
    assert len(found) == 1 and "a second publisher named /adaptive_force_controller" in found[0].why
    assert watch.check(topics.CONTACT_WRENCH, [Publisher("tissue_sim", "/ns", "dd04")], 0.3)[0].publisher.gid == "dd04"
    assert len(watch.foreign) == 3  # each reported once, all remembered


@pytest.mark.unit
def test_a_publisher_the_graph_cannot_name_is_foreign_only_if_it_stays_unnamed():
    """Discovery names an endpoint's node a moment after the endpoint (seen in every node run); a
    plain DDS participant is never named."""
    watch = PublisherWatch((topics.WRENCH_RAW,))
    unnamed = Publisher(UNKNOWN, "_NODE_NAMESPACE_UNKNOWN_", "aa" * 12 + "ee05")
    assert watch.check(topics.WRENCH_RAW, [unnamed], 10.0) == []
    assert watch.check(topics.WRENCH_RAW, [Publisher("tissue_sim", "/", "aa" * 12 + "ee05")], 10.5) == []  # named
    stranger = Publisher(UNKNOWN, "_NODE_NAMESPACE_UNKNOWN_", "bb" * 12 + "ff06")
    assert watch.check(topics.WRENCH_RAW, [stranger], 10.5) == []
    found = watch.check(topics.WRENCH_RAW, [stranger], 10.5 + UNNAMED_S + 0.01)
    assert len(found) == 1 and "no ROS node known to the graph" in found[0].why
    # an endpoint of a process that hosts a suite node (the same GUID prefix) waits for its name
    watch = PublisherWatch((topics.WRENCH_FILTERED, topics.WRENCH_RATE))
    prefix = "010f78fdd0700a9300000000"
    assert watch.check(topics.WRENCH_FILTERED, [Publisher("force_filter", "/", prefix + "00001e03")], 0.0) == []
    assert watch.check(topics.WRENCH_RATE, [Publisher(UNKNOWN, "?", prefix + "00001f03")], 3 * UNNAMED_S) == []


@pytest.mark.unit
def test_an_unnamed_publisher_of_a_process_that_is_not_the_suites_gets_no_grace():
    """A publisher whose node is "_NODE_NAME_UNKNOWN_" had UNNAMED_S of grace whatever its process:
    the PID in its GUID prefix (Fast DDS: bytes 4-5, little-endian) tells the suite's from others."""
    suite = "010f78fd" + (0x222B).to_bytes(2, "little").hex() + "3264" + "00000000"
    assert prefix_pid(suite) == 0x222B
    watch = PublisherWatch((topics.WRENCH_FILTERED,), pids=lambda: frozenset({0x222B, 77}))
    stranger = Publisher(UNKNOWN, "_NODE_NAMESPACE_UNKNOWN_", "010f78fd" + "3412" + "aaaa00000000" + "00001303")
    found = watch.check(topics.WRENCH_FILTERED, [stranger], 0.0)
    assert len(found) == 1 and "in a process that is not the suite's (pid 4660 mod 65536)" in found[0].why
    own = Publisher(UNKNOWN, "_NODE_NAMESPACE_UNKNOWN_", suite + "00001303")  # a suite process: waits
    assert watch.check(topics.WRENCH_FILTERED, [own], 1.0) == []
    assert watch.check(topics.WRENCH_FILTERED, [own], 2.0 + UNNAMED_S) != []
    assert PublisherWatch((topics.WRENCH_FILTERED,), pids=lambda: None).check(  # no list yet: the grace
        topics.WRENCH_FILTERED, [stranger], 0.0) == []


@pytest.mark.unit
def test_a_control_topic_has_the_suites_publishers_of_it_alone():
    watch = PublisherWatch((topics.RESEND, topics.RECORDED))
    suite = [Publisher(n, "/", f"aa{i:02d}") for i, n in enumerate(("d2m2_plant", "tissue_sim", "force_filter"))]
    assert watch.check(topics.RESEND, suite, 0.0) == []
    found = watch.check(topics.RESEND, suite + [Publisher("hostile", "/", "bb01")], 0.1)
    assert [f.why for f in found] == ["not one of the suite's publishers of this topic (/d2m2_plant, /tissue_sim, "
                                      "/force_filter, /force_reference, /adaptive_force_controller)"]
    assert "not /kb_recorder" in watch.check(topics.RECORDED, [Publisher("tissue_sim", "/", "aa01")], 0.2)[0].why


# How the suite names the hostile node's publisher: by its node name once the graph has it, or, when
# the watch sees the endpoint first, as an unnamed endpoint of a process that is not the run's
HOSTILE_NAMED = r" from node (/hostile|_NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_) \(gid "


def named(topic: str, text: str) -> bool:
    """Whether text names the hostile publisher of topic (a Foreign's description)."""
    return re.search(re.escape(topic) + HOSTILE_NAMED, text) is not None


def hostile_run(procs, tmp_path, topic, force_z, start, end, duration, env=None):
    hostile = procs.start([sys.executable, HOSTILE, topic, force_z, start, end], env=env or procs.env)
    bag = tmp_path / "bag"
    result = procs.run("kb_run", "--duration", duration, "--bag", bag, "--quiet")
    return result, bag, hostile


def plant_statuses(bag_topics):
    return [s for _, m in bag_topics["/diagnostics"] for s in m.status if s.name == "d2m2_plant"]


def values(status) -> dict:
    return {kv.key: kv.value for kv in status.values}


@pytest.mark.process
def test_a_forged_robot_command_that_wins_the_race_is_held_by_the_robots_guard_and_named(procs, tmp_path):
    """Finding 1: −500 N commands answered at once to each pose for t in [0.3, 0.6) s."""
    result, bag, hostile = hostile_run(procs, tmp_path, topics.WRENCH_COMMAND, -500.0, 0.3, 0.6, "1.0")
    assert result.returncode == 4, result.stderr
    assert named("foreign publisher(s) on the suite's topics: " + topics.WRENCH_COMMAND, result.stderr)
    recorded = read_topics(bag, {topics.CONTACT_WRENCH, topics.WRENCH_COMMAND, "/diagnostics"})
    fe = np.array([m.wrench.force.z for _, m in recorded[topics.CONTACT_WRENCH]])
    assert fe.max() <= HARD_LIMIT
    commands = [m.wrench.force.z for _, m in recorded[topics.WRENCH_COMMAND]]
    assert commands.count(-500.0) > 0  # the bag holds the forged commands beside the controller's
    last = values(plant_statuses(recorded)[-1])
    assert int(last["commands clipped"]) > 0  # the plant took forged ones for their periods: the hostile won
    assert "ROBOT GUARD STOP" in last["guard"]
    assert any(named(topics.WRENCH_COMMAND, v) for k, v in last.items() if k.startswith("foreign publisher"))
    hostile.terminate()
    assert int(hostile.communicate(timeout=10)[0].split()[-1]) > 0


@pytest.mark.process
def test_a_forged_filtered_force_stops_the_controller_naming_the_publisher(procs, tmp_path):
    """Finding 4: a filtered force of 0.5 N for t in [0.2, 0.8) s, a hop ahead of force_filter."""
    result, bag, _ = hostile_run(procs, tmp_path, topics.WRENCH_FILTERED, 0.5, 0.2, 0.8, "1.0")
    assert result.returncode == 4, result.stderr
    assert named(topics.WRENCH_FILTERED, result.stderr)
    recorded = read_topics(bag, {topics.CONTACT_WRENCH, topics.WRENCH_FILTERED, "/diagnostics"})
    assert max(m.wrench.force.z for _, m in recorded[topics.CONTACT_WRENCH]) <= HARD_LIMIT
    assert [m.wrench.force.z for _, m in recorded[topics.WRENCH_FILTERED]].count(0.5) > 0
    stops = [s.message for _, m in recorded["/diagnostics"] for s in m.status
             if s.name == topics.CONTROLLER and s.level == s.ERROR]
    assert stops and "SAFE STOP" in stops[-1] and named(topics.WRENCH_FILTERED, stops[-1].split("SAFE STOP")[1])


# A Fast DDS profile that sends the process's ROS discovery data to a partition no one reads: the
# graph never names its node ("_NODE_NAME_UNKNOWN_" for ever, as for a plain DDS participant).
UNNAMED_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="ros_discovery_info">
    <qos><partition><names><name>hidden</name></names></partition></qos>
  </data_writer>
</profiles>
"""


@pytest.mark.process
def test_a_forged_filtered_force_from_a_publisher_the_graph_cannot_name_is_named_at_once(procs, tmp_path):
    """An unnamed publisher had UNNAMED_S (5 s) of grace: forged messages went unflagged for 0.57 s
    of sim time. Its process is not the run's: no grace."""
    profile = tmp_path / "unnamed.xml"
    profile.write_text(UNNAMED_PROFILE)
    result, bag, hostile = hostile_run(procs, tmp_path, topics.WRENCH_FILTERED, 0.5, 0.2, 0.8, "1.0",
                                       env=dict(procs.env, FASTRTPS_DEFAULT_PROFILES_FILE=str(profile)))
    assert result.returncode == 4, result.stderr
    why = f"a publisher of no ROS node known to the graph, in a process that is not the suite's (pid " \
          f"{hostile.pid & 0xFFFF} mod 65536)"
    assert f"/force_sensor/wrench_filtered from node _NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_ (gid " \
           in result.stderr and why in result.stderr, result.stderr
    recorded = read_topics(bag, {topics.CONTACT_WRENCH, "/diagnostics"})
    assert max(m.wrench.force.z for _, m in recorded[topics.CONTACT_WRENCH]) <= HARD_LIMIT
    stops = [s.message for _, m in recorded["/diagnostics"] for s in m.status
             if s.name == topics.CONTROLLER and s.level == s.ERROR]
    assert stops and "SAFE STOP" in stops[-1] and why in stops[-1]


@pytest.fixture
def controller(procs):
    return start_controller(procs)


def kb_param(procs, *args):
    return procs.run("kb_param", *args, "--timeout", "20", timeout=60.0)


@pytest.mark.process
def test_safety_limits_cannot_be_loosened_live(procs, controller):
    """Finding 2: a live raise of a safety limit is refused with a reason; lowering is allowed."""
    ctrl = topics.CONTROLLER
    raised = (("force_limit", "100.0"), ("wrench_limit", "10000.0"), ("u_limit", "1000.0"))
    read_only = (("release_force", "0.1"), ("retract_speed", "0.5"), ("clearance", "0.0"),
                 ("guard_enabled", "false"), ("guard_threshold", "1e6"))
    results = parallel(procs, *(("kb_param", "set", ctrl, n, v, "--timeout", "20") for n, v in raised + read_only),
                       timeout=60.0)
    for (name, _), refused in zip(raised, results):
        assert refused.returncode == 1 and "would loosen a safety limit" in refused.stderr, (name, refused.stderr)
    for (name, _), refused in zip(read_only, results[len(raised):]):
        assert refused.returncode == 1 and "read-only" in refused.stderr.lower(), (name, refused.stderr)
    assert kb_param(procs, "set", ctrl, "force_limit", "7.0").returncode == 0
    back = kb_param(procs, "set", ctrl, "force_limit", "8.0")
    assert back.returncode != 0 and "(7.0 now)" in back.stderr


@pytest.mark.process
def test_the_reference_cannot_be_set_past_the_force_limit_live(procs):
    reference = procs.node("ros2run", "kb_force_control", "force_reference")
    wait_for(lambda: kb_param(procs, "get", "force_reference", "offset").returncode == 0, 60.0, "force_reference")
    refused = kb_param(procs, "set", "force_reference", "offset", "40.0")
    assert refused.returncode != 0 and "above force_limit 8 N minus the margin 1 N" in refused.stderr
    assert kb_param(procs, "set", "force_reference", "offset", "4.0").returncode == 0  # 4 + 2.5 <= 7
    assert kb_param(procs, "set", "force_reference", "offset", "4.6").returncode != 0
    assert reference.poll() is None


@pytest.mark.process
def test_the_safe_stop_stays_latched_through_cleanup_configure_and_activate(procs, controller):
    """Finding 3: deactivate (which latches the stop), cleanup, configure, activate: still the safe stop."""
    ctrl = topics.CONTROLLER
    for transition in ("deactivate", "cleanup", "configure", "activate"):
        changed = procs.run("kb_lifecycle", "set", ctrl, transition, "--timeout", "20", timeout=60.0)
        assert changed.returncode == 0, (transition, changed.stderr)
    state = procs.run("kb_lifecycle", "get", ctrl, "--timeout", "20", timeout=60.0)
    assert "active" in state.stdout

    def latched():
        echo = procs.run("kb_topic", "echo", "/diagnostics", "--once", "--timeout", "20", timeout=60.0)
        return "SAFE STOP since t = 0.000 s: controller deactivated (lifecycle) (latched for the run" in echo.stdout
    wait_for(latched, 60.0, "the controller's status after the transitions")


def keystore(root: Path, enclaves) -> Path:
    """A keystore's layout (sros2's) with empty files: enough for rcl to find each enclave."""
    for name in enclaves:
        enclave = root / "enclaves" / "kb" / name
        enclave.mkdir(parents=True)
        for f in ("identity_ca.cert.pem", "cert.pem", "key.pem", "permissions_ca.cert.pem", "governance.p7s",
                  "permissions.p7s"):
            (enclave / f).write_text("")
    return root


@pytest.mark.process
@pytest.mark.parametrize("enclaves", [("kb_run",), ()], ids=["enclave", "no-enclave"])
def test_dds_security_is_passed_to_every_process_and_unavailable_in_these_wheels(procs, tmp_path, enclaves):
    """Finding 5, measured: ROS_SECURITY_* reach kb_run and its nodes, each in its own enclave
    /kb/NAME; Fast DDS 2.14.5 of these wheels has no security libraries. One line, exit 1."""
    env = dict(procs.env, ROS_SECURITY_ENABLE="true", ROS_SECURITY_STRATEGY="Enforce",
               ROS_SECURITY_KEYSTORE=str(keystore(tmp_path / "keystore", enclaves)))
    proc = procs.start([Path(sys.executable).parent / "kb_run", "--duration", "0.1", "--bag", tmp_path / "bag"],
                       env=env)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 1 and "Traceback" not in err, err
    if enclaves:
        assert "This Fast DDS version doesn't have the security libraries" in err
    else:
        assert f"directory '{tmp_path}/keystore/enclaves/kb/kb_run' does not exist" in err


@pytest.mark.unit
def test_every_node_gets_its_own_enclave_when_security_is_on(monkeypatch, tmp_path):
    from kb_bringup.run_setup import node_argv
    from kb_suite.scenario import make_plan
    plan = make_plan("paper", "adaptive")
    monkeypatch.setenv("ROS_SECURITY_ENABLE", "true")
    assert node_argv("force_filter", plan, tmp_path / "o.yaml")[-2:] == ["--enclave", "/kb/force_filter"]
    monkeypatch.setenv("ROS_SECURITY_ENABLE", "false")
    assert "--enclave" not in node_argv("force_filter", plan, tmp_path / "o.yaml")


def squatter(procs, name, *after):
    proc = procs.start([sys.executable, SQUATTER, name, *map(str, after)])
    if not after:
        assert proc.stdout.readline().strip() == "up", proc.communicate()[1]
    return proc


@pytest.mark.process
@pytest.mark.parametrize("engine", ["nodes", "composed"])
def test_a_suite_node_name_already_taken_refuses_the_start(procs, tmp_path, engine):
    """An idle node named /adaptive_force_controller before kb_run: the run went on, and kb_param set
    was answered by the squatter (a raised force_limit in the record, "Safety: clean")."""
    squatter(procs, topics.CONTROLLER)
    result = procs.run("kb_run", "--engine", engine, "--duration", "0.1", "--bag", tmp_path / "bag", "--quiet")
    assert result.returncode == 4, result.stderr
    line = next(l for l in result.stderr.splitlines() if l.startswith("kb_run: error:"))
    assert "server of /adaptive_force_controller/get_parameters" in line, result.stderr  # and its name, once known
    assert "Traceback" not in result.stderr
    if "during the run" not in line:  # discovered before the start (on a loaded machine discovery may come later:
        # then the run watch names the squatter and ends the run, exit 4, as checked above)
        assert line.startswith("kb_run: error: refusing to start") and "ROS_DOMAIN_ID" in line, result.stderr
        assert not (tmp_path / "bag").exists()  # the loop never started


LISTENER = """import rclpy
from geometry_msgs.msg import WrenchStamped
rclpy.init()
node = rclpy.create_node("listener")
node.create_subscription(WrenchStamped, "/d2m2/wrench_command", print, 10)
print("up", flush=True)
rclpy.spin(node)
"""


@pytest.mark.process
def test_an_endpoint_of_a_loop_topic_before_the_start_refuses_it(procs, tmp_path):
    listener = procs.start([sys.executable, "-c", LISTENER])
    assert listener.stdout.readline().strip() == "up"
    result = procs.run("kb_run", "--duration", "0.1", "--bag", tmp_path / "bag", "--quiet")
    assert result.returncode == 4 and "1 endpoint(s) of /d2m2/wrench_command" in result.stderr, result.stderr


@pytest.mark.process
def test_a_squatter_during_the_run_is_named_and_ends_it(procs, tmp_path):
    """A second node named /force_filter once the run has started: its parameter services answer beside
    the suite's (kb_param reaches either)."""
    squatter(procs, "force_filter", "kb_recorder", 1.0)  # 1 s after the recorder: in the loop, on most machines
    result = procs.run("kb_run", "--duration", "2.0", "--bag", tmp_path / "bag", "--quiet")
    assert result.returncode == 4, result.stderr
    assert "Traceback" not in result.stderr
    if "refusing to start the loop" in result.stderr:  # the squatter came up before the loop's last check
        assert "a node named /force_filter" in result.stderr, result.stderr
        return
    assert "kb_run: error: another participant took the suite's names during the run: a second node named " \
           "/force_filter" in result.stderr and "the run ends" in result.stderr, result.stderr
    recorded = read_topics(tmp_path / "bag", {topics.CONTACT_WRENCH, topics.DIAGNOSTICS})
    # a squatter seen before the first contact ends the run with no contact force recorded
    assert max((m.wrench.force.z for _, m in recorded.get(topics.CONTACT_WRENCH, [])), default=0.0) <= HARD_LIMIT
    runner = [values(s) for _, m in recorded[topics.DIAGNOSTICS] for s in m.status if s.name == topics.RUNNER]
    assert runner and runner[0]["squatter 1"] == "a second node named /force_filter", recorded  # in the record
    analysis = cli(str(tmp_path / "bag"), "--out", str(tmp_path / "analysis"))
    if not recorded.get(topics.CONTACT_WRENCH):  # before the loop's first period: no run to analyse
        assert analysis.returncode == 2 and "has no messages" in analysis.stderr, analysis.stderr
        return
    assert "Safety: NOT CLEAN: squatter: a second node named /force_filter" in \
        (tmp_path / "analysis" / "report.md").read_text(), analysis.stderr


@pytest.fixture(scope="module")
def protocol_attack(tmp_path_factory):
    """One run of 1 s beside hostile_protocol.py: forged ready announcements until the start, then
    three forged re-send requests per node and a forged recorder progress each period."""
    from node_procs import Procs, next_domain
    import os
    env = dict(os.environ, ROS_DOMAIN_ID=next_domain(), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    procs, bag = Procs(env), tmp_path_factory.mktemp("protocol") / "bag"
    try:
        hostile = procs.start([sys.executable, HOSTILE_PROTOCOL])
        result = procs.run("kb_run", "--duration", "1.0", "--bag", bag, "--quiet")
        hostile.send_signal(2)
        sent = hostile.communicate(timeout=30)[0].split()
        yield result, bag, dict(zip(sent[::2], map(int, sent[1::2]))), hostile.pid
    finally:
        procs.end_all()


@pytest.mark.process
def test_the_lock_step_topics_are_watched_and_forged_messages_are_named(protocol_attack):
    result, _, sent, pid = protocol_attack
    assert result.returncode == 4, result.stderr
    assert min(sent.values()) > 0, sent
    for topic in (topics.READY, topics.RESEND, topics.RECORDED):
        assert f"{topic} from node /hostile (gid " in result.stderr, (topic, result.stderr)
        assert f"{topic}: a message without the run's token" in result.stderr or topic == topics.READY
    gid = result.stderr.split(f"{topics.RESEND} from node /hostile (gid ")[1].split(")")[0]
    assert prefix_pid(participant(gid)) == pid & 0xFFFF  # the PID in the GUID prefix


@pytest.mark.process
def test_forged_protocol_messages_neither_move_nor_slow_the_loop(protocol_attack):
    result, bag, sent, _ = protocol_attack
    assert "lock-step broken" not in result.stderr and "stalled" not in result.stderr, result.stderr
    recorded = read_topics(bag, {topics.CONTACT_WRENCH, "/diagnostics", topics.CLOCK})
    assert len(recorded[topics.CLOCK]) == 1000  # every period, once: none lost to a recorder left behind
    assert max(m.wrench.force.z for _, m in recorded[topics.CONTACT_WRENCH]) <= HARD_LIMIT
    last = {s.name: values(s) for _, m in recorded["/diagnostics"] for s in m.status}
    assert int(last["d2m2_plant"]["forged recorder progress"]) > 0
    forged = sum(int(v.get("forged re-send requests", 0)) for v in last.values())
    assert forged > 0 and all(int(v.get("periods re-sent", 0)) < 10 for v in last.values()), last


TWO_RUNS = """import sys
from kb_bringup import run
codes = [run.main(['--engine', engine, '--duration', '0.1', '--bag', f'{sys.argv[1]}/{i}', '--quiet'])
         for i, engine in enumerate(('composed', 'composed', 'nodes'))]
print('codes', codes)
"""


@pytest.mark.process
def test_a_runs_own_nodes_are_no_squatters_of_the_next_run_in_the_same_process(procs, tmp_path):
    """kb_demo runs kb_run's main twice in one process: the first run's nodes (a composed lifecycle
    node's state machine kept its node in the graph) must be gone when the second one looks."""
    proc = procs.start([sys.executable, "-c", TWO_RUNS, tmp_path])
    out, err = proc.communicate(timeout=300)
    assert "codes [0, 0, 0]" in out, out + err
