"""kb_bench (`make bench`): where the time of a run goes; writes docs/results/benchmarks.md.

    kb_bench [--repeats 3] [--duration 45] [--out docs/results/benchmarks.md]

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
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from kb_experiments.bench_engine import FLOOR_CALLS, STAGES, STUDY_RUNS, engine_once, library_floor, study_once, substep_error
from kb_experiments.bench_pipeline import HOPS, MODES, own_domain, ping_pong, pipeline_once
from kb_suite.scenario import make_plan
from kb_common.spec import ConfigError

def spread(values) -> str:
    v = np.asarray(values, float)
    return f"{np.median(v):.3g} (min {v.min():.3g}, max {v.max():.3g}, n = {v.size})"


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
        "The batched engine of parameter studies (kb_sweep --engine batch) has its own: "
        "[benchmarks-batch.md](benchmarks-batch.md) (`kb_bench_batch`, also run by `make bench`).", "",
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
    p.add_argument("--out", type=Path, default=Path("docs/results/benchmarks.md"))
    args = p.parse_args(argv)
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
