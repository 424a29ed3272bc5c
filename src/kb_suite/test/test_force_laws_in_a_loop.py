"""The controller's force laws in a 1-D closed loop on the simulated tissue: every law tracks, the
identified law finds the tissue, θ̂ stays in its box over long noisy runs; kb_run's kb_true."""
import math

import numpy as np
import pytest

from kb_common.spec import resolve
from kb_force_control.config import CONTROLLER_PARAMS
from kb_force_control.force_law import ForceInputs
from kb_force_control.identified import IdentifiedForceLaw
from kb_force_control.laws import LAW_NAMES, make_law
from kb_suite.scenario import make_plan
from kb_tissue_sim.tissue_models.kelvin_boltzmann import KelvinBoltzmann

PAPER_TISSUE = KelvinBoltzmann(0.0567, 30.705, 100.65)


def closed_loop(rule, seconds=20.0, dt=1e-3, tissue=PAPER_TISSUE, noise=0.0, reference=None, seed=0, on_step=None):
    """1-D loop: ẍ = u on a Kelvin-Boltzmann tissue moving by xt = 2 mm·sin(7.5 t) (a heartbeat),
    Ḟe from eq. 6, Fe and Ḟe read with uniform noise ±noise and ±noise·300/s; returns |Fe − Fd|."""
    rng = np.random.default_rng(seed)
    reference = reference or (lambda t: (3 + math.sin(t), math.cos(t), -math.sin(t)))
    x = x_dot = f_e = drive_prev = 0.0
    errors = np.empty(int(seconds / dt))
    noises = rng.uniform(-noise, noise, (errors.size, 2)) if noise else np.zeros((errors.size, 2))
    for i in range(errors.size):
        t = i * dt
        xt, xt_dot, xt_ddot = 0.002 * math.sin(7.5 * t), 0.015 * math.cos(7.5 * t), -0.1125 * math.sin(7.5 * t)
        f_d, f_d_dot, f_d_ddot = reference(t)
        f_e_dot = tissue.force_rate(f_e, x + xt, x_dot + xt_dot)
        w = noises[i]
        out = rule.update(ForceInputs(f_e + w[0], f_e_dot + 300.0 * w[1], f_d, f_d_dot, f_d_ddot, x_dot, xt_dot,
                                      xt_ddot, x + xt), dt)
        x += x_dot * dt + 0.5 * out.u * dt * dt
        x_dot += out.u * dt
        drive = tissue.drive(x + xt, x_dot + xt_dot)
        f_e = tissue.step(f_e, drive_prev, drive, dt)
        drive_prev = drive
        errors[i] = f_e - f_d
        if on_step is not None:
            on_step(out)
        if not math.isfinite(f_e):
            break
    return np.abs(errors)


@pytest.mark.unit
@pytest.mark.parametrize("law", LAW_NAMES)
def test_every_law_tracks_in_the_ideal_loop(law):
    err = closed_loop(make_law(resolve(CONTROLLER_PARAMS, {"law": law})), seconds=15.0)
    bound = {"impedance": 0.5, "pi": 0.2, "kb_fixed": 1.0}.get(law, 0.1)
    assert np.all(np.isfinite(err)) and err[-3000:].max() < bound and err[0] > 2.9


@pytest.mark.unit
def test_kb_run_fills_kb_true_from_the_scenarios_tissue_unless_given():
    plan = make_plan("paper", changes={"adaptive_force_controller": {"law": "kb_true"}, "tissue_sim": {"alpha": 0.03}})
    ctrl = plan.values["adaptive_force_controller"]
    assert (ctrl["tissue_alpha"], ctrl["tissue_beta"]) == (0.03, 30.705)
    assert plan.overrides["adaptive_force_controller"]["tissue_alpha"] == 0.03  # the nodes get it too
    plan = make_plan("paper", changes={"adaptive_force_controller": {"law": "kb_true", "tissue_alpha": 0.05}})
    assert plan.values["adaptive_force_controller"]["tissue_alpha"] == 0.05
    plan = make_plan("paper", "adaptive", changes={"tissue_sim": {"alpha": 0.03}})
    assert plan.values["adaptive_force_controller"]["tissue_alpha"] == 0.0567  # other laws: untouched


@pytest.mark.unit
def test_the_impedance_law_has_no_steady_state_error_on_a_constant_fd():
    rule = make_law(resolve(CONTROLLER_PARAMS, {"law": "impedance"}))
    err = closed_loop(rule, seconds=15.0, reference=lambda t: (3.0, 0.0, 0.0))
    assert err[-1000:].max() < 0.01  # no steady-state error on a constant Fd (k_a = 0)


