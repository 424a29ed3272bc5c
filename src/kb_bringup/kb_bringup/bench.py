"""kb_bench (`make bench`): where the time of a run goes; writes docs/BENCHMARKS.md.

    kb_bench [--repeats 3] [--duration 45] [--out docs/BENCHMARKS.md]

Measures, each `--repeats` times: the node pipeline's real-time factor (kb_run, lock-step,
1 kHz, every topic recorded; start-up included and excluded), as separate processes and composed
in one process; each process's CPU time per period and each hop's latency as the recorder sees it
(where the time goes); the in-process engine's real-time factor, without and with its bag, and
that of a parameter study over every core; the controller's own compute per period; the cost of
the library calls alone in an engine period; and the transport floor (a WrenchStamped ping-pong
between two processes). No test asserts any of these numbers.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from kb_bringup import engine, run, study
from kb_bringup.scenario import CONFIG_DIR, make_plan
from kb_common.spec import ConfigError
from kb_common.stamps import period_ns

CLK_TCK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK  # utime + stime


class CpuSampler(threading.Thread):
    """CPU seconds of every node process, of this one (the recorder) and of the recorder's bag
    writer process (composed), at the loop's first period and as late as possible before each
    process ends."""

    def __init__(self, r: run.Run):
        super().__init__(daemon=True)
        self.r, self.first, self.last, self.done = r, {}, {}, threading.Event()

    def sample(self) -> dict:
        own = "kb_run process (recorder and the five nodes)" if self.r.composed else "kb_recorder (kb_run process)"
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


def spread(values) -> str:
    v = np.asarray(values, float)
    return f"{np.median(v):.3g} (min {v.min():.3g}, max {v.max():.3g}, n = {v.size})"


# (name, upstream topic, downstream topic, periods later): from the recorder's receipt of the first
# to its receipt of the second, i.e. one hop and the downstream node's work
HOPS = (("d2m2_plant -> tissue_sim", "/d2m2/ee_pose", "/tissue/contact_wrench", 0),
        ("tissue_sim -> force_filter", "/force_sensor/wrench_raw", "/force_sensor/wrench_filtered", 0),
        ("force_filter -> controller", "/force_sensor/wrench_filtered", "/d2m2/wrench_command", 0),
        ("controller -> d2m2_plant", "/d2m2/wrench_command", "/d2m2/ee_pose", 1))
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
    return run.ros_environment()


def pipeline_once(duration: float, composed: bool) -> dict:
    plan = make_plan("paper", "adaptive", duration=duration)
    with tempfile.TemporaryDirectory() as tmp:
        r = run.Run(plan, Path(tmp) / "bag", own_domain(), quiet=True, timing=True, composed=composed)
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
    clock = sorted(arrival_pairs(r.recorder.arrivals["/clock"]))
    loop_wall = (clock[-1][1] - clock[0][1]) / 1e9
    periods = len(clock)
    cpu = {name: (sampler.last[name] - sampler.first[name]) / periods * 1e6 for name in sampler.first}
    return {"rtf_total": duration / wall, "rtf_loop": (duration - 1.0 / plan.rate) / loop_wall,
            "cpu_us": cpu, "hops_us": hop_latencies(r.recorder.arrivals, period_ns(plan.rate))}


# (label, Loop attribute, method): the core modules one engine period runs, in order
STAGES = (("tissue contact (motion, Kelvin-Boltzmann, sensor)", "tissue", "update"),
          ("Kalman filter (filterpy)", "filter", "update"), ("force reference", "reference", "sample"),
          ("controller (CartesianController.update)", "controller", "update"),
          ("plant (RK4 with Pinocchio ABA)", "plant", "advance"))


def _timed(obj, method: str, out: list):
    """Wrap obj.method so that each call's duration (ns) is appended to out."""
    call = getattr(obj, method)

    def timed(*args):
        t0 = time.perf_counter_ns()
        result = call(*args)
        out.append(time.perf_counter_ns() - t0)
        return result
    object.__setattr__(obj, method, timed)  # some stages are frozen dataclasses


def _engine_loop(plan, stages: dict | None = None) -> float:
    """Run plan through the engine's Loop (stage durations into `stages` if given); wall s."""
    loop = engine.Loop(plan.values)
    for label, attr, method in STAGES if stages is not None else ():
        _timed(getattr(loop, attr), method, stages.setdefault(label, []))
    step = period_ns(plan.rate)
    t0 = time.monotonic()
    for i in range(round(plan.duration * plan.rate)):
        loop.step(i * step)
    return time.monotonic() - t0


