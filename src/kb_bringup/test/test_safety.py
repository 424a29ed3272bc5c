"""Safety: the latched safe stop, saturation, and faults injected into in-process and node runs."""
import re

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import WrenchStamped
from rosgraph_msgs.msg import Clock

from bag_io import read_topics, stamp_ns
from node_procs import CONFIG
from kb_suite import engine
from kb_suite.scenario import make_plan
from kb_common import msgs
from kb_common.qos import LOOP_QOS
from kb_common.safe_stop import parse_safe_stop
from kb_force_control.cartesian import Measurement
from kb_force_control.safety import Mode, SafetyLimits, SafetySupervisor, translation_scale

LIMITS = SafetyLimits(force_limit=8.0, release_force=0.5, retract_speed=0.01, u_limit=50.0, wrench_limit=60.0)


@pytest.mark.unit
def test_the_safe_stop_latches_and_keeps_its_first_reason():
    s = SafetySupervisor(LIMITS)
    s.check_force(1.0, 7.9)
    assert not s.stopped
    s.check_force(1.2, 8.2)
    s.trigger(1.3, "another reason")
    s.check_force(1.4, 0.0)
    assert s.mode is Mode.RETRACT and s.stop_time == 1.2 and "8.200 N above the limit 8 N" in s.reason
    assert parse_safe_stop(s.summary()) == ("1.200", s.reason)  # the line kb_analysis reads back


@pytest.mark.unit
def test_saturation_of_accelerations():
    s = SafetySupervisor(LIMITS)
    assert np.array_equal(s.saturate_acceleration(np.array([100.0, -80.0, 3.0, 0.0, 60.0])), [50, -50, 3, 0, 50])


@pytest.mark.unit
def test_the_force_limit_scales_the_translation_only():
    def scale(Mx, bias, u, f):
        return translation_scale(Mx, bias, u, f, LIMITS.wrench_limit)
    Mx, bias, f = np.diag([2.0, 2.0, 2.0, 0.1, 0.1]), np.array([0.0, 0.0, 20.0, 0.3, 0.0]), np.zeros(3)
    u = np.array([0.0, 0.0, 40.0, 5.0, 0.0])  # force 2·40 + 20 = 100 N > 60 N
    lam = scale(Mx, bias, u, f)
    assert lam == pytest.approx((60.0 - 20.0) / 80.0)
    assert scale(Mx, bias, u * 0.1, f) == 1.0  # 28 N: within the limit
    assert scale(Mx, np.array([0.0, 0.0, 70.0, 0.0, 0.0]), u, f) == 0.0  # gravity alone > 60 N


@pytest.mark.unit
def test_release_force_must_be_below_the_limit():
    with pytest.raises(ValueError, match="release_force"):
        SafetyLimits(8.0, 9.0, 0.01, 50.0, 60.0)


def paper_values(duration, **changes):
    plan = make_plan("paper", "adaptive", duration=duration)
    for node, params in changes.items():
        plan.values[node].update(params)
    return plan.values


@pytest.mark.unit
def test_a_reference_past_the_limit_ends_in_retract_then_hold():
    values = paper_values(7.0, force_reference={"offset": 9.0})
    trace = engine.run(values, 7.0)
    assert trace.safe_stop_at is not None and "above the limit 8 N" in trace.safe_stop_reason
    after = trace.t >= trace.safe_stop_at
    assert trace.f_e[after].max() < 8.5  # it never pushes harder after the stop
    assert trace.f_e[-1] < 0.5  # retracted below the release force, then clear of the beating tissue
    z = trace.tool_p[:, 2]
    assert np.ptp(z[-500:]) < 1e-4  # then holds still
    assert z[-1] > z[after][0]  # retracted upwards, away from the tissue


@pytest.mark.unit
def test_a_non_finite_force_law_command_is_never_sent_the_safe_stop_is():
    loop = engine.Loop(paper_values(0.1))
    for i in range(100):
        loop.step(i * 1_000_000)
    tool, state = loop.plant.tool, loop.plant.state
    m = Measurement(state.q, state.v, tool.p, np.zeros(3), np.zeros(3), np.array([0.0, 0.0, 2.0]), np.zeros(3),
                    (float("nan"), 0.0, 0.0))  # a reference the force law turns into a NaN command
    command = loop.controller.update(0.1, m, 0.001)
    assert np.isfinite(command.wrench).all() and command.force is None  # the safe stop's command
    assert loop.controller.safety.reason == "the force law gave a non-finite command"
    assert loop.controller.safety.stop_time == 0.1


