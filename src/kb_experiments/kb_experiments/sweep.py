"""kb_sweep: a parameter study through the in-process engine, one CSV row per run.

    kb_sweep [--param NODE.NAME V [V ...]] ... [--sample NODE.NAME LO HI] ... [--runs N]
             [--sample-seed S] [--scenario paper] [--controller C [C ...]]
             [--duration S] [--window 10] [--jobs N | --scheduler tcp://HOST:PORT] [--engine batch|inprocess]
             [--block N] [--large] [--quiet] > study.csv

Runs every combination of the given values (a grid, the last --param varying fastest;
`--param tissue_sim.seed 1 2 3` repeats it over seeds) on the scenario, with each --controller
given (fastest of all: fixed and adaptive are the paper's laws kb_fixed and kb_adaptive, any
other a law by its name; without --controller the scenario's law, named in the CSV), spread over N worker processes (default: one per core;
at most the cores this process may run on, and no more than the study has tasks). A Monte Carlo
study adds --sample: each grid point is drawn --runs times (default 1), each draw giving every
sampled parameter a value uniform in [LO, HI] (an integer one: each of LO..HI equally likely) from a generator
seeded with --sample-seed (default 0), in run order, so a study is the same whatever --jobs;
every controller runs the same draw (paired runs). A parameter that several nodes share (control_rate) is given
without a node: `--param control_rate 1000.0 5000.0`; a tissue model's parameter keeps its dotted name,
`--sample tissue_sim.kelvin_voigt.stiffness 50 150`; lists go in a scenario file. Every value is
checked as the node would check it before the first run starts. A study of more than MAX_RUNS
(100000) runs, its grid points times --runs times the controllers, is refused (exit 2) before any
is planned, unless --large is given; a progress line on stderr says how far the planning got
every 2 s, and the study's size as its runs start.

Output: one CSV row per run on stdout, written as each run ends (so in the order runs end;
`run` is the run's place in the grid). Columns: run, scenario, controller, duration_s, window_s
(the error figures' window: --window, or the run's length if shorter),
the swept parameters (the --param ones, then the --sample ones, named `NODE.NAME (sampled)`), outcome, detail, force_error_rms_window_N and force_error_peak_window_N
(Fe - Fd over the run's last window_s, the whole run if it is shorter), max_abs_f_e_N (the true
contact force; the safe stop acts on the filtered one), max_abs_u_m_s2 (u_limit, 50 by default,
when saturated), theta_hat_1..3 at the end, safe_stop_at_s, wall_s (--engine batch: the run's block's wall
time / its runs).
Outcomes: ok; safe stop (detail: the reason; no error figures); fault (the force filter ended
the run); unstable (|Fe| above 100 N or not finite); error (the run raised; detail says what).

--scheduler: the same study on a Dask cluster (docs/STUDIES.md), its runs cut into blocks as for
--jobs, each a task handed out when a worker thread is free; the rows come as blocks end. A block whose
worker dies is run again (once, if the scheduler has allowed-failures 1), then its runs end `error`.

SIGTERM: no other run starts, and the runs in progress end at once with their worker processes,
unwritten (the rows of the runs that ended are written; on a cluster: the blocks running are
cancelled). Ctrl-C: no other run starts, the runs in progress finish and are written; a second
signal ends those still running with their worker processes, unwritten. Exit status:
0; 1 if a run raised or a worker died (a cluster: or the scheduler was lost); 2 for bad arguments
or an unreachable --scheduler; 130 / 143 when stopped by Ctrl-C /
SIGTERM; 141 if stdout was closed (e.g. `| head`).
"""
from __future__ import annotations

import argparse
import csv
import math
import re
import sys
import time

import numpy as np

from kb_experiments import study
from kb_suite.scenario import CONTROLLERS, make_plan
from kb_experiments.study_csv import SAMPLED, header, stdout_closed
from kb_experiments.sweep_args import draw, grid, node_changes, samplers
from kb_common.spec import ConfigError

MAX_RUNS = 100_000  # runs of a study (grid points x --runs x controllers) without --large: hours of a 2-core machine
PROGRESS_S = 2.0  # s, how often the planning of a large study says how far it got
NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)(e[-+]?\d+)?$", re.IGNORECASE)  # -1, -0.5, -1e-3: values, not options