def engine_once(duration: float) -> dict:
    plan = make_plan("paper", "adaptive", duration=duration)
    rtf = duration / _engine_loop(plan)
    stages = {}
    _engine_loop(plan, stages)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.monotonic()
        if run.execute_inprocess(plan, Path(tmp) / "bag") != 0:
            raise SystemExit("kb_bench: the in-process run failed")
        rtf_bag = duration / (time.monotonic() - t0)
    return {"rtf": rtf, "rtf_bag": rtf_bag, "stages_us": {k: np.array(v) / 1e3 for k, v in stages.items()}}


FLOOR_CALLS = 2000  # periods per timed batch of library_floor


def library_floor(batches: int = 30, calls: int = FLOOR_CALLS) -> np.ndarray:
    """µs per period of the library calls alone that one engine period makes (Pinocchio, filterpy,
    numpy's generator, LAPACK), back to back on the engine's own objects after 1 s of the paper
    run, with none of the Python that links them: what a period would cost if that Python were
    free. One value per batch of `calls` periods."""
    import pinocchio as pin
    from scipy.linalg.lapack import dposv

    from d2m2_description.model import tool_frame_id

    plan = make_plan("paper", "adaptive", duration=1.0)
    loop, step = engine.Loop(plan.values), period_ns(plan.rate)
    for i in range(round(plan.rate)):
        loop.step(i * step)
    plant, ctrl, kf, rng = loop.plant, loop.controller, loop.filter.kf, loop.tissue._rng
    q, v, lwa, fid = plant.state.q, plant.state.v, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED, tool_frame_id(plant.model)
    tau, z, spd = np.zeros(plant.model.nv), np.zeros(3), np.eye(plant.model.nv)

    def period():
        for _ in range(4):  # the plant's RK4 stages (kb_tissue_sim.dynamics)
            pin.computeFrameJacobian(plant.model, plant.data, q, fid, lwa)
            pin.aba(plant.model, plant.data, q, v, tau)
        for model, data in ((plant.model, plant.data), (ctrl.model, ctrl.data)):  # tool_kinematics, twice
            pin.forwardKinematics(model, data, q, v, tau)
            pin.computeJointJacobians(model, data)
            pin.updateFramePlacement(model, data, fid)
            pin.getFrameVelocity(model, data, fid, lwa)
            pin.getFrameClassicalAcceleration(model, data, fid, lwa)
            pin.getFrameJacobian(model, data, fid, lwa)
        pin.crba(ctrl.model, ctrl.data, q)  # dynamics_terms
        pin.nonLinearEffects(ctrl.model, ctrl.data, q, v)
        dposv(spd, spd)  # operational_space's two Cholesky solves
        dposv(spd, spd)
        kf.predict_steadystate()  # the Kalman filter once converged
        kf.update_steadystate(z)
        rng.uniform(-1.0, 1.0, 3)  # the sensor noise

    def batch():
        t0 = time.perf_counter_ns()
        for _ in range(calls):
            period()
        return (time.perf_counter_ns() - t0) / calls / 1e3
    return np.array([batch() for _ in range(batches)])


STUDY_RUNS = 4  # engine runs per timed study


def study_once(duration: float) -> float:
    """Real-time factor of a parameter study as kb_sweep runs it: STUDY_RUNS paper runs (seeds 1, 2, ...)
    spread over one worker per core, all runs' simulated time over the study's wall time."""
    tasks = {i: (make_plan("paper", "adaptive", duration=duration, seed=i + 1).values, duration)
             for i in range(STUDY_RUNS)}
    t0 = time.monotonic()
    outcomes = [summary.outcome for _, (summary, _) in study.spread(study.summarize_run, tasks, os.cpu_count())]
    wall = time.monotonic() - t0
    if outcomes != ["ok"] * STUDY_RUNS:
        raise SystemExit(f"kb_bench: a study run did not end ok: {outcomes}")
    return STUDY_RUNS * duration / wall


def substep_error(duration: float) -> float:
    """Max |ΔFe| (N) between the default plant integration (substeps) and ten RK4 steps per period."""
    forces = []
    for substeps in (make_plan("paper", "adaptive").values["d2m2_plant"]["substeps"], 10):
        plan = make_plan("paper", "adaptive", duration=duration)
        plan.values["d2m2_plant"]["substeps"] = substeps
        forces.append(engine.run(plan.values, duration).f_e)
    return float(np.max(np.abs(forces[0] - forces[1])))


