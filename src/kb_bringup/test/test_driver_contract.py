"""The driver contract (docs/HARDWARE.md): the controller side against the driver emulator alone, on
the wall clock, without the simulated nodes and without the lock-step protocol. No timing is
asserted: what is checked is that commands arrive and that the statistics are reported."""
import os
import re

import pytest

from bag_io import read_topics, stamp_ns
from node_procs import CONFIG, wait_for


SUMMARY = re.compile(r"driver_emulator: command latency p50 ([\d.]+) ms, p99 ([\d.]+) ms, p99\.9 ([\d.]+) ms, "
                     r"worst ([\d.]+) ms; (\d+) of (\d+) periods missed their command")
CONTROLLER_SIDE = {"separate": ("force_filter", "force_reference", "adaptive_force_controller"),
                   "composed": ("kb_controller_side",)}


def overrides(tmp_path, text: str):
    path = tmp_path / "driver.yaml"
    path.write_text("/**:\n  ros__parameters:\n    realtime: true\n" + text)
    return ["--ros-args", "--params-file", CONFIG / "paper.yaml", "--params-file", path]


def start_controller_side(procs, args, layout="separate"):
    return [procs.node(name, *args) for name in CONTROLLER_SIDE[layout]]


@pytest.mark.process
@pytest.mark.parametrize("layout", CONTROLLER_SIDE)
def test_the_controller_side_drives_the_emulated_robot_and_its_latency_is_reported(procs, tmp_path, layout):
    bag = tmp_path / "bag"
    args = overrides(tmp_path, f"d2m2_plant:\n  ros__parameters:\n    duration: 2.0\n    bag: {bag}\n")
    side = start_controller_side(procs, args, layout)
    result = procs.run("driver_emulator", *args, timeout=300)
    assert result.returncode == 0, result.stderr
    match = SUMMARY.search(result.stdout)
    assert match, result.stdout
    missed, periods = int(match.group(5)), int(match.group(6))
    assert periods == 2000 and missed < periods  # commands arrived (how many in time is the machine's)
    assert all(p.poll() is None for p in side)  # the controller side runs on, waiting for the robot
    topics = read_topics(bag, {"/d2m2/command_latency", "/tissue/contact_wrench", "/diagnostics"})
    latencies = topics["/d2m2/command_latency"]
    assert len(latencies) >= periods - missed  # every command in time, and the late ones
    first = latencies[0][1]
    assert first.source == "wrench_command" and stamp_ns(first) % 1_000_000 == 0  # a period's stamp, on the grid
    delay = (first.time_ref.sec - first.header.stamp.sec) * 1e9 + first.time_ref.nanosec - first.header.stamp.nanosec
    assert delay > 0
    assert len(topics["/tissue/contact_wrench"]) == periods + 1  # t = 0 ... 2 s, the true force of each state
    (_, diag), = topics["/diagnostics"]
    values = {kv.key: kv.value for kv in diag.status[0].values}
    assert int(values["missed"]) == missed and float(values["p99"]) >= float(values["p50"]) > 0


@pytest.mark.process
@pytest.mark.parametrize("layout", CONTROLLER_SIDE)
def test_a_tracker_slower_than_its_timeout_latches_the_safe_stop(procs, tmp_path, layout):
    # a 2 Hz tracker: its samples are up to 0.5 s old, above a tracker_timeout of 0.1 s (the other
    # inputs' limit raised: on a loaded machine they may come late, and their stop would come first)
    args = overrides(tmp_path, "d2m2_plant:\n  ros__parameters:\n    duration: 1.0\n"
                               "tissue_sim:\n  ros__parameters:\n    tracking_rate: 2.0\n"
                               "adaptive_force_controller:\n  ros__parameters:\n    tracker_timeout: 0.1\n"
                               "    stale_periods: 10000\n")
    controller = start_controller_side(procs, args, layout)[-1]
    result = procs.run("driver_emulator", *args, timeout=300)
    assert result.returncode == 0, result.stderr
    procs.end_all()
    err = controller.communicate()[1]
    assert "safe stop: tissue tracker /tissue/tracker/pose: its newest sample is" in err
    assert "more than tracker_timeout 0.1 s" in err


# In one process the filter hands its output to the controller by a call: a filter that stops
# handing it (here deactivated by a supervisor) is a stale input, and a raw wrench that stays NaN
# stops the filter and latches the controller's safe stop with the filter's reason, the process
# running on to command it. stale_periods 500: a loaded machine's lag must not stop it first.
STALE = "adaptive_force_controller:\n  ros__parameters:\n    stale_periods: 500\n"


def logged(proc, text: str, timeout: float) -> str:
    """proc's stderr, read as it comes until it holds a whole line with text (the test fails at the timeout)."""
    fd, seen = proc.stderr.fileno(), []
    os.set_blocking(fd, False)

    def holds():
        try:
            seen.append(os.read(fd, 65536).decode())
        except BlockingIOError:
            pass
        read = "".join(seen)
        return text in read and "\n" in read[read.index(text):]
    wait_for(holds, timeout, f"{text!r} on stderr")
    return "".join(seen)


@pytest.mark.process
def test_in_process_a_stalled_filter_latches_the_safe_stop_and_its_topics_go_out_while_subscribed(procs, tmp_path):
    args = overrides(tmp_path, "d2m2_plant:\n  ros__parameters:\n    duration: 300.0\n" + STALE)
    (side,) = start_controller_side(procs, args, "composed")
    procs.node("driver_emulator", *args)
    echo = procs.run("kb_topic", "echo", "/force_sensor/wrench_filtered", "--once", "--timeout", "60", timeout=120)
    assert echo.returncode == 0 and "frame_id: world" in echo.stdout, echo.stderr  # published: it has a subscriber
    stalled = procs.run("kb_lifecycle", "set", "force_filter", "deactivate", timeout=120)
    assert stalled.returncode == 0, stalled.stderr
    err = logged(side, "safe stop: ", timeout=120)
    assert side.poll() is None  # it runs on, commanding the safe stop
    assert ("safe stop: inputs older than 500 periods: /force_sensor/wrench_filtered, /force_sensor/wrench_rate"
            in err), err


@pytest.mark.process
def test_in_process_a_nan_raw_wrench_stops_the_filter_and_latches_the_safe_stop_naming_it(procs, tmp_path):
    args = overrides(tmp_path, "d2m2_plant:\n  ros__parameters:\n    duration: 2.0\n"
                               "tissue_sim:\n  ros__parameters:\n    sensor_dropout: [0.5, 0.7]\n" + STALE)
    (side,) = start_controller_side(procs, args, "composed")
    result = procs.run("driver_emulator", *args, timeout=300)
    assert result.returncode == 0, result.stderr
    assert side.poll() is None  # the filter stopped, not the process
    procs.end_all()
    err = side.communicate()[1]
    assert ("safe stop: force_filter: no valid force reading for 6 periods in a row; the filter stops rather "
            "than extrapolate") in err, err
    assert "[force_filter]: stopped: at t = " in err and "Traceback" not in err


@pytest.mark.process
def test_the_emulator_without_a_controller_stops_with_one_line(procs, tmp_path):
    args = overrides(tmp_path, "d2m2_plant:\n  ros__parameters:\n    start_timeout: 1.0\n")
    result = procs.run("driver_emulator", *args, timeout=120)
    assert result.returncode == 1
    assert result.stderr.strip().splitlines()[-1] == (
        "d2m2_plant: error: no first command on /d2m2/wrench_command within 1.0 s (wall); the robot stops")