def parse_args(argv):
    p = argparse.ArgumentParser(prog="kb_sweep", description=__doc__.split("\n\n")[0],
                                epilog=__doc__.split("\n\n", 2)[2], formatter_class=argparse.RawDescriptionHelpFormatter)
    p._negative_number_matcher = NUMBER  # argparse's own takes -1e-3 for an option
    p.add_argument("--param", nargs="+", action="append", default=[], metavar=("NODE.NAME", "V"),
                   help="a parameter and its values (repeat for a grid)")
    p.add_argument("--sample", nargs=3, action="append", default=[], metavar=("NODE.NAME", "LO", "HI"),
                   help="a parameter drawn uniformly in [LO, HI] for each run (repeat for several)")
    p.add_argument("--runs", type=int, default=1, help="runs of each grid point, each with its own samples")
    p.add_argument("--large", action="store_true", help=f"run a study of more than {MAX_RUNS} runs (refused without)")
    p.add_argument("--sample-seed", type=int, default=0, help="seed of the sampled values (default: 0)")
    p.add_argument("--scenario", default="paper", help="parameter file, or its name in config/ (default: paper)")
    p.add_argument("--controller", choices=CONTROLLERS, nargs="+", default=[None],
                   help="controllers to run (a grid axis): fixed / adaptive, the paper's laws kb_fixed / "
                        "kb_adaptive, or a law's name (default: the scenario's law)")
    p.add_argument("--duration", type=float, help="simulated seconds per run (default: the scenario's)")
    p.add_argument("--window", type=float, default=study.LAST_S,
                   help="final window of the error figures, s (default: %(default)g)")
    p.add_argument("--end-at-safe-stop", action="store_true",
                   help="end a run when its safe stop latches (max_abs_* then cover the run up to the stop)")
    p.add_argument("--jobs", type=int, default=study.cores(),
                   help="worker processes (default and most: one per core this process may run on)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run the study on a Dask cluster: its scheduler's "
                   "tcp://HOST:PORT (docs/STUDIES.md); unreachable within 5 s: exit 2")
    p.add_argument("--engine", choices=study.ENGINES, default="batch",
                   help="batch (default): each worker advances a block of runs of one structure together, "
                        "each run's row that of the in-process engine but its wall_s, the block's wall / its runs; "
                        "inprocess: one run after the other")
    p.add_argument("--block", type=int,
                   help="--engine batch: at most this many runs per block, each block batched whatever its size "
                        f"(default: {study.BLOCK}, or fewer so that every worker, or every worker thread of a "
                        "--scheduler's cluster, has a block; a block of fewer than "
                        f"{study.MIN_BATCH} runs of one structure then runs run by run, which is faster there)")
    args = p.parse_args(argv)
    if args.jobs < 1:
        p.error("--jobs must be >= 1")
    if not args.window > 0:
        p.error("--window must be > 0")
    if any(len(entry) < 2 for entry in args.param):
        p.error("--param needs a name and at least one value")
    if not args.param and not args.sample:
        p.error("give at least one --param or --sample")
    if args.runs < 1:
        p.error("--runs must be >= 1")
    if args.block is not None and args.block < 1:
        p.error("--block must be >= 1")
    return args


def planned_runs(args) -> int:
    """The study's number of runs, counted before any is planned; ConfigError past MAX_RUNS without --large."""
    points = math.prod(len(texts) for _, *texts in args.param)
    controllers = len(dict.fromkeys(args.controller))
    n = points * args.runs * controllers
    if n > MAX_RUNS and not args.large:
        raise ConfigError(f"the study is {n} runs ({points} grid point(s) x --runs {args.runs} x {controllers} "
                          f"controller(s)), past the limit of {MAX_RUNS} (kb_sweep.MAX_RUNS); give --large to run it")
    return n


def plans(args, say=lambda done: None) -> tuple[list, dict, list]:
    """The columns, every run's (values, duration) and (its controller, the values it shows), each
    run checked before any starts (say(runs planned) every PROGRESS_S); ConfigError."""
    names, points = grid(args.param)
    said = time.monotonic()
    sampled_names, sampled = samplers(args.sample, names)
    rng = np.random.default_rng(args.sample_seed)
    tasks, shown = {}, []
    for changes, values in points:
        for _ in range(args.runs):
            drawn = draw(rng, sampled)
            run_changes = node_changes(drawn)[0]
            for node, given in changes.items():
                run_changes.setdefault(node, {}).update(given)
            for controller in dict.fromkeys(args.controller):  # paired: each draw with every controller
                plan = make_plan(args.scenario, controller, duration=args.duration, changes=run_changes)
                tasks[len(tasks)] = (plan.values, plan.duration, args.window, args.end_at_safe_stop)
                shown.append((plan.controller, [*values, *(v for *_, v in drawn)]))
            if time.monotonic() - said > PROGRESS_S:
                said = time.monotonic()
                say(len(tasks))
    return names + [n + SAMPLED for n in sampled_names], tasks, shown


