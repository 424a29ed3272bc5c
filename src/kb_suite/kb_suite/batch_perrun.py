"""PerRun: N single-run objects behind the batch interfaces of the batch contract (docs/STUDIES.md).

Each adapter loops over its runs, calling the very objects the single-run engine builds
(kb_suite.engine.Loop), so a block through PerRun gives each run's values to the last bit. A
batched twin (numpy over the run axis) replaces an adapter once it is tested equal to it. What a
run's object raises is that run's error (`failed`, position -> "Type: message", as
study.summarize_run words it); the run's outputs are then NaN and the engine drops it at the end
of the period. Every adapter has keep(idx) (kb_common.runs.Runs): only those runs, in that order.
"""
from __future__ import annotations

import numpy as np

from kb_common import runs
from kb_force_control.batch import BatchCommand
from kb_force_control.kalman import SensorFault
from kb_tissue_sim.batch import BatchContact

NAN3 = np.full(3, np.nan)


class Failures(dict):
    """Runs (block positions) whose object raised this period -> the error, first one kept."""

    def add(self, i: int, err: Exception):
        self.setdefault(i, f"{type(err).__name__}: {err}")


class PerRun(runs.Runs):
    """The single objects of a block, one per run, and the errors they raise."""

    def __init__(self, objects: list, failed: Failures):
        self.objects = list(objects)
        self.failed = failed

    def __len__(self) -> int:
        return len(self.objects)

    def each(self, call, fallback):
        """[call(i, obj)] over runs, fallback where it raised (the run's error is recorded)."""
        out = []
        for i, obj in enumerate(self.objects):
            try:
                out.append(call(i, obj))
            except Exception as err:  # noqa: BLE001 - the run's own error, as the single engine would end it
                self.failed.add(i, err)
                out.append(fallback)
        return out


class PerRunFilter(PerRun):
    """ForceFilter per run: update(measured (N,3), valid (N,)) -> (f_hat, f_hat_dot, fault, messages)."""

    def update(self, measured: np.ndarray, valid: np.ndarray):
        messages = [""] * len(self.objects)

        def one(i, f):
            try:
                return f.update(measured[i] if valid[i] else None)
            except SensorFault as err:
                messages[i] = str(err)
                return NAN3, NAN3
        f_hat, f_hat_dot = zip(*self.each(one, (NAN3, NAN3)))
        return np.array(f_hat), np.array(f_hat_dot), np.array([bool(m) for m in messages]), messages


class PerRunReference(PerRun):
    def sample(self, t: float):
        return tuple(np.array(x) for x in zip(*self.each(lambda i, r: r.sample(t), (np.nan,) * 3)))


class PerRunTissueFilter(PerRun):
    def update(self, p, v, a, captured, now: float):
        out = self.each(lambda i, f: f.update(p[i], v[i], a[i], captured[i], now), (NAN3,) * 3)
        return tuple(np.array(x) for x in zip(*out))


class PerRunController(PerRun):
    """CartesianController per run: update(t, m (batch measurement), period) -> BatchCommand."""

    def update(self, t: float, m, period: float) -> BatchCommand:
        from kb_force_control.cartesian import Measurement

        def one(i, c):
            cmd = c.update(t, Measurement(m.q[i], m.v[i], m.tissue_p[i], m.tissue_v[i], m.tissue_a[i], m.force[i],
                                          m.force_rate[i], tuple(float(r[i]) for r in m.reference)), period)
            return cmd.wrench, cmd.u_task, cmd.theta_hat
        out = self.each(one, (np.full(6, np.nan), np.full(5, np.nan), NAN3))
        return BatchCommand(*(np.array(x) for x in zip(*out)))

    @property
    def stopped(self) -> np.ndarray:
        return np.array([c.safety.stopped for c in self.objects], bool)

    @property
    def stop_time(self) -> np.ndarray:
        return np.array([np.nan if c.safety.stop_time is None else c.safety.stop_time for c in self.objects])

    @property
    def stop_reason(self) -> list:
        return [c.safety.reason for c in self.objects]


class PerRunTissue(PerRun):
    """TissueContact per run: update(t, tool_p (N,3), tool_v (N,3)) -> BatchContact."""

    def update(self, t: float, tool_p, tool_v) -> BatchContact:
        def one(i, tissue):
            c = tissue.update(t, tool_p[i], tool_v[i])
            return c.force, c.measured, c.tracked.position, c.tracked.velocity, c.tracked.acceleration, c.tracked_at
        return BatchContact(*(np.array(x) for x in zip(*self.each(one, (NAN3,) * 5 + (np.nan,)))))


class PerRunPlant(PerRun):
    """Plant per run: advance(wrench (N,6), f_contact (N,3)); its state and tool as (N, ...) arrays."""

    def advance(self, wrench, f_contact):
        self.each(lambda i, p: p.advance(wrench[i], f_contact[i]), None)

    def _stack(self, get) -> np.ndarray:
        return np.array([get(p) for p in self.objects])

    @property
    def tool_p(self):
        return self._stack(lambda p: p.tool.p)

    @property
    def tool_v(self):
        return self._stack(lambda p: p.tool.v_lin)

    @property
    def q(self):
        return self._stack(lambda p: p.state.q)

    @property
    def v(self):
        return self._stack(lambda p: p.state.v)

    def guard_stops(self) -> list:
        """Each run's robot guard stop, as engine.run words it, or ""."""
        return [p.guard.summary() if p.guard.stopped else "" for p in self.objects]

    @property
    def guard_stopped(self) -> np.ndarray:
        return np.array([p.guard.stopped for p in self.objects], bool)