@pytest.mark.unit
def test_a_short_sensor_dropout_is_coasted_over_and_never_reaches_the_command():
    values = paper_values(1.0, tissue_sim={"sensor_dropout": [0.5, 0.505]})
    trace = engine.run(values, 1.0)
    dropped = (trace.t >= 0.5) & (trace.t < 0.505)
    assert np.isnan(trace.f_raw[dropped]).all() and dropped.sum() == 5 and np.isfinite(trace.f_raw[~dropped]).all()
    assert np.isfinite(trace.u).all() and trace.safe_stop_at is None


@pytest.mark.unit
def test_a_long_sensor_dropout_stops_the_filter_instead_of_extrapolating():
    values = paper_values(1.0, tissue_sim={"sensor_dropout": [0.5, 0.6]})
    trace = engine.run(values, 1.0)
    assert "at t = 0.505 s: no valid force reading for 6 periods" in trace.fault
    assert trace.t[-1] == pytest.approx(0.504) and np.isfinite(trace.u).all()


def kb_run_scenario(procs, tmp_path, text_edits, duration="1.0", extra=()):
    text = (CONFIG / "paper.yaml").read_text()
    for old, new in text_edits:
        assert old in text
        text = text.replace(old, new, 1)
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(text)
    bag = tmp_path / "bag"
    return procs.run("kb_run", "--scenario", scenario, "--duration", duration, "--bag", bag, *extra), bag


def diagnostics_of(topics, node):
    return [s for _, m in topics["/diagnostics"] for s in m.status if s.name == node]


def dropout(start, end):
    return [("    seed: 1\n", f"    seed: 1\n    sensor_dropout: [{start}, {end}]\n")]


@pytest.mark.process
def test_node_run_with_a_short_sensor_dropout_coasts_and_stays_finite(procs, tmp_path):
    result, bag = kb_run_scenario(procs, tmp_path, dropout(0.3, 0.304), duration="1.5")
    assert result.returncode == 0, result.stderr
    topics = read_topics(bag, {"/force_sensor/wrench_raw", "/force_sensor/wrench_filtered", "/d2m2/wrench_command",
                               "/diagnostics"})
    raw = np.array([m.wrench.force.z for _, m in topics["/force_sensor/wrench_raw"]])
    assert np.isnan(raw).sum() == 4  # 4 periods at 1 kHz
    for topic in ("/force_sensor/wrench_filtered", "/d2m2/wrench_command"):
        values = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z] for _, m in topics[topic]])
        assert len(values) == 1500 and np.isfinite(values).all(), topic
    last = diagnostics_of(topics, "force_filter")[-1]
    assert {kv.key: kv.value for kv in last.values}["coasted periods"] == "4"


@pytest.mark.process
def test_node_run_with_a_long_sensor_dropout_ends_naming_the_filter(procs, tmp_path):
    result, bag = kb_run_scenario(procs, tmp_path, dropout(0.3, 0.4), duration="1.5")
    assert result.returncode == 1
    assert "node force_filter" in result.stderr and "no valid force reading for 6 periods" in result.stderr
    topics = read_topics(bag, {"/d2m2/wrench_command"})
    commands = np.array([m.wrench.force.z for _, m in topics["/d2m2/wrench_command"]])
    assert len(commands) == 305 and np.isfinite(commands).all()  # every period up to the fault


@pytest.mark.process
def test_composed_run_with_a_long_sensor_dropout_ends_naming_the_filter(procs, tmp_path):
    result, bag = kb_run_scenario(procs, tmp_path, dropout(0.3, 0.4), duration="1.5", extra=("--engine", "composed"))
    assert result.returncode == 1
    assert "node force_filter failed: at t = 0.305 s: no valid force reading for 6 periods" in result.stderr
    assert "Traceback" not in result.stderr
    commands = read_topics(bag, {"/d2m2/wrench_command"})["/d2m2/wrench_command"]
    assert len(commands) == 305  # every period up to the fault
    assert list((bag / "logs").glob("*.log"))  # the composed nodes' log file, beside the bag


