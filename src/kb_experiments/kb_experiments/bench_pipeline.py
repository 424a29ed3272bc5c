"""kb_bench's node-pipeline measures: real-time factor, CPU per process, hop latencies, the
transport floor (a ping-pong between two processes)."""
from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from kb_bringup import node_run, run, run_setup
from kb_suite.scenario import make_plan
from kb_common.stamps import period_ns
from kb_common.topics import CLOCK, CONTACT_WRENCH, EE_POSE, WRENCH_COMMAND, WRENCH_FILTERED, WRENCH_RAW

CLK_TCK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK  # utime + stime


class CpuSampler(threading.Thread):
    """CPU seconds of every node process, of this one (the recorder) and of the recorder's bag
    writer process (composed), at the loop's first period and as late as possible before each
    process ends."""

    def __init__(self, r: node_run.Run):
        super().__init__(daemon=True)
        self.r, self.first, self.last, self.done = r, {}, {}, threading.Event()

    def sample(self) -> dict:
        own = "kb_run process (recorder and the five nodes)" if self.r.engine == "composed" else "kb_recorder (kb_run process)"
        values = {own: sum(os.times()[:2])}
        for proc in self.r.procs:
            if proc.exit_code() is None:
                values[proc.name] = cpu_seconds(proc.pid)
        writer = getattr(self.r.recorder.bag, "pid", None)
        if writer is not None:
            with contextlib.suppress(OSError):  # it has just ended
                values["bag writer process (child of kb_run)"] = cpu_seconds(writer)
        return values

    def run(self):
        while not self.done.is_set():
            recorder = self.r.recorder
            if recorder is not None and recorder.latest_ns > 0:
                values = self.sample()
                self.first = self.first or values
                self.last.update(values)
            time.sleep(0.2)


# (name, upstream topic, downstream topic, periods later): from the recorder's receipt of the first
# to its receipt of the second, i.e. one hop and the downstream node's work
HOPS = (("d2m2_plant -> tissue_sim", EE_POSE, CONTACT_WRENCH, 0),
        ("tissue_sim -> force_filter", WRENCH_RAW, WRENCH_FILTERED, 0),
        ("force_filter -> controller", WRENCH_FILTERED, WRENCH_COMMAND, 0),
        ("controller -> d2m2_plant", WRENCH_COMMAND, EE_POSE, 1))
MODES = (("nodes", "node pipeline, separate processes"),
         ("composed", "node pipeline, composed (the nodes and the recorder in kb_run's process, the bag "
                      "written by its child process)"))


def arrival_pairs(flat) -> list:
    """The recorder's arrivals of one topic as [(stamp ns, wall ns at reception), ...]."""
    return list(zip(flat[0::2], flat[1::2]))


def hop_latencies(arrivals: dict, step_ns: int) -> dict:
    """µs per period of each hop, from the recorder's (stamp, receipt time) of each topic."""
    at = {topic: dict(arrival_pairs(flat)) for topic, flat in arrivals.items()}
    out = {}
    for name, up, down, later in HOPS:
        pairs = [(t, at[down].get(ns + later * step_ns)) for ns, t in at[up].items()]
        out[name] = np.array([b - a for a, b in pairs if b is not None]) / 1e3
    return out


def own_domain() -> dict:
    """The environment of one run with a ROS_DOMAIN_ID of its own (runs one after another in
    this process must not see each other's endpoints)."""
    own_domain.runs = getattr(own_domain, "runs", 0) + 1
    os.environ["ROS_DOMAIN_ID"] = str(10 + (os.getpid() + own_domain.runs) % 90)
    return run_setup.ros_environment()


def pipeline_once(duration: float, composed: bool) -> dict:
    plan = make_plan("paper", "adaptive", duration=duration)
    with tempfile.TemporaryDirectory() as tmp:
        run_class = node_run.ComposedRun if composed else node_run.Run
        r = run_class(plan, Path(tmp) / "bag", own_domain(), quiet=True, timing=True)
        sampler = CpuSampler(r)
        sampler.start()
        t0 = time.monotonic()
        errors = io.StringIO()
        with contextlib.redirect_stderr(errors):
            code = run.execute(r)
        wall = time.monotonic() - t0
        sampler.done.set()
    if code != 0:  # reported, not hidden: the run is left out of the medians and named in the report
        print(errors.getvalue(), end="", file=sys.stderr)
        return {"failed": f"exit status {code}: {errors.getvalue().strip()}"}
    clock = sorted(arrival_pairs(r.recorder.arrivals[CLOCK]))
    loop_wall = (clock[-1][1] - clock[0][1]) / 1e9
    periods = len(clock)
    cpu = {name: (sampler.last[name] - sampler.first[name]) / periods * 1e6 for name in sampler.first}
    return {"rtf_total": duration / wall, "rtf_loop": (duration - 1.0 / plan.rate) / loop_wall,
            "cpu_us": cpu, "hops_us": hop_latencies(r.recorder.arrivals, period_ns(plan.rate))}


def ping_pong(n: int = 2000) -> np.ndarray:
    """Round trips (µs) of a WrenchStamped to an echo process and back, both on the lean loop."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped

    from kb_common import lean
    from kb_common.qos import LOOP_QOS
    echo = subprocess.Popen([sys.executable, "-m", "kb_experiments.bench_pipeline"], env=dict(os.environ))
    rclpy.init()
    node = rclpy.create_node("kb_bench_ping")
    times, sent = [], {}
    pub = node.create_publisher(WrenchStamped, "/kb_bench/ping", LOOP_QOS)

    def on_pong(msg):
        times.append(time.perf_counter_ns() - sent[msg.header.stamp.nanosec])
        if len(times) < n:
            send(len(times))

    def send(i):
        msg = WrenchStamped()
        msg.header.stamp.nanosec = i
        sent[i] = time.perf_counter_ns()
        pub.publish(msg)

    node.create_subscription(WrenchStamped, "/kb_bench/pong", on_pong, LOOP_QOS)
    try:
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() == 0 or node.count_publishers("/kb_bench/pong") == 0:
            if time.monotonic() > deadline:
                raise SystemExit("kb_bench: the echo process did not come up")
            time.sleep(0.05)
        time.sleep(0.5)
        send(0)
        lean.spin(node, until=lambda: len(times) >= n)
    finally:
        node.destroy_node()
        rclpy.shutdown()
        echo.terminate()
        echo.wait(10)
    return np.array(times[100:]) / 1e3  # the first round trips warm up


def echo_main():
    import rclpy
    from geometry_msgs.msg import WrenchStamped

    from kb_common import lean
    from kb_common.qos import LOOP_QOS
    rclpy.init()
    node = rclpy.create_node("kb_bench_echo")
    pub = node.create_publisher(WrenchStamped, "/kb_bench/pong", LOOP_QOS)
    node.create_subscription(WrenchStamped, "/kb_bench/ping", pub.publish, LOOP_QOS)
    try:
        lean.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":  # the echo side of ping_pong
    echo_main()
