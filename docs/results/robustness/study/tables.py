"""The tables of docs/results/robustness-study.md's issue-15 study, from its CSV (markdown on stdout).

    python docs/results/robustness/study/tables.py docs/results/robustness/study/study.csv

Each cell: runs under 0.03 N (RMS of Fe − Fd over the last 10 s) / runs ok / runs, then the
median RMS of the ok runs (N); the stops counted by kind (the robot guard's speed or force-rate
stop, the controller's safe stop); the robot guard's stops by how close the largest true contact
force came to the guard's limit (8.2 N) before them.
"""
import collections
import csv
import statistics
import sys

LAWS = ("fixed", "adaptive", "kb_identified")
MODELS = ("kelvin_boltzmann", "kelvin_voigt", "maxwell", "hunt_crossley", "elastic")
DELAY = "d2m2_plant.command_delay (sampled)"


def stop_kind(row) -> str:
    detail = row["detail"]
    return "speed" if "tool speed" in detail else "force rate" if "rising" in detail else "safe stop"


def cell(runs) -> str:
    ok = [float(r["force_error_rms_window_N"]) for r in runs if r["outcome"] == "ok"]
    median = f", {statistics.median(ok):.3g} N" if ok else ""
    return f"{sum(e < 0.03 for e in ok)} / {len(ok)} / {len(runs)}{median}"


def table(rows, title, key, values):
    print(f"\n| {title} | " + " | ".join(LAWS) + " |\n|---|" + "---|" * len(LAWS))
    for value in values:
        cells = [cell([r for r in rows if r["controller"] == law and key(r) == value]) for law in LAWS]
        print(f"| {value} | " + " | ".join(cells) + " |")


def stops(rows):
    print("\n| law | stops by kind |\n|---|---|")
    for law in LAWS:
        kinds = collections.Counter(stop_kind(r) for r in rows if r["controller"] == law and r["outcome"] != "ok")
        print(f"| {law} | " + ", ".join(f"{k} {n}" for k, n in sorted(kinds.items())) + " |")


CONTACT_FORCE_LIMIT = 8.2  # N, d2m2_plant's (the study does not change it)
CLOSENESS = ((0.5, "< 50 %"), (0.9, "50-90 %"), (float("inf"), ">= 90 %"))


def closeness(row) -> str:
    """How close the run's largest true contact force (up to its stop) came to the robot's limit."""
    share = float(row["max_abs_f_e_N"]) / CONTACT_FORCE_LIMIT
    return next(name for bound, name in CLOSENESS if share < bound)


def guard_stops(rows):
    """The robot guard's stops by model and by how close the force came to its limit before them."""
    names = [name for _, name in CLOSENESS]
    print("\n| model | " + " | ".join(f"largest force {n} of the limit" for n in names) + " |\n|---|"
          + "---|" * len(names))
    for model in MODELS:
        stopped = [r for r in rows if r["tissue_sim.model"] == model and "ROBOT GUARD STOP" in r["detail"]]
        counts = collections.Counter(closeness(r) for r in stopped)
        print(f"| {model} | " + " | ".join(str(counts[n]) for n in names) + " |")


def main(path):
    rows = list(csv.DictReader(open(path)))
    tracker = lambda r: "exact" if float(r["tissue_sim.tracking_rate"]) == 0 else "30 Hz"
    table(rows, "model, tracker", lambda r: f"{r['tissue_sim.model']}, {tracker(r)}",
          [f"{m}, {t}" for m in MODELS for t in ("exact", "30 Hz")])
    table(rows, "model, delay (periods)", lambda r: f"{r['tissue_sim.model']}, {r[DELAY]}",
          [f"{m}, {d}" for m in MODELS for d in "012"])
    table(rows, "tracker", tracker, ["exact", "30 Hz"])
    table(rows, "delay (periods)", lambda r: r[DELAY], list("012"))
    table(rows, "all", lambda r: "all", ["all"])
    stops(rows)
    guard_stops(rows)


if __name__ == "__main__":
    main(sys.argv[1])
