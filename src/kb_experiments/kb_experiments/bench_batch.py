"""kb_bench_batch: the batched engine beside the single-run engine, written to
docs/results/benchmarks-batch.md (`make bench` runs it after kb_bench).

    kb_bench_batch [--duration 1.0] [--sizes 1 10 100 1000] [--out docs/results/benchmarks-batch.md]

Per-run-period cost (CPU s of the process over the runs' periods) of the single-run engine
(engine.run) and of blocks of each size (batch_engine.run_block), start-up (building each run's
objects) measured apart; the throughput of both cores (one block per worker process, as kb_sweep
hands them); the memory of the largest block (peak RSS of a process of its own); a 10 000-run
Monte Carlo of 30 s extrapolated from them. Paper runs, each its own tissue seed; the blocks also
mixed as a robustness study mixes them (MIXED: laws, tissue models, trackers, command delays).
"""
from __future__ import annotations

import argparse
import copy
import os
import subprocess
import sys
import time
from pathlib import Path

from kb_common.spec import ConfigError
from kb_experiments import study
from kb_experiments.bench import machine
from kb_suite import batch_engine, engine
from kb_suite.scenario import make_plan
from kb_tissue_sim import tissue_models

MC_RUNS, MC_DURATION = 10_000, 30.0  # the Monte Carlo the report extrapolates to
# a mixed block's axes (docs/results/robustness-study.md's wide study): run i takes value i of each, cycled
MIXED = {"law": ("kb_fixed", "kb_adaptive", "kb_identified"), "model": tissue_models.NAMES,
         "tracking_rate": (0.0, 30.0), "command_delay": (0, 1, 2)}


def _values(n: int, duration: float) -> list:
    """n paper runs, tissue seeds 1..n (make_plan's seed: tissue_sim's), copies of one plan."""
    plan = make_plan("paper", "adaptive", duration=duration).values
    runs = [copy.deepcopy(plan) for _ in range(n)]
    for i, v in enumerate(runs):
        v["tissue_sim"]["seed"] = i + 1
    return runs


