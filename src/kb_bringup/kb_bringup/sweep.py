"""kb_sweep: a parameter study through the in-process engine, one CSV row per run.

    kb_sweep --param NODE.NAME V [V ...] [--param ...] [--scenario paper] [--controller adaptive]
             [--duration S] [--window 10] [--jobs N] [--quiet] > study.csv

Runs every combination of the given values (a grid, the last --param varying fastest;
`--param tissue_sim.seed 1 2 3` repeats it over seeds) on the scenario, spread over N worker
processes (default: one per core). A parameter that several nodes share (control_rate) is given
without a node: `--param control_rate 1000.0 5000.0`; lists go in a scenario file. Every value is
checked as the node would check it before the first run starts.

Output: one CSV row per run on stdout, written as each run ends (so in the order runs end;
`run` is the run's place in the grid). Columns: run, scenario, controller, duration_s, window_s
(the error figures' window: --window, or the run's length if shorter),
the swept parameters, outcome, detail, force_error_rms_window_N and force_error_peak_window_N
(Fe - Fd over the run's last window_s, the whole run if it is shorter), max_abs_f_e_N (the true
contact force; the safe stop acts on the filtered one), max_abs_u_m_s2 (u_limit, 50 by default,
when saturated), theta_hat_1..3 at the end, safe_stop_at_s, wall_s.
Outcomes: ok; safe stop (detail: the reason; no error figures); fault (the force filter ended
the run); unstable (|Fe| above 100 N or not finite); error (the run raised; detail says what).

Ctrl-C or SIGTERM: no other run starts, the runs in progress finish and are written. Exit status:
0; 1 if a run raised or a worker died; 2 for bad arguments; 130 / 143 when stopped by Ctrl-C /
SIGTERM; 141 if stdout was closed (e.g. `| head`).
"""
from __future__ import annotations

import argparse
import csv
import itertools
import math
import os
import re
import sys
import time

from kb_bringup import study
from kb_bringup.scenario import make_plan
from kb_bringup.study_csv import header, stdout_closed
from kb_bringup.suite import NODES
from kb_common.spec import SEQUENCES, ConfigError

# parameters that change no figure of an engine run
NOT_SWEPT = {"duration": "the run length is --duration", "realtime": "the engine runs in lock-step",
             "stale_periods": "it acts in real time only, and the engine runs in lock-step",
             "autostart": "the engine has no lifecycle", "frame_id": "it names the messages' frame only",
             "command_timeout": "it is the node pipeline's wall-clock watchdog",
             "wait_for_nodes": "it is the node pipeline's start-up", "run_id": "it is the node pipeline's start-up",
             "record_window": "it is the node pipeline's flow control"}
NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)(e[-+]?\d+)?$", re.IGNORECASE)  # -1, -0.5, -1e-3: values, not options


def _owners(name: str) -> list:
    return [n for n in NODES if any(p.name == name for p in n.specs)]


def _param(node, name: str):
    return next(p for p in node.specs if p.name == name)


def target(spec: str) -> tuple[list, str]:
    """NODE.NAME (or NAME, if several nodes share it) -> (the nodes that get it, NAME)."""
    node_name, dot, name = spec.rpartition(".")
    if name in NOT_SWEPT:
        raise ConfigError(f"{spec} cannot be swept: {NOT_SWEPT[name]}")
    owners = _owners(name)
    if not dot:
        if len(owners) < 2:
            raise ConfigError(f"give {spec!r} as NODE.{name}" + (f" ({owners[0].name}.{name})" if owners else ""))
        return owners, name
    node = next((n for n in NODES if n.name == node_name), None)
    if node is None:
        raise ConfigError(f"{spec}: no node of the suite is called {node_name!r} "
                          f"(nodes: {', '.join(n.name for n in NODES)})")
    if node not in owners:
        raise ConfigError(f"{spec}: node {node_name} has no parameter {name!r} "
                          f"(it has: {', '.join(p.name for p in node.specs)})")
    if len(owners) > 1:
        raise ConfigError(f"{spec}: {name} is shared by {', '.join(n.name for n in owners)}: "
                          f"give it without a node, --param {name} ...")
    return owners, name


KINDS = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}


