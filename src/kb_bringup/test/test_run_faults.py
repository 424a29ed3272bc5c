"""kb_run's clear errors and clean stops: bad configuration, a node that dies, Ctrl-C."""
import os
import re
import signal
import threading
import time

import numpy as np
import pytest
import rclpy

from bag_io import read_topics
from node_procs import CONFIG, wait_for
from run_output import started_pids, wait_running
from kb_ros2cli.api.lifecycle_client import LifecycleClient
from kb_ros2cli.api.param_client import ParamClient
from kb_suite.suite import NODES

LATE = r"real time: (\d+) of {} periods were late \(no command yet, or the tick behind the wall clock\), worst lateness ([\d.]+) s"


@pytest.mark.process
def test_unknown_scenario_is_refused_before_anything_starts(procs, tmp_path):
    result = procs.run("kb_run", "--scenario", "no_such_scenario", "--bag", tmp_path / "b")
    assert result.returncode == 2
    assert "unknown scenario 'no_such_scenario'" in result.stderr and "paper" in result.stderr
    assert "started" not in result.stdout and not (tmp_path / "b").exists()


@pytest.mark.process
def test_realtime_with_the_in_process_engine_is_refused_before_anything_starts(procs, tmp_path):
    result = procs.run("kb_run", "--engine", "inprocess", "--realtime", "--bag", tmp_path / "b")
    assert result.returncode == 2
    assert "--realtime needs --engine nodes or composed" in result.stderr
    assert "bag" not in result.stdout and not (tmp_path / "b").exists()


@pytest.mark.process
@pytest.mark.parametrize("engine", ["nodes", "inprocess"])
def test_a_bag_path_that_cannot_be_made_is_refused(procs, tmp_path, engine):
    (tmp_path / "a_file").write_text("not a directory")
    result = procs.run("kb_run", "--engine", engine, "--duration", "0.1", "--bag", tmp_path / "a_file" / "bag")
    assert result.returncode == 2, result.stderr
    assert f"cannot make the bag's directory {tmp_path / 'a_file'}: File exists" in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.process
def test_overwrite_replaces_a_bag_and_refuses_anything_else(procs, tmp_path):
    folder = tmp_path / "thesis"
    (folder / "figures").mkdir(parents=True)
    (folder / "thesis.tex").write_text("years of work")
    (tmp_path / "notes.txt").write_text("a file")
    for name, files in (("recordings", ("session1.mcap", "session2.mcap")), ("server", ("logs/server.log",)),
                        ("meta", ("metadata.yaml",)), ("notes", ("logs/run.log", "logs/notes/todo.txt"))):
        for f in files:  # names a bag might hold, but not a bag kb_run wrote
            (tmp_path / name / f).parent.mkdir(parents=True, exist_ok=True)
            (tmp_path / name / f).write_text("mine")
    cases = ((folder, "it holds figures/, thesis.tex"), (tmp_path / "notes.txt", "it is a file"),
             (tmp_path / "recordings", "it holds session1.mcap, session2.mcap"),
             (tmp_path / "server", "it holds no storage file"), (tmp_path / "meta", "it holds metadata.yaml"),
             (tmp_path / "notes", "it holds logs/"))
    for path, what in cases:
        result = procs.run("kb_run", "--engine", "inprocess", "--duration", "0.1", "--bag", path, "--overwrite")
        assert result.returncode == 2 and f"{path} is not a bag directory ({what})" in result.stderr, result.stderr
        assert "Traceback" not in result.stderr
    assert (folder / "thesis.tex").read_text() == "years of work" and (folder / "figures").is_dir()
    assert (tmp_path / "notes.txt").read_text() == "a file"
    assert all((tmp_path / n).is_dir() for n in ("recordings", "server", "meta", "notes"))
    bag = tmp_path / "bag"
    for _ in range(2):  # a bag (with the logs/ of a nodes run) is replaced
        result = procs.run("kb_run", "--engine", "inprocess", "--duration", "0.1", "--bag", bag, "--overwrite")
        assert result.returncode == 0, result.stderr
        (bag / "logs").mkdir()
    assert sorted(p.name for p in bag.iterdir()) == ["bag.mcap", "logs", "metadata.yaml"]