@pytest.mark.process
def test_a_composed_node_that_fails_at_once_leaves_every_published_message_in_the_bag(procs, tmp_path):
    """The filter fails in the 6th period, before the recorder has taken that period's messages:
    the recorder takes them after the failure (the publishers are still in the process)."""
    result, bag = kb_run_scenario(procs, tmp_path, dropout(0.0, 0.1), duration="1.5", extra=("--engine", "composed"))
    assert result.returncode == 1
    assert "node force_filter failed: at t = 0.005 s: no valid force reading for 6 periods" in result.stderr
    topics = read_topics(bag)
    for topic in ("/clock", "/d2m2/ee_pose", "/tissue/contact_wrench", "/force_sensor/wrench_raw"):
        assert len(topics[topic]) == 6, topic  # the fault's period too, published before the filter failed
    assert len(topics["/d2m2/wrench_command"]) == 5  # every command the controller gave


@pytest.mark.process
@pytest.mark.parametrize("engine, status", [("nodes", 1), ("composed", 2)])  # nodes: the plant process exits 2
def test_an_unreachable_start_pose_is_refused_naming_the_plant(procs, tmp_path, engine, status):
    edit = [("    initial_tip_position: [0.4, 0.0, 0.15]\n", "    initial_tip_position: [0.9, 0.9, 0.9]\n")]
    result, bag = kb_run_scenario(procs, tmp_path, edit, extra=("--engine", engine))
    assert result.returncode == status, result.stderr
    assert "cannot place the robot" in result.stderr and "Traceback" not in result.stderr
    logs = tmp_path / "bag.logs"
    assert f"no bag was written; the nodes' logs are in {logs}" in result.stderr and not bag.exists()
    assert (logs / "run_overrides.yaml").is_file()
    if engine == "nodes":  # composed: the error is kb_run's own, above
        assert "cannot place the robot" in (logs / "d2m2_plant.log").read_text()


@pytest.mark.process
def test_nan_and_inf_messages_injected_on_the_raw_force_are_rejected(procs, tmp_path):
    rclpy.init()
    node = rclpy.create_node("injector")
    pub = node.create_publisher(WrenchStamped, "/force_sensor/wrench_raw", LOOP_QOS)
    try:
        for i in range(20):
            bad = (float("nan"), 0.0, float("inf")) if i % 2 else (0.0, float("-inf"), 1.0)
            # every other period, ahead of the loop: delivered late (discovery on a busy machine), a run
            # of consecutive stamps would be taken period after period, and six invalid readings in a
            # row stop the filter (found in CI); one at a time, the filter coasts over each
            pub.publish(msgs.wrench((2 * i + 2) * 1_000_000, "world", bad))
        pub.publish(msgs.wrench(2_000_000, "tool0", (0.0, 0.0, 1.0)))  # wrong frame
        pub.publish(msgs.wrench(3_000_000, "world", (0.0, 0.0, 1.0))[:30])  # truncated bytes
        pub.publish(b"\x00\x01\x00\x00not a WrenchStamped")  # not CDR of the type
        clock = node.create_publisher(Clock, "/clock", LOOP_QOS)
        clock.publish(b"\x00\x01\x00\x00x")  # too short even for a stamp (force_reference and the recorder)
        result, bag = kb_run_scenario(procs, tmp_path, [], duration="1.0")
    finally:
        node.destroy_node()
        rclpy.shutdown()
    assert result.returncode == 4, result.stderr  # the injector is named (test_security.py)
    if "refusing to start" in result.stderr:  # the injector was discovered before the start: refused, nothing ran
        assert "endpoint(s) of /force_sensor/wrench_raw" in result.stderr, result.stderr
        return
    assert "/force_sensor/wrench_raw from node /injector" in result.stderr, result.stderr  # discovered in the run
    topics = read_topics(bag, {"/force_sensor/wrench_filtered", "/d2m2/wrench_command", "/diagnostics"})
    for topic in ("/force_sensor/wrench_filtered", "/d2m2/wrench_command"):
        values = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z] for _, m in topics[topic]])
        assert len(values) == 1000 and np.isfinite(values).all(), topic
    status = {kv.key: kv.value for kv in diagnostics_of(topics, "force_filter")[-1].values}
    assert int(status["rejected messages"]) >= 1
    assert status["rejected /force_sensor/wrench_raw: malformed message"] == "2"
    reference = {kv.key: kv.value for kv in diagnostics_of(topics, "force_reference")[-1].values}
    assert reference["rejected /clock: malformed message"] == "1"


