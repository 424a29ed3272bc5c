"""kb_demo (`make demo`): the paper's scenario with the paper's two laws, through all the nodes.

    kb_demo [--duration S] [--seed N] [--engine nodes|composed|inprocess] [--out DIR]

The runs are kb_run --controller fixed and --controller adaptive: the laws kb_fixed (L = 0,
Fig. 6) and kb_adaptive (eq. 10-17, Fig. 7) by name, whatever law the scenario ships (paper.yaml's
is kb_identified). Records DIR/demo_fixed/ and DIR/demo_adaptive/ (DIR: bags/ by default; both replaced if they
are bags), writes the comparison report into DIR/demo_report/ and prints the paper's two results
against their targets (the fixed run's peak error, the adaptive run's RMS and their ratio, θ̂ bounded). --duration, --seed and --engine go to both runs
(kb_run's options of the same names).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from kb_analysis.cli import main as analyze
from kb_analysis.metrics import compute_metrics
from kb_analysis.reading import read_bag
from kb_bringup import run
from kb_experiments import study
from kb_bringup.run_setup import BAGS_DIR

RUNS = ("fixed", "adaptive")  # kb_run --controller: the laws kb_fixed, kb_adaptive (kb_suite.scenario.PAPER_RUNS)


def targets(fixed: dict, adaptive: dict) -> list[tuple[str, bool]]:
    """The paper's two results against their targets: (text, met) for each."""
    ratio = fixed["force_error_rms_last10s_N"] / max(adaptive["force_error_rms_last10s_N"], 1e-12)
    return [
        (f"fixed: peak |Fe - Fd| over the last 10 s = {fixed['force_error_peak_last10s_N']:.3f} N (>= 0.2 N)",
         fixed["force_error_peak_last10s_N"] >= 0.2),
        (f"adaptive: RMS over the last 10 s = {adaptive['force_error_rms_last10s_N']:.4f} N (<= 0.02 N)",
         adaptive["force_error_rms_last10s_N"] <= 0.02),
        (f"fixed / adaptive RMS over the last 10 s = {ratio:.1f} (>= 10)", ratio >= 10.0),
        (f"adaptive: max |u| = {adaptive['control_input_abs_max']:.2f} m/s², θ̂ final = "
         f"{[round(x, 4) for x in adaptive['theta_hat_final']]} (bounded)",
         all(abs(x) < 1e3 for x in adaptive["theta_hat_final"])),
    ]


def parse_args(argv):
    p = argparse.ArgumentParser(prog="kb_demo", description=__doc__.split("\n\n")[0],
                                epilog=__doc__.split("\n\n", 2)[2], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--duration", type=float, help="simulated seconds of each run (default: the scenario's, 45)")
    p.add_argument("--seed", type=int, help="sensor noise seed (default: the scenario's)")
    p.add_argument("--engine", choices=("nodes", "composed", "inprocess"), default="nodes",
                   help="kb_run's engine (default: %(default)s, every node its own process)")
    p.add_argument("--out", type=Path, default=BAGS_DIR, help="directory of the bags and the report (default: bags/)")
    return p.parse_args(argv)


def run_args(args) -> list[str]:
    """The options that both runs get."""
    given = (("--duration", args.duration), ("--seed", args.seed), ("--engine", args.engine))
    return [x for option, value in given if value is not None for x in (option, str(value))]


def main(argv=None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    note = study.window_note("kb_demo", args.duration) if args.duration is not None else None
    if note:
        print(f"{note}; the targets below are the paper's, for its 45 s run", file=sys.stderr)
    bags = {c: args.out / f"demo_{c}" for c in RUNS}
    for controller, bag in bags.items():
        code = run.main(["--controller", controller, "--bag", str(bag), "--overwrite", *run_args(args)])
        if code != 0:
            print(f"kb_demo: the {controller} run failed (status {code})", file=sys.stderr)
            return code
    report = args.out / "demo_report"
    code = analyze(["--compare", str(bags["fixed"]), str(bags["adaptive"]), "--out", str(report)])
    if code != 0:
        return code
    fixed, adaptive = (compute_metrics(read_bag(bags[c])) for c in RUNS)
    how = {"nodes": "the node pipeline", "composed": "the composed node pipeline", "inprocess": "the in-process engine"}
    print(f"\nThe paper's results through {how[args.engine]}:")
    results = targets(fixed, adaptive)
    for text, ok in results:
        print(f"  [{'ok' if ok else 'MISSED'}] {text}")
    print(f"\nReport: {report / 'comparison.md'}")
    return 0 if all(ok for _, ok in results) else 1


if __name__ == "__main__":
    sys.exit(main())
