"""kb_ablation: the departures from the printed paper, one at a time, through the in-process engine.

    kb_ablation [--duration 45] [--only NAME ...] [--jobs N]

Runs each variant of the paper scenario with fixed (L = 0) and adaptive gains and prints a
Markdown table of the force error |Fe − Fd| over the last 10 s (the whole run if it is shorter,
which it then says); the runs are spread over N
worker processes (default: one per core). The engine runs the same core
modules as the node pipeline and gives the same contact force (see docs/results/benchmarks.md).
"""
from __future__ import annotations

import argparse
import sys

from kb_experiments import study
from kb_suite.scenario import make_plan
from kb_common.spec import ConfigError

CONTROLLER = "adaptive_force_controller"
# name: (what it is, parameter changes per node)
VARIANTS = {
    "printed": ("the paper's printed gains: k = 3, eq. 15-16 regressor F̈s, Ḟs",
                {CONTROLLER: {"k": 3.0, "regressor": "sliding"}}),
    "printed_5kHz": ("printed gains at a 5 kHz control rate",
                     {CONTROLLER: {"k": 3.0, "regressor": "sliding"}, "rate": 5000.0}),
    "printed_5kHz_raw": ("printed gains at 5 kHz with a near-raw derivative filter, q = 1e13",
                         {CONTROLLER: {"k": 3.0, "regressor": "sliding"}, "force_filter": {"jerk_density": 1.0e13},
                          "rate": 5000.0}),
    "k3_reference": ("k = 3 with the reference regressor", {CONTROLLER: {"k": 3.0}}),
    "k3_raw": ("k = 3, reference regressor, near-raw derivative filter q = 1e13",
               {CONTROLLER: {"k": 3.0}, "force_filter": {"jerk_density": 1.0e13}}),
    "k05_sliding": ("k = 0.5 with the printed regressor F̈s, Ḟs", {CONTROLLER: {"regressor": "sliding"}}),
    "chosen": ("k = 0.5, reference regressor F̈d, Ḟd, Kalman q = 1e8 (config/paper.yaml)", {}),
    "slow_filter": ("chosen, with a slower Kalman filter, q = 1e6", {"force_filter": {"jerk_density": 1.0e6}}),
    "fast_filter": ("chosen, with a faster Kalman filter, q = 1e11", {"force_filter": {"jerk_density": 1.0e11}}),
}


def scenario_values(controller: str, changes: dict, duration: float) -> dict:
    nodes = {k: v for k, v in changes.items() if k != "rate"}
    return make_plan("paper", controller, duration=duration, rate=changes.get("rate"), changes=nodes).values


def cells(s: study.Summary) -> tuple:
    """The table's RMS, peak and max |u| cells of a run."""
    if s.outcome == "ok":
        return f"{s.rms_error:.4f}", f"{s.peak_error:.4f}", f"{s.max_abs_u:.1f}"
    if s.outcome == "unstable":
        return ("unstable",) * 2 + (f"{s.max_abs_f_e:.3g}",)
    text = f"safe stop at {s.safe_stop_at:.2f} s: {s.detail}" if s.outcome == "safe stop" else s.detail
    return (text,) * 2 + ("-",)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="kb_ablation", description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=45.0)
    p.add_argument("--only", nargs="+", choices=sorted(VARIANTS))
    p.add_argument("--jobs", type=int, default=study.cores(),
                   help="worker processes (default and most: one per core this process may run on)")
    args = p.parse_args(argv)
    if args.jobs < 1:
        p.error("--jobs must be >= 1")
    args.jobs = study.capped_jobs("kb_ablation", args.jobs)
    names = args.only or list(VARIANTS)
    try:
        tasks = {(n, c): (scenario_values(c, VARIANTS[n][1], args.duration), args.duration)
                 for n in names for c in ("fixed", "adaptive")}
    except ConfigError as err:
        p.error(str(err))
    note = study.window_note("kb_ablation", args.duration)
    if note:
        print(note, file=sys.stderr)
    print("| variant | what | fixed RMS (N) | fixed peak (N) | adaptive RMS (N) | adaptive peak (N) | adaptive max abs u |")
    print("|---|---|---|---|---|---|---|")
    done, printed = {}, 0
    try:
        for key, (summary, _) in study.spread(study.summarize_run, tasks, args.jobs):
            done[key] = cells(summary)
            while printed < len(names) and all((names[printed], c) in done for c in ("fixed", "adaptive")):
                name = names[printed]  # in table order, each as soon as both of its runs are done
                fixed, adaptive = done[name, "fixed"], done[name, "adaptive"]
                print(f"| {name} | {VARIANTS[name][0]} | {fixed[0]} | {fixed[1]} | {adaptive[0]} | {adaptive[1]} | "
                      f"{adaptive[2]} |", flush=True)
                printed += 1
    except (study.Stopped, study.WorkerDied) as err:
        return study.ended("kb_ablation", err, f"{printed} of {len(names)} variants printed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