@pytest.mark.process
@pytest.mark.parametrize("args, message", [
    (("--rate", "3000"), "control_rate=3000.0 Hz gives a period of 333333.333 ns"),
    (("--rate", "50000"), "control_rate=50000.0 is outside [10.0, 20000.0] (node d2m2_plant, given on the command line)"),
    (("--duration", "-1"), "duration=-1.0 is outside [0.0, 1000000.0] (node d2m2_plant, given on the command line)"),
    (("--duration", "0"), "a run needs at least one period: a duration >= 1/control_rate = 0.001 s"),
    (("--duration", "0.0004"), "a run needs at least one period"),
])
def test_a_rate_or_duration_the_loop_cannot_run_is_refused(procs, tmp_path, args, message):
    result = procs.run("kb_run", *args, "--bag", tmp_path / "b")
    assert result.returncode == 2 and message in result.stderr, result.stderr


@pytest.mark.process
@pytest.mark.parametrize("edit, message", [
    (("k: 0.5", "k_typo: 0.5"), "unknown parameter(s) k_typo"),
    (("k: 0.5", "k: 1"), "k=1 has the wrong type"),
    (("adaptive_force_controller:", "adaptive_force_controler:"), "no node of the suite is called"),
])
def test_bad_scenario_files_are_refused_naming_the_problem(procs, tmp_path, edit, message):
    text = (CONFIG / "paper.yaml").read_text()
    assert edit[0] in text
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace(edit[0], edit[1], 1))
    result = procs.run("kb_run", "--scenario", bad, "--bag", tmp_path / "b")
    assert result.returncode == 2, result.stderr
    assert message in result.stderr and str(bad) in result.stderr
    assert "Traceback" not in result.stderr


# A file error reaches kb_run's one line and exit 2 (each file check itself: kb_common's test_parameters.py)
@pytest.mark.process
def test_a_scenario_file_error_is_one_line_and_exit_2(procs, tmp_path):
    text = (CONFIG / "paper.yaml").read_text()
    assert "    k: 0.5\n" in text
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("    k: 0.5\n", "    k: 0.5\n    k: 99.0\n", 1))  # yaml's SafeLoader took the last
    result = procs.run("kb_run", "--scenario", bad, "--engine", "inprocess", "--duration", "0.01",
                       "--bag", tmp_path / "b")
    assert result.returncode == 2, result.stderr
    assert result.stderr.startswith(f"kb_run: error: parameter file {bad} line ")
    assert "duplicate key 'k'" in result.stderr and result.stderr.count("\n") == 1
    assert not (tmp_path / "b").exists()


@pytest.mark.process
@pytest.mark.parametrize("tool", ["kb_run nodes", "kb_run inprocess", "kb_sweep"])
@pytest.mark.parametrize("content, message", [
    (None, "No such file"), ("t,x,y,z\n0,0,0,0\n", "at least 4 rows"), ("0,0\n1,1\n", "4 columns")])
def test_a_bad_motion_csv_is_refused_before_anything_starts(procs, tmp_path, tool, content, message):
    motion = tmp_path / "motion.csv"
    if content is not None:
        motion.write_text(content)
    scenario = tmp_path / "replay.yaml"
    scenario.write_text((CONFIG / "paper.yaml").read_text().replace(
        "tissue_sim:\n  ros__parameters:\n", f"tissue_sim:\n  ros__parameters:\n    motion_csv: {motion}\n", 1))
    program, *engine = tool.split()
    args = ("--engine", *engine, "--bag", tmp_path / "b") if engine else ("--param", "tissue_sim.seed", "1", "2")
    result = procs.run(program, "--scenario", scenario, "--duration", "0.1", *args)
    assert result.returncode == 2, result.stderr
    assert f"motion_csv: cannot read motion CSV {motion}" in result.stderr or "motion_csv: motion" in result.stderr
    assert message in result.stderr and "Traceback" not in result.stderr
    assert "started" not in result.stdout and not (tmp_path / "b").exists()


@pytest.mark.process
def test_a_motion_csv_with_a_header_line_is_replayed(procs, tmp_path):
    motion = tmp_path / "motion.csv"
    t = np.linspace(0.0, 2.0, 201)
    motion.write_text("t,x,y,z\n" + "".join(f"{a},0.0,0.0,{0.002 * np.sin(6 * a)}\n" for a in t))
    scenario = tmp_path / "replay.yaml"
    scenario.write_text((CONFIG / "paper.yaml").read_text().replace(
        "tissue_sim:\n  ros__parameters:\n", f"tissue_sim:\n  ros__parameters:\n    motion_csv: {motion}\n", 1))
    result = procs.run("kb_run", "--engine", "inprocess", "--scenario", scenario, "--duration", "1.0",
                       "--bag", tmp_path / "b")
    assert result.returncode == 0, result.stderr
    z = np.array([m.pose.position.z for _, m in read_topics(tmp_path / "b", {"/tissue/pose"})["/tissue/pose"]])
    assert np.ptp(z) == pytest.approx(0.004, rel=0.02)  # the replayed ±2 mm, relative to the first row


