"""make_filter_batch: kalman.ForceFilter over N runs (constant-acceleration Kalman filter per axis).

The single filter is filterpy's KalmanFilter on a block-diagonal state of 9 (3 axes × [F, Ḟ, F̈]);
its Q, R and initial P are the same block on every axis, so P and K are too: here P is one 3×3
block per run (N, 3, 3) and x is (N, axes, order). Each period does filterpy's algebra in its
order (predict: x = F·x, P = F·P·Fᵀ + Q; update: y = z − H·x, S = H·P·Hᵀ + R, K = P·Hᵀ·S⁻¹,
x = x + K·y, P = (I − K·H)·P·(I − K·H)ᵀ + K·R·Kᵀ) with H = [1, 0, 0] written out. The single
filter's steady-state shortcut (once P and K are bit-for-bit fixed) gives the full filter's
numbers, so the batch always runs the full filter. This arithmetic is the batch's own, the single
filter filterpy's: filterpy has no update over a run axis (its functional predict/update take one
filter's arrays), and a KalmanFilter per run costs 10 to 50 times this block's period at 100 to
1000 runs (the comparison is in docs/results/performance.md).
"""
from __future__ import annotations

import numpy as np

from kb_common import runs
from kb_force_control import config
from kb_force_control.kalman import AXES, NOT_FINITE, ORDER, accepted, coasted_too_long


class ForceFilterBatch(runs.Runs):
    """update(measured (N, 3), valid (N,)) -> (f_hat, f_hat_dot (N, 3), fault (N,), messages)."""

    def __init__(self, singles: list):
        """singles: the runs' ForceFilter objects, fresh (their first axis block is every axis')."""
        block = slice(0, ORDER)
        self.max_coast = np.array([f.max_coast for f in singles])
        self.sensor_range = np.array([f.sensor_range for f in singles])
        self.coasting = np.zeros(len(singles), int)
        self.F = np.array([f.kf.F[block, block] for f in singles])
        self.Q = np.array([f.kf.Q[block, block] for f in singles])
        self.R = np.array([f.kf.R[0, 0] for f in singles])
        self.P = np.array([f.kf.P[block, block] for f in singles])
        self.x = np.zeros((len(singles), AXES, ORDER))

    def update(self, measured: np.ndarray, valid: np.ndarray):
        valid = valid & accepted(measured, self.sensor_range[:, None])
        self.coasting = np.where(valid, 0, self.coasting + 1)
        fault = self.coasting > self.max_coast
        F = self.F
        x = self.x @ F.transpose(0, 2, 1)  # predict: F·x per axis
        P = F @ self.P @ F.transpose(0, 2, 1) + self.Q
        with np.errstate(all="ignore"):
            x_upd, P_upd = _correct(x, P, self.R, np.where(valid[:, None], measured, 0.0))
        self.x = np.where(valid[:, None, None], x_upd, x)
        self.P = np.where(valid[:, None, None], P_upd, P)
        broken = ~(np.isfinite(self.x).all(axis=(1, 2)) & np.isfinite(self.P).all(axis=(1, 2)))
        messages = [coasted_too_long(c) if f else NOT_FINITE if b else ""
                    for c, f, b in zip(self.coasting, fault, broken)]
        fault = fault | broken
        return self.x[:, :, 0].copy(), self.x[:, :, 1].copy(), fault, messages


def _correct(x, P, R, z):
    """filterpy's KalmanFilter.update with H = [1, 0, 0] per axis (same P, K on the three axes)."""
    y = z - x[:, :, 0]  # (N, axes)
    S = P[:, 0, 0] + R
    K = P[:, :, 0] * (1.0 / S)[:, None]  # P·Hᵀ·S⁻¹, (N, order)
    x = x + K[:, None, :] * y[:, :, None]
    I_KH = np.broadcast_to(np.eye(ORDER), P.shape).copy()
    I_KH[:, :, 0] -= K
    P = I_KH @ P @ I_KH.transpose(0, 2, 1) + (K[:, :, None] * R[:, None, None]) * K[:, None, :]
    return x, P


def make_filter_batch(vs: list) -> ForceFilterBatch:
    """The force_filter dicts of N runs, each built (and checked) by config.make_filter."""
    return ForceFilterBatch([config.make_filter(v) for v in vs])
