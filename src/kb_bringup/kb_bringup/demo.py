"""kb_demo (`make demo`): the paper's scenario, fixed and adaptive, through all the nodes.

Records bags/demo_fixed/ and bags/demo_adaptive/, writes the comparison report into
bags/demo_report/ and prints the paper's two results against the targets of the node-suite
issue. Extra arguments go to both runs (e.g. `kb_demo --duration 10`).
"""
from __future__ import annotations

import sys

from kb_analysis.cli import main as analyze
from kb_analysis.metrics import compute_metrics
from kb_analysis.reading import read_bag
from kb_bringup import run
from kb_bringup.run import BAGS_DIR

RUNS = ("fixed", "adaptive")


def targets(fixed: dict, adaptive: dict) -> list[tuple[str, bool]]:
    """The paper's two results as the node-suite issue states them."""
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


def main(argv=None) -> int:
    extra = sys.argv[1:] if argv is None else list(argv)
    bags = {c: BAGS_DIR / f"demo_{c}" for c in RUNS}
    for controller, bag in bags.items():
        code = run.main(["--controller", controller, "--bag", str(bag), "--overwrite", *extra])
        if code != 0:
            print(f"kb_demo: the {controller} run failed (status {code})", file=sys.stderr)
            return code
    report = BAGS_DIR / "demo_report"
    code = analyze(["--compare", str(bags["fixed"]), str(bags["adaptive"]), "--out", str(report)])
    if code != 0:
        return code
    fixed, adaptive = (compute_metrics(read_bag(bags[c])) for c in RUNS)
    print("\nThe paper's results through the node pipeline:")
    results = targets(fixed, adaptive)
    for text, ok in results:
        print(f"  [{'ok' if ok else 'MISSED'}] {text}")
    print(f"\nReport: {report / 'comparison.md'}")
    return 0 if all(ok for _, ok in results) else 1


if __name__ == "__main__":
    sys.exit(main())