@pytest.mark.process
@pytest.mark.parametrize("victim", [n.name for n in NODES])
def test_a_node_that_dies_ends_the_run_naming_it_and_the_bag_is_readable(procs, tmp_path, victim):
    bag = tmp_path / "bag"
    proc = procs.node("kb_run", "--duration", "60", "--bag", bag)
    pids = started_pids(proc)
    wait_running(proc)
    os.kill(pids[victim], signal.SIGKILL)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1
    assert f"node {victim} (pid {pids[victim]}) exited with status -9" in err
    for pid in pids.values():  # every node ended
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    topics = read_topics(bag, {"/clock", "/d2m2/wrench_command"})
    clock, commands = len(topics["/clock"]), len(topics["/d2m2/wrench_command"])
    assert clock > 10 and clock - 1 <= commands <= clock  # complete up to the fault


def bag_writer_pid(parent: int) -> int | None:
    """The PID of the bag writer process kb_run (pid parent) started, None before it has."""
    for entry in os.listdir("/proc"):
        try:
            with open(f"/proc/{entry}/stat") as stat:
                ppid = int(stat.read().rsplit(")", 1)[1].split()[1])
            with open(f"/proc/{entry}/cmdline", "rb") as cmdline:
                if ppid == parent and b"kb_bringup.bag_process" in cmdline.read():
                    return int(entry)
        except (OSError, ValueError):  # not a process, or one that has just ended
            continue
    return None


@pytest.mark.process
@pytest.mark.parametrize("engine", ["inprocess", "composed"])
def test_a_runs_bag_writer_that_dies_ends_the_run_with_a_clear_error(procs, tmp_path, engine):
    proc = procs.node("kb_run", "--engine", engine, "--duration", "45", "--bag", tmp_path / "bag")
    writer = wait_for(lambda: bag_writer_pid(proc.pid), 60.0, "the bag writer process")
    os.kill(writer, signal.SIGKILL)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    assert "kb_run: error: the bag writer process died (exit code -9); the bag is incomplete" in err
    assert "Traceback" not in err
    assert "real-time factor" not in out  # of a run that did not finish: meaningless


@pytest.mark.process
def test_a_node_that_stops_answering_is_named_within_the_timeout(procs, tmp_path):
    proc = procs.node("kb_run", "--duration", "60", "--bag", tmp_path / "bag")
    pids = started_pids(proc)
    wait_running(proc)
    os.kill(pids["force_filter"], signal.SIGSTOP)  # alive, silent
    out, err = proc.communicate(timeout=60)  # the run would take far longer than 60 s had nobody noticed
    assert proc.returncode == 1
    assert "the loop stalled at t =" in err
    # stopped before its first output of the period, or between its two
    assert re.search(r"node force_filter published no /force_sensor/wrench_(filtered|rate) for that period", err)
    with pytest.raises(ProcessLookupError):
        os.kill(pids["force_filter"], 0)  # ended by the runner (SIGKILL after SIGINT went unanswered)


@pytest.mark.process
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_or_sigterm_stops_the_run_and_closes_the_bag(procs, tmp_path, signum):
    bag = tmp_path / "bag"
    proc = procs.node("kb_run", "--duration", "60", "--bag", bag)
    pids = started_pids(proc)
    wait_running(proc)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signum, err
    assert f"stopped by signal {int(signum)}" in err
    for pid in pids.values():
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    topics = read_topics(bag, {"/clock", "/tissue/contact_wrench"})
    n = len(topics["/clock"])
    assert n > 10 and abs(len(topics["/tissue/contact_wrench"]) - n) <= 1


@pytest.mark.process
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_or_sigterm_stops_an_in_process_run_and_closes_the_bag(procs, tmp_path, signum):
    bag = tmp_path / "bag"
    proc = procs.node("kb_run", "--engine", "inprocess", "--duration", "600", "--bag", bag)
    assert "inprocess engine" in proc.stdout.readline()
    # periods written (a chunk of the MCAP on disk), however slowly a loaded machine runs the engine
    wait_for(lambda: sum(f.stat().st_size for f in bag.glob("*.mcap")) > 100_000 or proc.poll() is not None, 120,
             "the bag's first chunk")
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signum, err
    assert re.search(rf"stopped by signal {int(signum)} at t = [\d.]+ s; bag {bag} closed", err), err
    assert "Traceback" not in err
    topics = read_topics(bag, {"/clock", "/tissue/contact_wrench", "/d2m2/wrench_command"})
    n = len(topics["/clock"])
    assert n > 10 and len(topics["/tissue/contact_wrench"]) == len(topics["/d2m2/wrench_command"]) == n


