"""The adaptive force law (eq. 10-17) in an ideal 1-D closed loop on the paper's tissue: the exact
parameters track (remark 2), adaptation shrinks the error of wrong estimates."""
import math

import numpy as np
import pytest

from kb_force_control.force_law import ForceInputs
from kb_force_control.kb_adaptive import AdaptiveForceLaw, ForceGains
from kb_tissue_sim.tissue_models.kelvin_boltzmann import KelvinBoltzmann

pytestmark = pytest.mark.unit


def adaptive(k, L=(0.0, 0.0, 0.0), regressor="sliding", theta=(0.04, 0.5, 50.0)):
    return AdaptiveForceLaw(ForceGains(k=k, a=0.5, L=L, regressor=regressor), theta)


def closed_loop(rule, seconds=20.0, dt=1e-3):
    """Ideal 1-D loop: ẍ = u on a Kelvin-Boltzmann tissue, exact Ḟe, no tissue motion."""
    tissue = KelvinBoltzmann(0.0567, 30.705, 100.65)
    x = x_dot = f_e = 0.0
    drive_prev = 0.0
    errors = []
    for i in range(int(seconds / dt)):
        t = i * dt
        f_d, f_d_dot, f_d_ddot = 3 + math.sin(t), math.cos(t), -math.sin(t)
        f_e_dot = tissue.force_rate(f_e, x, x_dot)
        out = rule.update(ForceInputs(f_e, f_e_dot, f_d, f_d_dot, f_d_ddot, x_dot, 0.0, 0.0), dt)
        x += x_dot * dt + 0.5 * out.u * dt * dt
        x_dot += out.u * dt
        drive = tissue.drive(x, x_dot)
        f_e = tissue.step(f_e, drive_prev, drive, dt)
        drive_prev = drive
        errors.append(f_e - f_d)
    return np.abs(np.array(errors))


def test_exact_parameters_track_the_reference_remark2():
    th = KelvinBoltzmann(0.0567, 30.705, 100.65).theta
    err = closed_loop(adaptive(1.0, theta=th))
    assert err[-1000:].max() < 0.02 and err[0] > 2.9  # from 3 N to tracking


def test_adaptation_shrinks_the_error_of_wrong_estimates():
    fixed = closed_loop(adaptive(0.5))
    adapted = closed_loop(adaptive(0.5, L=(0.2, 0.2, 1.5), regressor="reference"))
    assert adapted[-5000:].max() < fixed[-5000:].max() / 3
