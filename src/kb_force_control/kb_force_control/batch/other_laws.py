"""Laws elastic_adaptive, pi and impedance over N runs (elastic_adaptive.py, pi_force.py,
admittance.py): each run's gains and state; only the runs still tracking advance their state."""
from __future__ import annotations

import numpy as np

from kb_force_control.force_law import ForceInputs, sliding


class _LawBatch:
    """Gains read from the single laws' `gains` (GAINS), state per run (STATE), gain scale `scale`."""
    GAINS: tuple = ()
    STATE: tuple = ()

    def __init__(self, singles: list):
        for name in self.GAINS:
            setattr(self, name, np.array([getattr(law.gains, name) for law in singles], float))
        self.scale = np.ones(len(singles))

    def keep(self, idx):
        for name in (*self.GAINS, *self.STATE, "scale"):
            setattr(self, name, getattr(self, name)[idx])

    def soften(self, mask: np.ndarray, factor: np.ndarray):
        self.scale = np.where(mask, self.scale * factor, self.scale)

    @property
    def theta_hat(self) -> np.ndarray:
        return np.zeros((len(self.scale), 3))  # no tissue model


class ElasticLawBatch(_LawBatch):
    """u = −ẍt + ĉ·F̈s − k·s, dĉ/dt = −L·s·F̈d, ĉ in [c_min, c_max]."""
    GAINS = ("k", "a", "L", "c_min", "c_max")
    STATE = ("c_hat",)

    def __init__(self, singles: list):
        super().__init__(singles)
        self.c_hat = np.array([law.c_hat for law in singles], float)

    @property
    def theta_hat(self) -> np.ndarray:
        theta = np.zeros((len(self.c_hat), 3))
        theta[:, 0] = self.c_hat
        return theta

    def update(self, m: ForceInputs, period: float, active: np.ndarray):
        q = sliding(m, self.a)
        theta = self.theta_hat
        u = -m.x_t_ddot + self.c_hat * q.f_s_ddot - self.k * self.scale * q.s
        c = self.c_hat - period * self.L * q.s * m.f_d_ddot
        self.c_hat = np.where(active, np.minimum(np.maximum(c, self.c_min), self.c_max), self.c_hat)
        return u, theta


class PIBatch(_LawBatch):
    """ẋc_r = (kp·e + ki·∫e)·scale, u = −ẍt + kv·(ẋc_r − ẋc), e = Fd − Fe."""
    GAINS = ("kp", "ki", "kv")
    STATE = ("integral",)

    def __init__(self, singles: list):
        super().__init__(singles)
        self.integral = np.zeros(len(singles))  # N·s

    def update(self, m: ForceInputs, period: float, active: np.ndarray):
        e = m.f_d - m.f_e
        x_c_dot_r = (self.kp * e + self.ki * self.integral) * self.scale
        u = -m.x_t_ddot + self.kv * (x_c_dot_r - (m.x_dot + m.x_t_dot))
        self.integral = np.where(active, self.integral + period * e, self.integral)
        return u, self.theta_hat


class AdmittanceBatch(_LawBatch):
    """m_a·ẍa + d_a·ẋa + k_a·xa = Fd − Fe (semi-implicit Euler), u = ẍa − ẍt + kd·(ẋa − ẋc) + kp·(xa − xc)."""
    GAINS = ("mass", "damping", "stiffness", "kp", "kd")
    STATE = ("x_a", "x_a_dot")

    def __init__(self, singles: list):
        super().__init__(singles)
        self.x_a, self.x_a_dot = np.zeros(len(singles)), np.zeros(len(singles))

    def update(self, m: ForceInputs, period: float, active: np.ndarray):
        delta_f = m.f_e - m.f_d
        x_a_ddot = (-delta_f - self.damping * self.x_a_dot - self.stiffness * self.x_a) * self.scale / self.mass
        x_c_dot = m.x_dot + m.x_t_dot
        u = x_a_ddot - m.x_t_ddot + self.kd * (self.x_a_dot - x_c_dot) + self.kp * (self.x_a - m.x_c)
        x_a_dot = self.x_a_dot + period * x_a_ddot
        self.x_a = np.where(active, self.x_a + period * x_a_dot, self.x_a)
        self.x_a_dot = np.where(active, x_a_dot, self.x_a_dot)
        return u, self.theta_hat