def during_a_run(procs, bag, duration, client_class, act, *extra):
    """Start kb_run (with the arguments extra), and once its loop runs, act(client) with a service
    client of client_class."""
    proc = procs.node("kb_run", "--duration", duration, "--bag", bag, *extra)
    started_pids(proc)
    wait_running(proc)
    rclpy.init()
    try:
        node = rclpy.create_node("operator")
        executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        act(client_class(node, executor))
    finally:
        rclpy.shutdown()
    return proc


@pytest.mark.process
def test_a_live_retune_applies_from_the_next_period_and_is_in_the_bag(procs, tmp_path, ros_env):
    bag = tmp_path / "bag"

    def freeze(client):
        for name in ("L1", "L2", "L3"):
            client.set("adaptive_force_controller", name, 0.0)

    # long enough that the three sets (a service round trip each) land well before the end at any speed
    proc = during_a_run(procs, bag, "10", ParamClient, freeze, "--controller", "adaptive")  # L1..L3: eq. 15-17
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    topics = read_topics(bag, {"/adaptive_force_controller/parameter_estimates", "/parameter_events"})
    theta = np.array([m.data for _, m in topics["/adaptive_force_controller/parameter_estimates"]])
    changes = [(log_ns, p.name, p.value.double_value) for log_ns, e in topics["/parameter_events"]
               if e.node == "/adaptive_force_controller" for p in e.changed_parameters]
    assert [c[1:] for c in changes] == [("L1", 0.0), ("L2", 0.0), ("L3", 0.0)]
    assert 0 < changes[-1][0] < 10_000_000_000  # logged in sim time, during the run
    moving = np.flatnonzero(np.any(np.diff(theta, axis=0) != 0, axis=1))
    assert moving.size > 0 and moving[-1] < len(theta) - 10  # adapted, then frozen to the end
    assert moving[-1] * 1_000_000 <= changes[-1][0] + 2_000_000  # frozen from (about) the change on


@pytest.mark.process
def test_deactivating_the_controller_mid_run_commands_the_safe_stop(procs, tmp_path, ros_env):
    bag = tmp_path / "bag"
    proc = during_a_run(procs, bag, "6", LifecycleClient,
                        lambda client: client.change("adaptive_force_controller", "deactivate"))
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 3, err
    assert "controller deactivated (lifecycle)" in err
    topics = read_topics(bag, {"/tissue/contact_wrench", "/d2m2/wrench_command"})
    assert len(topics["/d2m2/wrench_command"]) == 6000  # it went on commanding, every period
    assert topics["/tissue/contact_wrench"][-1][1].wrench.force.z < 0.5  # retracted off the tissue


@pytest.mark.process
def test_realtime_mode_paces_by_the_wall_clock_and_reports_late_commands(procs, tmp_path):
    bag = tmp_path / "bag"
    result = procs.run("kb_run", "--realtime", "--rate", "200", "--duration", "1", "--bag", bag, "--late-limit", "1")
    assert result.returncode in (0, 3), result.stderr  # 3: the safe stop (a slow loop may destabilise)
    match = re.search(LATE.format(200), result.stdout)
    assert match, result.stdout
    late, worst = int(match.group(1)), float(match.group(2))
    assert 0 <= late <= 200 and (worst > 0) == (late > 0)
    topics = read_topics(bag, {"/clock", "/d2m2/wrench_command"})
    assert len(topics["/clock"]) == 200  # the plant never waits in real time
    commands = np.array([m.wrench.force.z for _, m in topics["/d2m2/wrench_command"]])
    assert len(commands) > 0 and np.isfinite(commands).all()


