"""kb_sweep_summary: a kb_sweep study in groups of runs, one CSV row a group.

    kb_sweep_summary STUDY.csv [--by COLUMN ...] [--threshold N] [--map X Y --out DIR] > summary.csv

Groups the runs of a kb_sweep CSV by the swept columns given with --by (default: every swept
column except the seeds, `*.seed`, which are the replicates, and the --sample columns, `* (sampled)`,
a value per draw; `--by` alone: all runs in one group)
and writes one CSV row per group, in the grid's order: scenario, controller, duration_s, window_s,
the group's values, runs (how many), the count of each outcome (ok, safe_stop, fault, unstable,
error), then for each figure (force_error_rms_window_N, force_error_peak_window_N, max_abs_f_e_N,
max_abs_u_m_s2) its mean, std (sample, n - 1), min and max over the group's ok runs (empty where
there are too few). Runs that did not end ok are counted, not averaged. `--threshold N` adds
share_ok_under_N_N: the share of the group's runs that ended ok with force_error_rms_window_N
below N newtons. `--map X Y --out DIR` (repeatable) also writes DIR/map_X__Y.png, a heatmap of the
force error over swept columns X and Y (a sampled column may be named without its " (sampled)"),
one panel per controller, the runs that did not end ok marked (kb_experiments/sweep_maps.py); the
PNGs written are listed on stderr.

Errors (no such file, not a kb_sweep CSV, a bad row, an unknown --by column) are one line
`kb_sweep_summary: error: ...` on stderr, exit 2. A last line cut short (a study killed while it
wrote) is left out with a warning.
"""
from __future__ import annotations

import argparse
import csv
import io
import math
import statistics
import sys
from pathlib import Path

from kb_experiments.study_csv import LEADING, OUTCOMES, SAMPLED, stdout_closed, swept_of

PROG = "kb_sweep_summary"
STATS = ("mean", "std", "min", "max")
AVERAGED = ("force_error_rms_window_N", "force_error_peak_window_N", "max_abs_f_e_N", "max_abs_u_m_s2")


class StudyError(Exception):
    """The study file cannot be summarized; the message says why."""


def read_study(path: str) -> tuple[list, list]:
    """(the swept columns, the runs as dicts in the grid's order); StudyError."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            text = f.read()
    except (OSError, UnicodeDecodeError) as err:
        raise StudyError(f"cannot read {path}: {err}") from None
    reader = csv.reader(io.StringIO(text, newline=""))
    rows = [(reader.line_num, fields) for fields in reader]
    if not rows:
        raise StudyError(f"{path} is empty: a kb_sweep CSV starts with its header")
    (_, columns), rows = rows[0], rows[1:]
    try:
        swept = swept_of(columns)
    except ValueError as err:
        raise StudyError(f"{path}: {err}") from None
    if rows and len(rows[-1][1]) != len(columns) and not text.endswith("\n"):
        print(f"{PROG}: warning: {path}: its last line is cut short (the study was killed while it wrote?); "
              "left out", file=sys.stderr)
        rows = rows[:-1]
    runs = [_run(path, line, columns, fields) for line, fields in rows]
    if not runs:
        raise StudyError(f"{path} holds no runs (a study stopped before its first run ended?)")
    _check_unique(path, runs)
    return swept, sorted(runs, key=lambda r: r["run"])


def _run(path: str, line: int, columns: list, fields: list) -> dict:
    where = f"{path}, line {line}"
    if len(fields) != len(columns):
        raise StudyError(f"{where}: {len(fields)} fields, the header has {len(columns)}")
    run = dict(zip(columns, fields))
    try:
        run["run"] = int(run["run"])
    except ValueError:
        raise StudyError(f"{where}: run {run['run']!r} is not an integer") from None
    if run["outcome"] not in OUTCOMES:
        raise StudyError(f"{where}: outcome {run['outcome']!r} is none of {', '.join(OUTCOMES)}")
    if run["outcome"] == "ok":
        for name in AVERAGED:
            run[name] = _number(where, name, run[name])
    return run


def _number(where: str, name: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise StudyError(f"{where}: {name} = {text!r} is not a finite number, in a run that ended ok")
    return value


def _check_unique(path: str, runs: list):
    seen = set()
    for r in runs:
        if r["run"] in seen:
            raise StudyError(f"{path}: run {r['run']} appears twice (two studies in one file?)")
        seen.add(r["run"])


def groups(runs: list, by: list) -> dict:
    """{(leading values, by values): [runs]}, in the order of each group's first run."""
    out = {}
    for r in runs:
        key = tuple(r[c] for c in (*LEADING[1:], *by))
        out.setdefault(key, []).append(r)
    return out