@pytest.mark.process
@pytest.mark.parametrize("engine", ["nodes", "inprocess"])
def test_a_run_past_the_force_limit_exits_3_in_the_safe_stop_and_says_so_on_diagnostics(procs, tmp_path, engine):
    # a reference past the limit is refused (force_reference.force_limit); a heartbeat of 3 cm on Z,
    # more than the robot guard's clearance, beats into the held tool: 8.0 N filtered at 0.83 s. The
    # paper's law: its start trips the robot's speed guard at 0.011 s, and the tool is held clear
    # before the beat comes (the default law tracks until 0.77 s, and the beat, at up to 0.23 m/s,
    # then outruns the guard's 0.05 m/s retract: docs/results/safety.md)
    beat = [("    heart_amplitude: [0.002, 0.0007, 0.002]\n", "    heart_amplitude: [0.002, 0.0007, 0.03]\n")]
    result, bag = kb_run_scenario(procs, tmp_path, beat, duration="2.0",
                                  extra=("--engine", engine, "--controller", "adaptive"))
    assert result.returncode == 3, result.stderr
    assert "safe stop" in result.stderr and "above the limit 8 N" in result.stderr
    topics = read_topics(bag, {"/tissue/contact_wrench", "/diagnostics"})
    fe = np.array([m.wrench.force.z for _, m in topics["/tissue/contact_wrench"]])
    assert fe.max() < 8.5 and fe[-1] < 0.5
    stops = [(stamp_ns(m), s) for _, m in topics["/diagnostics"] for s in m.status
             if s.name == "adaptive_force_controller" and s.level == s.ERROR]
    first_ns, first = stops[0]
    at = re.fullmatch(r"SAFE STOP since t = ([\d.]+) s: contact force [\d.]+ N above the limit 8 N", first.message)
    assert at, first.message
    assert {kv.key: kv.value for kv in first.values}["mode"] == "safe stop: retracting"
    if engine == "inprocess":  # written at the period the stop latched, as the node publishes it at once
        assert first_ns == round(float(at.group(1)) * 1e9)


@pytest.mark.process
def test_stale_tissue_tracking_in_real_time_latches_the_safe_stop(procs, tmp_path):
    import os
    import signal
    from run_output import started_pids, wait_running
    # k slow enough at 200 Hz, a lagging loop is not stale; the force limit raised, since on a loaded
    # machine the real-time start overshot past 8 N before the freeze (found in CI: 9.1 N at 0.475 s);
    # stale after 2 s (400 periods): on a loaded machine the filter and the reference lagged 0.5 s
    # once, and their stop came before the frozen tracker's
    text = (CONFIG / "paper.yaml").read_text().replace(
        "    k: 0.5\n", "    k: 0.1\n    stale_periods: 400\n    force_limit: 30.0\n", 1)
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(text)
    bag = tmp_path / "bag"
    proc = procs.node("kb_run", "--scenario", scenario, "--realtime", "--rate", "200", "--duration", "12",
                      "--controller", "fixed", "--bag", bag)
    pids = started_pids(proc)
    wait_running(proc)
    os.kill(pids["tissue_sim"], signal.SIGSTOP)  # the tracker freezes; the plant goes on in real time
    out, err = proc.communicate(timeout=120)
    assert proc.returncode in (1, 3), err
    topics = read_topics(bag, {"/diagnostics", "/d2m2/wrench_command"})
    stops = [s.message for s in diagnostics_of(topics, "adaptive_force_controller") if s.level == s.ERROR]
    assert stops and "inputs older than 400 periods" in stops[0] and "/tissue/tracker/pose" in stops[0]  # the tracker
    commands = np.array([m.wrench.force.z for _, m in topics["/d2m2/wrench_command"]])
    assert np.isfinite(commands).all()