def typed(spec: str, default, text: str):
    """text as the parameter's type (ROS 2's rule: an integer is not a double)."""
    try:
        if isinstance(default, bool):
            if text.lower() not in ("true", "false"):
                raise ValueError
            return text.lower() == "true"
        if isinstance(default, SEQUENCES):
            raise ConfigError(f"{spec} is a list: set it in a scenario file (--scenario), not on the command line")
        return type(default)(text)
    except ValueError:
        raise ConfigError(f"{spec}={text!r} is not {KINDS[type(default)]}") from None


def _checked(spec: str, param, text: str):
    value = typed(spec, param.default, text)
    reason = param.problem(value)
    if reason:
        raise ConfigError(f"--param {spec}: {reason}")
    return value


def grid(params: list) -> tuple[list, list]:
    """--param lists -> (column names, [changes per run]): every combination, the last --param varying fastest."""
    names, axes = [], []
    for spec, *texts in params:
        nodes, name = target(spec)
        if spec in names:
            raise ConfigError(f"--param {spec} is given twice")
        param = _param(nodes[0], name)
        names.append(spec)
        axes.append([(nodes, name, _checked(spec, param, t)) for t in texts])
    points = []
    for combo in itertools.product(*axes):
        changes = {}
        for nodes, name, value in combo:
            for node in nodes:
                changes.setdefault(node.name, {})[name] = value
        points.append((changes, [value for *_, value in combo]))
    return names, points


def parse_args(argv):
    p = argparse.ArgumentParser(prog="kb_sweep", description=__doc__.split("\n\n")[0],
                                epilog=__doc__.split("\n\n", 2)[2], formatter_class=argparse.RawDescriptionHelpFormatter)
    p._negative_number_matcher = NUMBER  # argparse's own takes -1e-3 for an option
    p.add_argument("--param", nargs="+", action="append", required=True, metavar=("NODE.NAME", "V"),
                   help="a parameter and its values (repeat for a grid)")
    p.add_argument("--scenario", default="paper", help="parameter file, or its name in config/ (default: paper)")
    p.add_argument("--controller", choices=("fixed", "adaptive"), default="adaptive")
    p.add_argument("--duration", type=float, help="simulated seconds per run (default: the scenario's)")
    p.add_argument("--window", type=float, default=study.LAST_S,
                   help="final window of the error figures, s (default: %(default)g)")
    p.add_argument("--jobs", type=int, default=os.cpu_count(), help="worker processes (default: one per core)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    args = p.parse_args(argv)
    if args.jobs < 1:
        p.error("--jobs must be >= 1")
    if not args.window > 0:
        p.error("--window must be > 0")
    if any(len(entry) < 2 for entry in args.param):
        p.error("--param needs a name and at least one value")
    return args


def plans(args) -> tuple[list, dict, list]:
    """The columns, every run's (values, duration) and the values it shows, each run checked
    before any starts; ConfigError."""
    names, points = grid(args.param)
    tasks = {}
    for i, (changes, _) in enumerate(points):
        plan = make_plan(args.scenario, args.controller, duration=args.duration, changes=changes)
        tasks[i] = (plan.values, plan.duration, args.window)
    return names, tasks, [shown for _, shown in points]


def row(i: int, fixed: list, shown: list, s: study.Summary, wall: float) -> list:
    figures = (s.rms_error, s.peak_error, s.max_abs_f_e, s.max_abs_u, *s.theta_hat, s.safe_stop_at)
    return [i, *fixed, *shown, s.outcome, s.detail, *("" if math.isnan(x) else repr(x) for x in figures),
            f"{wall:.3f}"]


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        names, tasks, shown = plans(args)
    except ConfigError as err:
        print(f"kb_sweep: error: {err}", file=sys.stderr)
        return 2
    duration = tasks[0][1]
    note = study.window_note("kb_sweep", duration, args.window)
    if note and not args.quiet:
        print(note, file=sys.stderr)
    fixed = [args.scenario, args.controller, repr(duration), repr(min(args.window, duration))]
    out = csv.writer(sys.stdout, lineterminator="\n")
    counts, t0 = {}, time.monotonic()
    runs = study.spread(study.summarize_run, tasks, args.jobs)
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
    print(f"kb_sweep: {len(tasks)} runs in {time.monotonic() - t0:.1f} s wall on {args.jobs} worker(s): {tally}",
          file=sys.stderr)
    return 1 if counts.get("error") else 0


if __name__ == "__main__":
    sys.exit(main())