def stats(values: list) -> list:
    if not values:
        return [""] * len(STATS)
    std = statistics.stdev(values) if len(values) > 1 else math.nan
    return ["" if math.isnan(x) else repr(x) for x in (statistics.fmean(values), std, min(values), max(values))]


def summary_row(key: tuple, runs: list, threshold: float | None = None) -> list:
    ok = [r for r in runs if r["outcome"] == "ok"]
    counts = [sum(r["outcome"] == o for r in runs) for o in OUTCOMES]
    share = [] if threshold is None else [repr(sum(r["outcome"] == "ok" and r[AVERAGED[0]] < threshold
                                                   for r in runs) / len(runs))]
    return [*key, len(runs), *counts, *(x for name in AVERAGED for x in stats([r[name] for r in ok])), *share]


def summary_header(by: list, threshold: float | None = None) -> list:
    share = [] if threshold is None else [f"share_ok_under_{threshold:g}_N"]
    return [*LEADING[1:], *by, "runs", *(o.replace(" ", "_") for o in OUTCOMES),
            *(f"{name}_{s}" for name in AVERAGED for s in STATS), *share]


def parse_args(argv):
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0],
                                epilog=__doc__.split("\n\n", 2)[2], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("study", help="a CSV written by kb_sweep")
    p.add_argument("--by", nargs="*", metavar="COLUMN",
                   help="swept columns to group by (default: all but *.seed and the sampled ones; none: one group)")
    p.add_argument("--threshold", type=float, metavar="N", help="add the share of runs ok under N newtons")
    p.add_argument("--map", nargs=2, action="append", default=[], metavar=("X", "Y"),
                   help="a heatmap of the force error over swept columns X and Y (repeatable; needs --out)")
    p.add_argument("--out", type=Path, help="directory of the --map PNGs (created)")
    p.add_argument("--bins", type=int, default=6, help="bins of a numeric --map axis (default: %(default)s)")
    args = p.parse_args(argv)
    if args.threshold is not None and not (math.isfinite(args.threshold) and args.threshold > 0):
        p.error("--threshold must be a positive number of newtons")
    if args.map and args.out is None:
        p.error("--map needs --out DIR")
    if args.bins < 1:
        p.error("--bins must be >= 1")
    return args


def write_maps(args, swept: list, runs: list) -> list:
    """The --map PNGs; StudyError if one cannot be drawn or written."""
    from kb_experiments import sweep_maps  # matplotlib: only when maps are asked for

    try:
        args.out.mkdir(parents=True, exist_ok=True)
        return [sweep_maps.draw_map(runs, swept, x, y, args.out, args.bins) for x, y in args.map]
    except sweep_maps.MapError as err:
        raise StudyError(str(err)) from None
    except OSError as err:
        raise StudyError(f"cannot write the maps in {args.out}: {err.strerror or err}") from None


def grouping(swept: list, by) -> list:
    if by is None:
        return [c for c in swept if not c.endswith(".seed") and not c.endswith(SAMPLED)]
    unknown = [c for c in by if c not in swept]
    if unknown:
        raise StudyError(f"--by {' '.join(unknown)}: not a swept column of the study (swept: {', '.join(swept)})")
    return list(dict.fromkeys(by))


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        swept, runs = read_study(args.study)
        by = grouping(swept, args.by)
        for path in write_maps(args, swept, runs) if args.map else ():
            print(f"{PROG}: wrote {path}", file=sys.stderr)
    except StudyError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    out = csv.writer(sys.stdout, lineterminator="\n")
    try:
        out.writerow(summary_header(by, args.threshold))
        for key, members in groups(runs, by).items():
            out.writerow(summary_row(key, members, args.threshold))
        sys.stdout.flush()
    except BrokenPipeError:  # | head
        stdout_closed()
        return 141
    return 0


if __name__ == "__main__":
    sys.exit(main())