def paper_reference(t):
    """Eq. 26: Fd and its two derivatives."""
    w, amp = (1.5, 1.0, 2.0), (1.2, 0.5, 0.8)
    return (3 + sum(a * math.sin(o * t) for a, o in zip(amp, w)), sum(a * o * math.cos(o * t) for a, o in zip(amp, w)),
            -sum(a * o * o * math.sin(o * t) for a, o in zip(amp, w)))


@pytest.mark.unit
def test_kb_identified_finds_the_tissue_and_schedules_k_on_the_pole():
    tissue = KelvinBoltzmann(0.0567 * 1.5, 30.705 * 0.5, 100.65 * 1.5)
    rule = make_law(resolve(CONTROLLER_PARAMS, {"law": "kb_identified"}))
    assert isinstance(rule, IdentifiedForceLaw) and rule.k == 0.05  # k_start during the warm-up
    err = closed_loop(rule, seconds=12.0, tissue=tissue, noise=0.005, reference=paper_reference)
    gamma, beta, alpha = rule.p
    # the reference's few rad/s fix γ and β − α·γ (eq. 6 at low frequency: Fe ≈ γ·xc + (β − α·γ)·ẋc)
    assert gamma == pytest.approx(tissue.gamma, rel=0.01)
    assert beta - alpha * gamma == pytest.approx(tissue.beta - tissue.alpha * tissue.gamma, rel=0.1)
    assert rule.k == pytest.approx(150.0 * rule.theta_hat[0] - rule.theta_hat[1])
    assert (rule.theta_hat[1] + rule.k) / rule.theta_hat[0] == pytest.approx(150.0)
    assert err[-2000:].max() < 0.06


def non_periodic(t):
    """Fd, Ḟd, F̈d of eq. 26's amplitudes at incommensurate frequencies: no period to learn."""
    w, amp = (1.5, math.sqrt(2.0), math.e / 1.4), (1.2, 0.5, 0.8)
    return (3 + sum(a * math.sin(o * t) for a, o in zip(amp, w)),
            sum(a * o * math.cos(o * t) for a, o in zip(amp, w)),
            -sum(a * o * o * math.sin(o * t) for a, o in zip(amp, w)))


def noisy_600_s(rule):
    """600 s of the 1-D loop with ±0.01 N on Fe (±3 N/s on Ḟe) and the non-periodic Fd: |Fe − Fd|, θ̂."""
    seen = []
    err = closed_loop(rule, seconds=600.0, dt=2e-3, noise=0.01, reference=non_periodic,
                      on_step=lambda out: seen.append(out.theta_hat))
    return err, np.array(seen)


@pytest.mark.soak
def test_the_physical_projection_keeps_theta_hat_positive_and_bounded_over_600_s():
    """Eq. 15-17 with the projection, ±0.01 N noise on Fe (±3 N/s on Ḟe), a non-periodic Fd
    (incommensurate frequencies), 600 s: θ̂ never leaves its box, the loop never diverges."""
    rule = make_law(resolve(CONTROLLER_PARAMS, {"projection": "physical"}))  # the paper's L, the reference regressor
    err, seen = noisy_600_s(rule)
    lo, hi = rule.gains.box
    assert np.all(np.isfinite(err)) and np.all(np.isfinite(seen))
    assert np.all(seen >= lo) and np.all(seen <= hi) and np.all(lo > 0)
    assert err[-50000:].max() < 0.5  # the last 100 s: still tracking


@pytest.mark.soak
def test_the_shipped_law_keeps_theta_hat_positive_and_bounded_over_600_s():
    """kb_identified (config/paper.yaml's law): its θ̂ = (α̂/β̂, 1/β̂, γ̂/β̂) of the fit projected onto
    [id_min, id_max] stays in the box that maps to, positive, over 600 s of noise and a non-periodic
    Fd, and the loop tracks to the end."""
    v = resolve(CONTROLLER_PARAMS, {"law": "kb_identified"})
    err, seen = noisy_600_s(make_law(v))
    (a_lo, b_lo, g_lo), (a_hi, b_hi, g_hi) = v["id_min"], v["id_max"]
    lo, hi = np.array((a_lo / b_hi, 1 / b_hi, g_lo / b_hi)), np.array((a_hi / b_lo, 1 / b_lo, g_hi / b_lo))
    assert np.all(np.isfinite(err)) and np.all(np.isfinite(seen))
    assert np.all(seen >= lo) and np.all(seen <= hi) and np.all(lo > 0)
    assert err[-50000:].max() < 0.1  # the last 100 s: tracking
