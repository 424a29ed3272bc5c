"""The batched engine: N runs of one structure (structure()) advanced together, period by period.

BatchLoop is engine.Loop over a leading run axis: the same modules in the same order, each behind
a batch interface (the batch contract, docs/STUDIES.md): a batched twin where one exists and is
tested equal, else PerRun (kb_suite.batch_perrun: the single objects in a loop); a block's runs may
differ in every parameter but the rate, the substeps and a list's length (each twin holds one
sub-batch per variant of what it branches on: kb_suite.batch_twins). run_block ends
each run as engine.run would: a filter fault ends it before its controller runs that period (not
recorded); end_at_safe_stop ends it before the first period after its safe stop (the
controller's or the robot guard's) latched; an
error (what a run's object raised) ends it at once. The others go on (keep()).
"""
from __future__ import annotations

import numpy as np

from kb_common.stamps import period_ns, seconds
from kb_force_control.batch import BatchMeasurement
from kb_suite import batch_perrun as per_run
from kb_suite import batch_twins, engine
from kb_suite.batch_summary import RunEnd, Running

# numbers the runs of a block share: the lock-step period and the integration's substeps (the
# block's one clock and loop count); every other parameter may differ between its runs
SHARED = {"d2m2_plant": ("control_rate", "substeps")}


def structure(values: dict) -> tuple:
    """What the runs of one block share: SHARED and every list's length (an array's shape)."""
    key = []
    for node, params in sorted(values.items()):
        for name, value in sorted(params.items()):
            if name in SHARED.get(node, ()):
                key.append((node, name, value))
            elif isinstance(value, (list, tuple)):
                key.append((node, name, len(value)))
    return tuple(key)


def blocks(runs: list, size: int, parts: int = 1) -> list[list[int]]:
    """The positions of runs (values, duration, window, end_at_safe_stop) grouped by structure and
    duration, in run order: each group in at least `parts` blocks (one per worker) of at most `size`."""
    groups = {}
    for i, (values, duration, _, end_at_safe_stop) in enumerate(runs):
        groups.setdefault((structure(values), duration, end_at_safe_stop), []).append(i)
    out = []
    for g in groups.values():
        n = min(size, -(-len(g) // parts))
        out += [g[k:k + n] for k in range(0, len(g), n)]
    return out


class BatchLoop:
    """The runs of `loops` (engine.Loop each, all of one structure) as one block."""

    def __init__(self, loops: list, values: list, twins: dict = batch_twins.TWINS):
        self.failed = per_run.Failures()
        self.parts = batch_twins.build(loops, values, self.failed, twins)
        self.period = loops[0].period

    def __getattr__(self, name):
        return self.parts[name]

    def keep(self, idx):
        for part in self.parts.values():
            part.keep(idx)

    def sense(self, t: float):
        """The period's start: (contact, filter estimates, fault (N,), fault messages)."""
        contact = self.tissue.update(t, self.plant.tool_p, self.plant.tool_v)
        valid = np.isfinite(contact.measured).all(axis=1)  # as force_filter's inbox
        f_hat, f_hat_dot, fault, messages = self.filter.update(contact.measured, valid)
        return contact, (f_hat, f_hat_dot), fault, messages

    def act(self, t: float, contact, estimates):
        """The rest of the period, for the runs still in the block: reference, controller, plant."""
        reference = self.reference.sample(t)
        plant = self.plant
        m = BatchMeasurement(plant.q, plant.v, *self.tissue_filter.update(contact.tracked_p, contact.tracked_v,
                                                                          contact.tracked_a, contact.tracked_at, t),
                             *estimates, reference)
        command = self.controller.update(t, m, self.period)
        plant.advance(command.wrench, contact.force)
        return reference, command


class Block:
    """The runs still going: the loop, their accumulators and their places among the block's runs."""

    def __init__(self, loop: BatchLoop, running: Running, places: list):
        self.loop, self.running, self.places = loop, running, np.array(places, int)
        self.ends = {}  # place -> RunEnd

    def end(self, positions, how=lambda i: {}):
        """End the runs at block positions `positions`; how(i): RunEnd fields of position i (fault, error)."""
        if not len(positions):
            return
        loop = self.loop
        stop_time, reasons, guard = loop.controller.stop_time, loop.controller.stop_reason, loop.plant.guard_stops()
        for i in positions:
            stopped = np.isfinite(stop_time[i])
            self.ends[int(self.places[i])] = self.running.end(
                i, safe_stop_at=float(stop_time[i]) if stopped else None,
                safe_stop_reason=reasons[i], guard_stop=guard[i], **how(i))
        idx = np.setdiff1d(np.arange(len(self.places)), positions)
        if len(idx):  # else the block is over: its loop is left as it is
            self.loop.keep(idx)
        self.running.keep(idx)
        self.places = self.places[idx]

    def end_failed(self, gone=None, how=lambda i: {}):
        """End the runs whose objects raised (their error) and those in the mask `gone` (how(i));
        the positions kept, or None if every run goes on."""
        failed = dict(self.loop.failed)
        self.loop.failed.clear()
        gone = np.zeros(len(self.places), bool) if gone is None else gone.copy()
        gone[list(failed)] = True
        if not gone.any():
            return None
        self.end(np.flatnonzero(gone), lambda i: {"error": failed[i]} if i in failed else how(i))
        return np.flatnonzero(~gone)


def run_block(values: list, duration: float, windows: list, end_at_safe_stop: bool = False,
              twins: dict = batch_twins.TWINS) -> list[RunEnd]:
    """Runs of one structure (values: their parameters) for duration s each: their RunEnd in order.
    windows: each run's error window, s; twins: the batched twins to use (batch_twins.TWINS), PerRun
    for the other parts."""
    ends, loops, places = {}, [], []
    for place, v in enumerate(values):
        try:
            loops.append(engine.Loop(v))
            places.append(place)
        except Exception as err:  # noqa: BLE001 - the run's outcome "error", as study.summarize_run words it
            ends[place] = RunEnd(0, error=f"{type(err).__name__}: {err}")
    if loops:
        ends.update(_advance(loops, [values[p] for p in places], places, duration, windows, end_at_safe_stop, twins))
    return [ends[p] for p in range(len(values))]


def _advance(loops, values, places, duration, windows, end_at_safe_stop, twins) -> dict:
    step_ns = period_ns(values[0]["d2m2_plant"]["control_rate"])
    n = round(duration * 1e9 / step_ns)
    t_last = seconds((n - 1) * step_ns)
    block = Block(BatchLoop(loops, values, twins), Running(len(loops), [t_last - windows[p] for p in places]), places)
    loop = block.loop
    for k in range(n):
        if end_at_safe_stop:  # the controller's safe stop or the robot guard's (both latch), as study.summarize_run
            block.end(np.flatnonzero(loop.controller.stopped | loop.plant.guard_stopped))
        if not len(block.places):
            break
        t = seconds(k * step_ns)
        contact, estimates, fault, messages = loop.sense(t)
        kept = block.end_failed(fault, lambda i: {"fault": f"force_filter at t = {t:.3f} s: {messages[i]}"})
        if kept is not None:  # engine.run: SensorFault ends the run before its controller's period
            contact, estimates = contact.take(kept), tuple(e[kept] for e in estimates)
        if not len(block.places):
            break
        reference, command = loop.act(t, contact, estimates)
        block.running.record(t, contact.force[:, 2], reference[0], -command.u_task[:, 2], command.theta_hat)
        block.end_failed()
    block.end(np.arange(len(block.places)))
    return block.ends