def row(i: int, fixed: list, shown: tuple, s: study.Summary, wall: float) -> list:
    figures = (s.rms_error, s.peak_error, s.max_abs_f_e, s.max_abs_u, *s.theta_hat, s.safe_stop_at)
    scenario, *rest = fixed
    controller, values = shown
    return [i, scenario, controller, *rest, *values, s.outcome, s.detail,
            *("" if math.isnan(x) else repr(x) for x in figures), f"{wall:.3f}"]


def study_runs(args, tasks: dict):
    """(run, (Summary, wall s)) as runs end: over --jobs worker processes, or the --scheduler's cluster
    (cluster.Unreachable, a ConfigError, if nothing answers there)."""
    if not args.scheduler:
        return study.spread_runs(tasks, args.jobs, args.engine, *study.block_sizes(args.block))
    from kb_experiments import cluster  # distributed takes seconds to import: only for a cluster study
    client = cluster.connect(args.scheduler)
    for line in [] if args.quiet else cluster.notes(client):
        print(line, file=sys.stderr)
    block, min_batch = study.block_sizes(args.block)
    return cluster.spread(client, tasks, block, engine=args.engine, min_batch=min_batch)


def _say(args, line: str):
    if not args.quiet:
        print(f"kb_sweep: {line}", file=sys.stderr, flush=True)


def main(argv=None) -> int:
    args = parse_args(argv)
    if not args.scheduler:
        args.jobs = study.capped_jobs("kb_sweep", args.jobs)
    try:
        n = planned_runs(args)
        names, tasks, shown = plans(args, lambda done: _say(args, f"planning {n} runs: {done} checked"))
        runs = study_runs(args, tasks)
    except ConfigError as err:  # a bad argument, or the --scheduler unreachable
        print(f"kb_sweep: error: {err}", file=sys.stderr)
        return 2
    _say(args, f"planned {n} runs; starting them on {args.scheduler or f'{min(args.jobs, n)} worker process(es)'}")
    duration = tasks[0][1]
    note = study.window_note("kb_sweep", duration, args.window)
    if note and not args.quiet:
        print(note, file=sys.stderr)
    fixed = [args.scenario, repr(duration), repr(min(args.window, duration))]
    out = csv.writer(sys.stdout, lineterminator="\n")
    counts, t0 = {}, time.monotonic()
    try:
        out.writerow(header(names))
        sys.stdout.flush()
        for i, (summary, wall) in runs:
            out.writerow(row(i, fixed, shown[i], summary, wall))
            sys.stdout.flush()  # each row as soon as its run ends: a stopped study keeps them
            counts[summary.outcome] = counts.get(summary.outcome, 0) + 1
            if summary.outcome == "error":
                print(f"kb_sweep: error in run {i}: {summary.detail}", file=sys.stderr, flush=True)
            elif not args.quiet:
                print(f"kb_sweep: run {i} done ({summary.outcome}), {sum(counts.values())} of {len(tasks)}",
                      file=sys.stderr, flush=True)
    except (study.Stopped, study.WorkerDied) as err:
        return study.ended("kb_sweep", err, f"{sum(counts.values())} of {len(tasks)} runs written")
    except BrokenPipeError:  # the reader went away (| head): stop, quietly on stdout
        stdout_closed()
        print(f"kb_sweep: stdout was closed: {sum(counts.values())} of {len(tasks)} runs written; the study stops",
              file=sys.stderr)
        return 141
    finally:
        runs.close()  # a study that stops early lets the runs in progress end
    tally = ", ".join(f"{n} {k}" for k, n in sorted(counts.items()))
    print(f"kb_sweep: {len(tasks)} runs in {time.monotonic() - t0:.1f} s wall on "
          f"{f'the cluster at {args.scheduler}' if args.scheduler else f'{args.jobs} worker(s)'}: {tally}",
          file=sys.stderr)
    return 1 if counts.get("error") else 0


if __name__ == "__main__":
    sys.exit(main())