def ping_pong(n: int = 2000) -> np.ndarray:
    """Round trips (µs) of a WrenchStamped to an echo process and back, both on the lean loop."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped

    from kb_common import lean
    from kb_common.qos import LOOP_QOS
    echo = subprocess.Popen([sys.executable, "-m", "kb_bringup.bench", "--echo"], env=dict(os.environ))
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


def percentiles(values) -> str:
    v = np.asarray(values, float)
    return f"{np.percentile(v, 50):.0f} / {np.percentile(v, 99):.0f}"


def machine() -> str:
    cpu = next((ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
                if ln.startswith("model name")), platform.processor())
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, Python {platform.python_version()}"


def _cpu_table(pipes) -> list:
    cpu = {name: [p["cpu_us"].get(name, np.nan) for p in pipes] for name in pipes[0]["cpu_us"]}
    rows = [f"| {name} | {spread(v)} |" for name, v in sorted(cpu.items())]
    return ["| process | CPU per period (µs) |", "|---|---|", *rows,
            "", f"Sum over the processes: {spread([sum(p['cpu_us'].values()) for p in pipes])} µs of CPU per "
            "1000 µs period, on 2 cores.", ""]


def _hop_table(pipes) -> list:
    rows = []
    for name, *_ in HOPS:
        rows.append(f"| {name} | {percentiles(np.concatenate([p['hops_us'][name] for p in pipes]))} |")
    return ["| hop (and the downstream node's work) | p50 / p99 (µs) |", "|---|---|", *rows, ""]


def _library_floor_lines(floor_us: np.ndarray, engine_rtf: float) -> list:
    floor, period = float(np.median(floor_us)), 1e6 / 1000 / engine_rtf
    return [
        "The library calls alone that one period makes (`bench.library_floor`: the plant's four Pinocchio "
        "Jacobian + ABA stages, the two tool-kinematics passes, crba and nonLinearEffects, two LAPACK Cholesky "
        "solves, filterpy's steady-state predict and update, the sensor noise draw), timed back to back on the "
        f"engine's objects with no Python between them: {spread(floor_us)} µs per period (batches of "
        f"{FLOOR_CALLS} periods). If the rest of the engine cost nothing it would run at "
        f"{1000 / floor:.0f}x; at 30x, {1000 / 30 - floor:.0f} µs would be left for all of a period's Python "
        f"(the tissue and reference formulas, the force and update laws, the operational-space algebra, the "
        f"safety checks, the RK4 sums), which now takes {period - floor:.0f} µs of the engine's {period:.0f} µs "
        "period (no bag).", ""]


def report(args, runs, failed, engines, pings, substep_dfe: float, floor_us: np.ndarray, studies: list) -> str:
    stages = {label: np.concatenate([e["stages_us"][label] for e in engines]) for label, *_ in STAGES}
    compute = stages[STAGES[3][0]]
    floor = np.concatenate(pings)
    median = {mode: float(np.median([p["rtf_loop"] for p in runs[mode]])) for mode, _ in MODES}
    cpu_total = {mode: float(np.median([sum(p["cpu_us"].values()) for p in runs[mode]])) for mode, _ in MODES}
    busiest = {mode: max((float(np.median([p["cpu_us"][name] for p in runs[mode]])), name)
                         for name in runs[mode][0]["cpu_us"]) for mode, _ in MODES}
    lines = [
        "# Benchmarks", "",
        f"Written by `make bench` (`kb_bench --repeats {args.repeats} --duration {args.duration:g}`) on "
        f"{time.strftime('%Y-%m-%d')}.", f"Machine: {machine()}.", "",
        f"The paper scenario (config/paper.yaml), adaptive, 1 kHz, {args.duration:g} s simulated per run. "
        "Median (min, max) over the repeats.", "",
        "## Real-time factor (simulated s per wall s; 1.0 is real time)", "",
        "| mode | real-time factor |", "|---|---|",
    ]
    for mode, label in MODES:
        lines += [f"| {label}, lock-step, all topics recorded, start-up included (`kb_run --engine {mode}`) | "
                  f"{spread([p['rtf_total'] for p in runs[mode]])} |",
                  f"| {label}, the loop alone (first to last period) | {spread([p['rtf_loop'] for p in runs[mode]])} |"]
    lines += [
        f"| in-process engine, no bag (`engine.run`) | {spread([e['rtf'] for e in engines])} |",
        f"| in-process engine writing the bag (`kb_run --engine inprocess`) | {spread([e['rtf_bag'] for e in engines])} |",
        f"| parameter study: {STUDY_RUNS} engine runs over {os.cpu_count()} worker processes (kb_sweep's pool), "
        f"all runs' simulated time per wall s | {spread(studies)} |",
        "", f"At the study's median, 100 runs of {args.duration:g} s would take "
        f"{100 * args.duration / np.median(studies) / 60:.1f} min.",
        "", *[f"{len(failed[mode])} of the {args.repeats} `--engine {mode}` runs failed and are left out: "
              + "; ".join(failed[mode]) for mode, _ in MODES if failed[mode]],
        "", "## Where the time goes", "",
        "CPU time per period of each process, µs (user + system, from /proc, over the loop; median (min, max)), "
        "and the latency of each hop of the loop as the recorder receives the topics (all runs pooled).", ""]
    for mode, label in MODES:
        lines += [f"### {label}", "", *_cpu_table(runs[mode]), *_hop_table(runs[mode])]
    lines += [
        "## Controller compute per period (µs, p50 / p99)", "",
        f"`CartesianController.update` (force law, update law, Pinocchio dynamics and operational-space terms), "
        f"in the engine: {percentiles(compute)} µs against a 1000 µs period.", "",
        "## Where the engine's time goes", "",
        "Each core module's call per period in the engine (µs, p50 / p99, all repeats pooled); the rest of a "
        "period is the engine's own glue (building the controller's measurement, the trace).", "",
        "| stage | p50 / p99 (µs) |", "|---|---|", *[f"| {label} | {percentiles(v)} |" for label, v in stages.items()],
        f"| sum of the p50s | {sum(np.percentile(v, 50) for v in stages.values()):.0f} |", "",
        f"At 30x real time a period would have {1e6 / 1000 / 30:.0f} µs.", "",
        *_library_floor_lines(floor_us, float(np.median([e["rtf"] for e in engines]))),
        f"The plant integrates with one RK4 step per period (`substeps: 1`); against ten, the contact force of "
        f"the {args.duration:g} s run differs by at most {substep_dfe:.1e} N.", "",
        "## Transport floor", "",
        f"WrenchStamped ping-pong between two processes on the lean loop: round trip p50 / p99 = "
        f"{percentiles(floor)} µs. A lock-step period needs at least 4 such hops in sequence (plant -> tissue -> "
        "filter -> controller -> plant), each carrying several messages, plus each node's work.", "",
        "## Compared with the floor", "",
        f"- Transport alone: 4 one-way hops at p50 ({4 * np.percentile(floor, 50) / 2:.0f} µs per period) "
        f"would allow {500 / np.percentile(floor, 50):.2f}x real time if the nodes did no work.",
        *[f"- {label}: {cpu_total[mode]:.0f} µs of CPU per 1000 µs period; on 2 cores that allows at most "
          f"{2000 / cpu_total[mode]:.2f}x real time whatever the scheduling; its busiest process, {busiest[mode][1]}, "
          f"spends {busiest[mode][0]:.0f} µs (its Python thread runs on one core at a time). The loop runs at "
          f"{median[mode]:.2f}x." for mode, label in MODES],
        f"- The controller's own compute is {np.percentile(compute, 50):.0f} µs (p50) of each period.", "",
    ]
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="kb_bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--duration", type=float, default=45.0, help="simulated s per run (default: the paper's 45 s)")
    p.add_argument("--out", type=Path, default=CONFIG_DIR.parent / "docs" / "BENCHMARKS.md")
    p.add_argument("--echo", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.echo:
        echo_main()
        return 0
    if args.repeats < 1:
        p.error("--repeats must be >= 1")
    try:
        make_plan("paper", "adaptive", duration=args.duration)
    except ConfigError as err:
        p.error(str(err))
    runs, failed = {}, {}
    for mode, _ in MODES:
        results = [pipeline_once(args.duration, mode == "composed") for _ in range(args.repeats)]
        runs[mode] = [r for r in results if "failed" not in r]
        failed[mode] = [r["failed"] for r in results if "failed" in r]
        if not runs[mode]:
            raise SystemExit(f"kb_bench: every {mode} run failed: {failed[mode]}")
    engines = [engine_once(args.duration) for _ in range(args.repeats)]
    studies = [study_once(args.duration) for _ in range(args.repeats)]
    pings = []
    for _ in range(args.repeats):
        own_domain()
        pings.append(ping_pong())
    text = report(args, runs, failed, engines, pings, substep_error(args.duration), library_floor(),
                  studies)
    args.out.write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