def _mixed_values(n: int, duration: float) -> list:
    """n paper runs, tissue seeds 1..n, run i the i-th of each of MIXED's axes (cycled; the delays
    shifted every third run, so that each law meets each delay)."""
    return [make_plan("paper", MIXED["law"][i % 3], duration=duration, seed=i + 1, changes={
        "tissue_sim": {"model": MIXED["model"][i % len(MIXED["model"])],
                       "tracking_rate": MIXED["tracking_rate"][i // len(MIXED["model"]) % 2]},
        "d2m2_plant": {"command_delay": MIXED["command_delay"][(i + i // 3) % 3]}}).values for i in range(n)]


def _cpu(fn) -> float:
    t0 = time.process_time()
    fn()
    return time.process_time() - t0


def single_cost(duration: float) -> tuple[float, float]:
    """(start-up CPU s, CPU s per period) of one single-engine run."""
    v = _values(1, duration)[0]
    start = _cpu(lambda: engine.Loop(v))
    total = _cpu(lambda: engine.run(v, duration))
    return start, (total - start) / round(duration * 1000)


def block_cost(n: int, duration: float, values=_values) -> tuple[float, float]:
    """(start-up CPU s per run, CPU s per run-period) of a block of n runs (values(n, duration))."""
    vs = values(n, duration)
    start = _cpu(lambda: [engine.Loop(v) for v in vs]) / n
    total = _cpu(lambda: batch_engine.run_block(vs, duration, [10.0] * n))
    return start, (total / n - start) / round(duration * 1000)


def timed_block(runs: list) -> tuple[float, list]:
    """In a worker: (CPU s, outcomes) of summarize_block over runs."""
    t0 = time.process_time()
    outcomes = [s.outcome for s, _ in study.summarize_block(runs)]
    return time.process_time() - t0, outcomes


def both_cores(n: int, duration: float, jobs: int) -> tuple[float, float]:
    """`jobs` blocks of n runs, one per worker process (kb_sweep's pool): (run-periods per wall s,
    CPU s per run-period in the workers, start-up included)."""
    tasks = {b: ([(v, duration, 10.0, False) for v in _values(n, duration)],) for b in range(jobs)}
    t0 = time.monotonic()
    results = [result for _, result in study.spread(timed_block, tasks, jobs)]
    wall = time.monotonic() - t0
    if {o for _, outcomes in results for o in outcomes} != {"ok"}:
        raise SystemExit("kb_bench_batch: a run of the both-core measure did not end ok")
    periods = jobs * n * round(duration * 1000)
    return periods / wall, sum(cpu for cpu, _ in results) / periods


def block_memory(n: int, duration: float) -> tuple[float, float]:
    """(RSS MB once the n runs' plans are built, peak RSS MB once they ran as one block), in a
    process of its own."""
    code = ("import gc, resource; from kb_experiments import bench_batch as b; from kb_suite import batch_engine; "
            f"vs = b._values({n}, {duration}); gc.collect(); "
            "rss = [int(x.split()[1]) for x in open('/proc/self/status') if x.startswith('VmRSS')][0] / 1024; "
            f"batch_engine.run_block(vs, {duration}, [10.0] * {n}); "
            "print(rss, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    before, peak = (float(x) for x in result.stdout.split()[-2:])
    return before, peak


def report(args, single, blocks, mixed, parallel, memory, load) -> str:
    start_1, period_1 = single
    n_max = max(blocks)
    start_b, period_b = blocks[n_max]
    periods = round(MC_DURATION * 1000)
    throughput, parallel_cpu = parallel
    both_period = parallel_cpu - start_b / round(args.duration * 1000)  # the start-up as measured on one core, apart
    mc_core = MC_RUNS * (start_b + periods * period_b)  # CPU s on one core
    mc_both = MC_RUNS * (start_b + periods * both_period) / args.jobs  # CPU s per core, both cores busy
    mc_wall = MC_RUNS * start_b / args.jobs + MC_RUNS * periods / throughput
    mc_single = MC_RUNS * (start_1 + periods * period_1) / args.jobs
    lines = [
        "# Benchmarks of the batched engine", "",
        f"Written by `kb_bench_batch --duration {args.duration:g} --sizes {' '.join(map(str, args.sizes))}` "
        f"on {time.strftime('%Y-%m-%d')}. Machine: {machine()}; /proc/loadavg {load[0]:.2f} / {load[1]:.2f} / "
        f"{load[2]:.2f} (1, 5, 15 min) at the start, {os.getloadavg()[0]:.2f} at the end: other work on the "
        "cores raises the absolute numbers; the ratios are taken side by side.", "",
        f"The paper scenario, adaptive, 1 kHz, {args.duration:g} s simulated per run, each run its own tissue seed. "
        "CPU time of the process (user + system); start-up (building each run's engine.Loop: its URDF, the "
        "working pose's IK) apart.", "",
        "## Per-run-period cost, one core", "",
        "| engine | block | µs per run-period | x the single engine | simulated s per CPU s | start-up per run (ms) |",
        "|---|---|---|---|---|---|",
        f"| single run (`engine.run`) | - | {period_1 * 1e6:.1f} | 1.0 | {1e-3 / period_1:.1f} | {start_1 * 1e3:.1f} |",
    ]
    for kind, costs in (("", blocks), (", mixed", mixed)):
        for n, (start, period) in costs.items():
            lines.append(f"| batch (`batch_engine.run_block`){kind} | {n} | {period * 1e6:.1f} | "
                         f"{period_1 / period:.1f} | {1e-3 / period:.1f} | {start * 1e3:.1f} |")
    lines += ["", "Mixed: run i of a block takes the i-th value of each of " + ", ".join(
        f"{name} {', '.join(map(str, values))}" for name, values in MIXED.items()) + " (cycled, the delays "
        "shifted every third run; a camera's runs with the controller's tissue filter), as a robustness study's "
        "block holds them."]
    lines += [
        "", "## Both cores", "",
        f"{args.jobs} worker processes, each a block of {n_max} runs (study.spread of study.summarize_block, as "
        f"kb_sweep --engine batch hands them): {both_period * 1e6:.1f} µs of the workers' CPU per run-period, "
        f"the start-up above apart ({period_1 / both_period:.1f}x the single engine's per core, "
        f"{args.jobs * 1e-3 / both_period:.1f} simulated s per s if the {args.jobs} cores were the study's alone); "
        f"measured by the wall clock, with the load above, {throughput / 1000:.1f} simulated s per wall s.", "",
        "## A 10 000-run Monte Carlo of 30 s runs, extrapolated", "",
        f"Not run: extrapolated from the numbers above (blocks of {n_max}), {MC_RUNS} runs x {periods} periods, "
        f"start-up included. On one core: {mc_core / 3600:.2f} h of CPU; on both cores (the both-core CPU cost, "
        f"the cores the study's alone): {mc_both / 3600:.2f} h; at the wall-clock throughput measured under the "
        f"load above: {mc_wall / 3600:.2f} h; the single-run engine on both cores: {mc_single / 3600:.2f} h.", "",
        "## Memory of a block", "",
        f"A process that built {n_max} runs' plans had {memory[0]:.0f} MB resident; running them as one block "
        f"({min(args.duration, 0.05):g} s each) took its peak to {memory[1]:.0f} MB, so the block's state (each "
        f"run's engine.Loop objects, the twins' arrays, the noise drawn 1000 periods ahead) is about "
        f"{(memory[1] - memory[0]) / n_max * 1024:.0f} kB a run, {memory[1] - memory[0]:.0f} MB for the block. It "
        "does not grow with the run's length (running summaries, no traces).", "",
    ]
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="kb_bench_batch", description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=1.0, help="simulated s per run (default: %(default)g)")
    p.add_argument("--sizes", type=int, nargs="+", default=[1, 10, 100, 1000], help="runs per block")
    p.add_argument("--jobs", type=int, default=os.cpu_count(), help="worker processes of the both-core measure")
    p.add_argument("--out", type=Path, default=Path("docs/results/benchmarks-batch.md"))
    args = p.parse_args(argv)
    if min(args.sizes) < 1 or args.jobs < 1:
        p.error("--sizes and --jobs must be >= 1")
    try:
        make_plan("paper", "adaptive", duration=args.duration)
    except ConfigError as err:
        p.error(str(err))
    load = os.getloadavg()
    single = single_cost(args.duration)
    blocks = {n: block_cost(n, args.duration) for n in sorted(args.sizes)}
    mixed = {n: block_cost(n, args.duration, _mixed_values) for n in sorted(args.sizes)}
    parallel = both_cores(max(args.sizes), args.duration, args.jobs)
    memory = block_memory(max(args.sizes), min(args.duration, 0.05))
    text = report(args, single, blocks, mixed, parallel, memory, load)
    args.out.write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
