"""kb_bag_analyze: metrics, the paper's figures and a report from rosbag2 bags of the suite.

    kb_bag_analyze BAG --out DIR [--band N] [--rate HZ] [--window S] [--topic ROLE=/topic ...]
    kb_bag_analyze --compare BAG_A BAG_B [BAG ...] --out DIR [same options]

Errors in the input are reported as one line ``kb_bag_analyze: error: ...`` on stderr, exit 2.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Any, Sequence

from .reading import TOPIC_SPECS, BagData, BagError, parse_topic_overrides, read_bag

PROG = "kb_bag_analyze"


def build_parser() -> argparse.ArgumentParser:
    roles = "\n".join(f"  {s.role:20s} {s.topic}  ({s.msgtype}{', required' if s.required else ''})"
                      for s in TOPIC_SPECS)
    p = argparse.ArgumentParser(
        prog=PROG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Analyse rosbag2 bags (MCAP or sqlite3) of the adaptive Kelvin-Boltzmann "
                    "force-tracking suite: metrics.json, Fig. 4-9 as PNG and report.md.",
        epilog="topic names (override with --topic NAME=/topic, NAME a role or a default topic):\n"
               + roles)
    p.add_argument("bag", nargs="?", help="bag directory (or its metadata.yaml / storage file)")
    p.add_argument("--compare", nargs="+", metavar="BAG",
                   help="two or more bags to analyse and compare side by side")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created)")
    p.add_argument("--band", type=float, default=0.05, metavar="N",
                   help="force-error band in N for the settling time (default 0.05)")
    p.add_argument("--rate", type=float, default=None, metavar="HZ",
                   help="control rate for the loop-timing metrics (default: d2m2_plant."
                        "control_rate recorded in the bag, else the stamps' median spacing)")
    p.add_argument("--window", type=float, default=10.0, metavar="S",
                   help="length of the final window of the *_last<S>s metrics, in s (default 10: *_last10s)")
    p.add_argument("--topic", action="append", default=[], metavar="NAME=/topic",
                   help="read a role from another topic (repeatable)")
    p.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    return p


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_") or "run"


def unique_labels(runs: Sequence[BagData]) -> list[str]:
    """Controller names if they tell the runs apart, else bag names; made unique."""
    labels = [d.controller_label for d in runs]
    if len(set(labels)) != len(labels):
        labels = [d.name for d in runs]
    out: list[str] = []
    for lab in labels:
        lab, base, i = _safe(lab), _safe(lab), 2
        while lab in out:
            lab, i = f"{base}_{i}", i + 1
        out.append(lab)
    return out


def analyse_one(data: BagData, out: Path, args: argparse.Namespace) -> tuple[dict[str, Any], Path]:
    from .figures import write_figures
    from .metrics import compute_metrics
    from .report import write_report

    metrics = compute_metrics(data, band=args.band, rate_override=args.rate, window_s=args.window)
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, allow_nan=False) + "\n")
    figures = write_figures(data, out, args.band, args.window)
    report = write_report(data, metrics, figures, out)
    return metrics, report


def run(args: argparse.Namespace) -> int:
    if args.band is not None and not args.band > 0:
        raise BagError("--band must be > 0")
    if args.rate is not None and not args.rate > 0:
        raise BagError("--rate must be > 0")
    if not args.window > 0:
        raise BagError("--window must be > 0")
    overrides = parse_topic_overrides(args.topic)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise BagError(f"--out {out}: exists and is not a directory")

    if args.compare:
        bags = list(args.compare) + ([args.bag] if args.bag else [])
        if len(bags) < 2:
            raise BagError("--compare needs two or more bags")
        runs = [read_bag(b, overrides) for b in bags]
        labels = unique_labels(runs)
        from .figures import compare_error, compare_estimates
        from .comparison import write_comparison

        all_metrics, reports = [], []
        for data, lab in zip(runs, labels):
            m, rep = analyse_one(data, out / lab, args)
            all_metrics.append(m)
            reports.append(rep)
        figures = {"compare_error": compare_error(runs, out / "compare_error.png", args.band,
                                                  args.window)}
        est = compare_estimates(runs, out / "compare_estimates.png")
        if est is not None:
            figures["compare_estimates"] = est
        (out / "comparison.json").write_text(
            json.dumps(dict(zip(labels, all_metrics)), indent=2, allow_nan=False) + "\n")
        cmp_path = write_comparison(runs, all_metrics, labels, figures, reports, out)
        for lab, m in zip(labels, all_metrics):
            _summary(lab, m)
        print(f"wrote {cmp_path}")
        return 0

    if not args.bag:
        raise BagError("give a BAG, or --compare BAG_A BAG_B")
    data = read_bag(args.bag, overrides)
    metrics, report = analyse_one(data, out, args)
    _summary(data.name, metrics)
    print(f"wrote {out / 'metrics.json'} and {report}")
    return 0


def _summary(label: str, m: dict[str, Any]) -> None:
    from .metrics import LAST_WINDOW_S, window_key
    w = m.get("last_window_s", LAST_WINDOW_S)

    def f(k: str) -> str:
        v = m.get(k)
        return "n/a" if v is None else f"{v:.4g}"
    print(f"{label}: RMS error {f('force_error_rms_N')} N, last {m.get('last_window_s'):g} s "
          f"RMS {f(window_key('force_error_rms_last10s_N', w))} N / peak {f(window_key('force_error_peak_last10s_N', w))} N, "
          + (f"within ±{m.get('force_error_band_N'):g} N after {f('force_error_band_time_s')} s"
             if m.get("force_error_band_time_s") is not None
             else f"not settled within ±{m.get('force_error_band_N'):g} N")
          + (f"; ended in the safe stop at t = {m['safe_stop']['at_s']:.3f} s (error figures up "
             "to it)" if m.get("safe_stop") else "")
          + (f"; ended early: {f('duration_s')} of the planned {f('planned_duration_s')} s"
             if m.get("ended_early") else ""))


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return run(args)
    except BagError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # output directory not writable, disk full, ...
        print(f"{PROG}: error: {exc.filename or ''}: {exc.strerror or exc}".replace(": : ", ": "),
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - never show a traceback to the user
        if args.debug:
            raise
        print(f"{PROG}: internal error: {type(exc).__name__}: {exc} (rerun with --debug for "
              "the traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
