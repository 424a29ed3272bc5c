"""The discrete-time force loop of eq. 14 around Kelvin-Boltzmann tissue, with the Kalman filter.

Linearized about a contact with no tissue motion and Fd = 0 (the loop's own dynamics): the
plant ẍc = u (feedback linearization, eq. 5) and α·Ḟe + Fe = γ·xc + β·ẋc (eq. 6) held over each
period T with u constant (zero-order hold, exact by the matrix exponential); the force filter,
the constant-acceleration Kalman filter at its steady-state gain K (kalman.py), gives F̂, dF̂/dt
from the sampled Fe; eq. 14 with ΔF = F̂, s = dF̂/dt + a·F̂, F̈s = −a·dF̂/dt, Ḟs = −a·F̂:

    u[n] = −θ̂1·a·dF̂/dt − θ̂2·a·F̂ − θ̂3·ẋc − k·s

The closed loop is linear in w[n] = (xc, ẋc, Fe at n; the filter's state at n − 1); it is stable
iff the spectral radius of its 6x6 matrix is below 1. `python -m kb_force_control.loop_poles`
prints, for the paper's tissue and its ±50 % corners, the largest stable k, the continuous
force-rate pole (θ2 + k)/θ1 (eq. 20) it corresponds to, and the radius at the scheduled pole.
"""
from __future__ import annotations

import math
import sys
from functools import lru_cache

import numpy as np
from scipy.linalg import expm

from kb_force_control.kb_adaptive import true_theta


@lru_cache(maxsize=8)
def kalman_gain(period: float, jerk_density: float, std: float, iterations: int = 5000) -> tuple:
    """(Φ, K): the filter's transition and steady-state gain (Riccati iterated to convergence)."""
    T = period
    phi = np.array([[1.0, T, T * T / 2], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
    q = jerk_density * np.array([[T**5 / 20, T**4 / 8, T**3 / 6], [T**4 / 8, T**3 / 3, T**2 / 2],
                                 [T**3 / 6, T**2 / 2, T]])  # filterpy's Q_continuous_white_noise
    P = np.diag([std**2, 1.0, 100.0])
    for _ in range(iterations):
        P = phi @ P @ phi.T + q
        K = P[:, 0] / (P[0, 0] + std**2)
        P = P - np.outer(K, P[0, :])
    return phi, K


def loop_matrix(tissue, k: float, a: float, period: float, jerk_density: float, std: float,
                theta_hat=None) -> np.ndarray:
    alpha, beta, gamma = tissue
    th1, th2, th3 = theta_hat if theta_hat is not None else true_theta(alpha, beta, gamma)
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [gamma / alpha, beta / alpha, -1.0 / alpha]])
    B = np.array([0.0, 1.0, 0.0])
    aug = np.zeros((4, 4))
    aug[:3, :3], aug[:3, 3] = A * period, B * period
    E = expm(aug)
    Ad, Bd = E[:3, :3], E[:3, 3]
    phi, K = kalman_gain(period, jerk_density, std)
    H_p = np.array([0.0, 0.0, 1.0])  # the filter measures Fe
    c_x = np.array([-(k + th2) * a, -(th1 * a + k), 0.0])  # on (F̂, dF̂/dt, d²F̂/dt²)
    c_p = np.array([0.0, -th3, 0.0])
    filt = (np.eye(3) - np.outer(K, [1.0, 0.0, 0.0])) @ phi  # x̂[n] = filt·x̂[n−1] + K·Fe[n]
    c_w = np.concatenate((c_x @ np.outer(K, H_p) + c_p, c_x @ filt))  # u[n] = c_w · w[n]
    M = np.zeros((6, 6))
    M[:3, :3], M[:3, 3:] = Ad, 0.0
    M[:3, :] += np.outer(Bd, c_w)
    M[3:, :3], M[3:, 3:] = np.outer(K, H_p), filt
    return M


def radius(tissue, k: float, a: float = 0.5, period: float = 1e-3, jerk_density: float = 1e8,
           std: float = 0.01 / math.sqrt(3.0), theta_hat=None) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(loop_matrix(tissue, k, a, period, jerk_density, std, theta_hat)))))


def exit_frequency(tissue, k: float, period: float = 1e-3, **kw) -> float:
    """Frequency (Hz) of the loop's largest eigenvalue at k: where it leaves the unit circle at k_max."""
    eig = np.linalg.eigvals(loop_matrix(tissue, k, kw.get("a", 0.5), period, kw.get("jerk_density", 1e8),
                                        kw.get("std", 0.01 / math.sqrt(3.0)), kw.get("theta_hat")))
    return float(abs(np.angle(eig[np.argmax(np.abs(eig))])) / (2 * math.pi * period))


def largest_stable_k(tissue, k_hi: float = 100.0, **kw) -> float:
    """Bisection on k of radius = 1 (the loop is stable at k = 0 for the paper's filter)."""
    lo, hi = 0.0, k_hi
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if radius(tissue, mid, **kw) < 1.0 else (lo, mid)
    return lo


def main(argv=None) -> int:
    paper = (0.0567, 30.705, 100.65)
    print("alpha_s beta_Ns/m gamma_N/m k_max pole_at_k_max_rad/s exit_Hz radius_at_k=0.5 radius_at_pole_150")
    for fa, fb, fg in ((1, 1, 1), (0.5, 1, 1), (1.5, 1, 1), (1, 0.5, 1), (1, 1.5, 1), (0.5, 1.5, 1),
                       (1.5, 0.5, 1), (1, 1, 0.5), (1, 1, 1.5)):
        tissue = (paper[0] * fa, paper[1] * fb, paper[2] * fg)
        th1, th2, _ = true_theta(*tissue)
        k_c = largest_stable_k(tissue)
        k_150 = max(150.0 * th1 - th2, 0.0)
        print(f"{tissue[0]:.4f} {tissue[1]:.2f} {tissue[2]:.2f} {k_c:.3f} {(th2 + k_c) / th1:.0f} "
              f"{exit_frequency(tissue, k_c * 1.001):.0f} "
              f"{radius(tissue, 0.5):.4f} {radius(tissue, k_150):.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