@pytest.mark.process
def test_realtime_reports_its_late_periods_and_fails_above_the_limit(procs, tmp_path):
    # 10 kHz: no Python loop of 17 messages per period keeps a 0.1 ms pace; in one process the
    # commands are never late by stamp (the chain runs between two ticks), the ticks themselves are.
    # The verdict is printed even with --quiet; more than --late-limit late is a failure (exit 5).
    # The controller's stale-input limit raised: 5 periods are 0.5 ms at 10 kHz, and its safe stop
    # (exit 3, which comes before the pace's verdict) latched first on a loaded machine.
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text((CONFIG / "paper.yaml").read_text().replace("    k: 0.5\n", "    k: 0.5\n    stale_periods: 10000\n", 1))
    result = procs.run("kb_run", "--scenario", scenario, "--engine", "composed", "--realtime", "--rate", "10000",
                       "--duration", "0.05", "--bag", tmp_path / "bag", "--quiet", "--late-limit", "0.01")
    assert result.returncode == 5, result.stderr
    match = re.search(LATE.format(500), result.stdout)
    assert match, result.stdout
    late = int(match.group(1))
    assert late > 5 and float(match.group(2)) > 0.0001
    assert f"{late / 500:.1%} of the periods were late, more than --late-limit 0.01" in result.stderr


@pytest.mark.process
@pytest.mark.parametrize("share", ["-0.1", "1.5", "nan"])
def test_a_late_limit_that_is_not_a_share_is_refused(procs, tmp_path, share):
    result = procs.run("kb_run", "--realtime", "--late-limit", share, "--bag", tmp_path / "bag")
    assert result.returncode == 2 and "give a share of the periods, from 0 to 1" in result.stderr
    assert not (tmp_path / "bag").exists()


class ReceivedSoFar:
    """What Run reads of its recorder at a stop: each topic's last stamp (a recorder's own fields)."""

    def __init__(self, last_ns: dict):
        self.last_ns = dict(last_ns)
        self.covered = dict.fromkeys(last_ns, 0)


@pytest.mark.unit
@pytest.mark.parametrize("arrives", [True, False])
def test_at_a_stop_the_runner_waits_for_a_topic_the_recorder_received_late(tmp_path, capsys, monkeypatch,
                                                                            arrives):
    from kb_bringup import run_watch
    from kb_suite.suite import loop_topics
    monkeypatch.setattr(run_watch, "CATCH_UP_S", 10.0 if arrives else 0.5)
    step = 1_000_000
    topics = [t for t, _ in loop_topics() if t != "/adaptive_force_controller/parameter_estimates"]
    recorder = ReceivedSoFar({t: 500_000_000 for t in topics})
    recorder.last_ns["/tissue/pose"] = 128_000_000  # reliable DDS repairing a gap
    if arrives:
        threading.Timer(0.3, lambda: recorder.last_ns.update({"/tissue/pose": 500_000_000})).start()
    t0 = time.monotonic()
    run_watch.catch_up(recorder, step, lambda text: print(f"kb_run: {text}"))
    waited = time.monotonic() - t0
    out = capsys.readouterr().out
    if arrives:  # waited for it, not for the whole CATCH_UP_S
        assert 0.3 <= waited < 10.0 and run_watch.lagging(recorder, step) == [] and "ends early" not in out
    else:
        assert waited >= 0.5 and run_watch.lagging(recorder, step) == ["/tissue/pose"]
        assert "warning: the bag ends early on /tissue/pose (t = 0.128 s)" in out


@pytest.mark.process
@pytest.mark.parametrize("engine", ["nodes", "composed", "inprocess"])
def test_a_bag_that_appears_before_the_run_opens_it_is_left_untouched(ros_env, tmp_path, capsys, engine):
    """kb_run checks the bag path, then opens the bag once the nodes are up: another run started in
    the same second (the default bag name is to the second) may have made it meanwhile. The run
    must end with a clear error (exit 1, every node ended) and never write into the other's bag."""
    from kb_bringup import node_run, run
    from kb_suite.scenario import make_plan
    plan = make_plan("paper", "adaptive", duration=0.2)
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("the other run's bag\n")
    if engine == "inprocess":
        code = run.execute_inprocess(plan, bag)
    else:
        outer = dict(os.environ)
        r = (node_run.ComposedRun if engine == "composed" else node_run.Run)(plan, bag, dict(ros_env), quiet=True)
        code = run.execute(r)
        assert [p.exit_code() is not None for p in r.procs] == [True] * len(r.procs)
        # the run's secret and process list stay the run's: a node started next from this process
        # would be taken for a stranger by the run's list (left behind with the unopened bag's logs)
        assert dict(os.environ) == outer
    err = capsys.readouterr().err
    assert code == 1, err
    assert f"kb_run: error: cannot open the bag {bag}" in err and "exists" in err
    assert "Traceback" not in err
    assert [p.name for p in bag.iterdir()] == ["metadata.yaml"]
    assert (bag / "metadata.yaml").read_text() == "the other run's bag\n"
