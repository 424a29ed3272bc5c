"""The controller's force laws, chosen by its read-only parameter `law`, and their parameters.

| law | what | module |
|---|---|---|
| kb_adaptive | the paper's eq. 10-17 (default) | kb_adaptive |
| kb_fixed | eq. 14 with θ̂ = theta_hat_0, L = 0 whatever L1..L3 say | kb_adaptive |
| kb_true | eq. 14 with the true θ of tissue_alpha/beta/gamma, L = 0 (the ideal) | kb_adaptive |
| kb_identified | eq. 14 with α, β, γ identified online, k scheduled on the pole | identified |
| elastic_adaptive | adaptive law on the elastic model Fe = ke·xc | elastic_adaptive |
| impedance | admittance (virtual mass-damper) + position loop, motion feed-forward | admittance |
| pi | PI force error -> compression rate, velocity loop, motion feed-forward | pi_force |

kb_true reads the tissue from its own parameters (kb_force_control knows nothing of the
simulated world); kb_run and kb_sweep fill them from the scenario's tissue_sim section when the
scenario does not set them (kb_suite.scenario).
"""
from __future__ import annotations

from kb_common.spec import Param
from kb_force_control.admittance import AdmittanceGains, AdmittanceLaw
from kb_force_control.elastic_adaptive import ElasticAdaptiveLaw, ElasticGains
from kb_force_control.identified import IdentifiedForceLaw, IdentifiedGains
from kb_force_control.kb_adaptive import PROJECTIONS, AdaptiveForceLaw, ForceGains, true_theta
from kb_force_control.pi_force import PIForceLaw, PIGains

LAW_NAMES = ("kb_adaptive", "kb_fixed", "kb_true", "kb_identified", "elastic_adaptive", "impedance", "pi")
PAPER_LAWS = ("kb_adaptive", "kb_fixed", "kb_true")
TRUE_TISSUE = ("tissue_alpha", "tissue_beta", "tissue_gamma")

LAW_PARAMS = (
    Param("law", "kb_adaptive", "force law: " + ", ".join(LAW_NAMES) + " (docs/CONTROL.md)", choices=LAW_NAMES,
          read_only=True),
    Param("projection", "box", "projection of θ̂ (kb_adaptive): 'box' into [theta_min, theta_max], 'physical' "
          "also above theta_floor > 0", choices=PROJECTIONS),
    Param("theta_floor", [1e-4, 1e-3, 1e-2], "physical projection: lower bounds of θ̂1 (m/N), θ̂2 (m/(N·s)), "
          "θ̂3 (1/s), > 0", 1e-12, 1e6),
    Param("tissue_alpha", 0.0567, "kb_true: the tissue's α, s (eq. 6; kb_run fills it from tissue_sim)", 1e-6, 100.0),
    Param("tissue_beta", 30.705, "kb_true: the tissue's β, N·s/m", 1e-6, 1e6),
    Param("tissue_gamma", 100.65, "kb_true: the tissue's γ, N/m", 1e-6, 1e7),
    Param("id_a", 10.0, "kb_identified: force-error gain a of Ḟs = Ḟd − a·ΔF (eq. 11) after the warm-up "
          "(during it: a), 1/s", 0.0, 1000.0),
    Param("pole_target", 150.0, "kb_identified: target force-rate pole (θ̂2 + k)/θ̂1, rad/s", 1.0, 1e5),
    Param("k_max", 5.0, "kb_identified: largest scheduled k, s", 0.0, 100.0),
    Param("k_start", 0.05, "kb_identified: k during the warm-up, s", 0.0, 100.0),
    Param("id_warmup", 2.0, "kb_identified: time before the identified θ̂ and scheduled k are used, s", 0.0, 1e4),
    Param("id_filter_time", 0.02, "kb_identified: time constant τ of the state-variable filter, s", 1e-4, 10.0),
    Param("id_forgetting_time", 20.0, "kb_identified: forgetting time constant of the least squares, s", 0.01, 1e6),
    Param("id_min_force", 0.2, "kb_identified: the fit uses periods with Fe above this, N", 0.0, 100.0),
    Param("id_min", [1e-3, 0.3, 1.0], "kb_identified: lower bounds of α̂ (s), β̂ (N·s/m), γ̂ (N/m), > 0", 1e-9, 1e7),
    Param("id_max", [1.0, 1e4, 1e5], "kb_identified: upper bounds of α̂, β̂, γ̂", 1e-9, 1e7),
    Param("elastic_L", 0.2, "elastic_adaptive: adaptation gain of the compliance ĉ", 0.0, 1e6),
    Param("elastic_c0", 0.02, "elastic_adaptive: initial compliance ĉ = 1/k̂e, m/N", 1e-9, 100.0),
    Param("elastic_c_min", 1e-4, "elastic_adaptive: lower bound of ĉ, m/N", 1e-9, 100.0),
    Param("elastic_c_max", 1.0, "elastic_adaptive: upper bound of ĉ, m/N", 1e-9, 100.0),
    Param("admittance_mass", 3.0, "impedance: virtual mass m_a, kg", 1e-6, 1e6),
    Param("admittance_damping", 10.0, "impedance: virtual damping d_a, N·s/m", 0.0, 1e6),
    Param("admittance_stiffness", 0.0, "impedance: virtual stiffness k_a, N/m (0: integrating)", 0.0, 1e7),
    Param("admittance_kp", 2500.0, "impedance: position loop stiffness, 1/s²", 0.0, 1e7),
    Param("admittance_kd", 100.0, "impedance: position loop damping, 1/s", 0.0, 1e5),
    Param("pi_kp", 0.09, "pi: proportional gain, compression rate per force error, m/(N·s)", 0.0, 100.0),
    Param("pi_ki", 0.45, "pi: integral gain, m/(N·s²)", 0.0, 1e4),
    Param("pi_kv", 300.0, "pi: velocity loop gain, 1/s", 0.0, 1e5),
)


def check_laws(v: dict) -> str | None:
    for name in ("theta_floor", "id_min", "id_max"):
        if len(v[name]) != 3:
            return f"{name} must have 3 values"
    if not all(lo < hi for lo, hi in zip(v["id_min"], v["id_max"])):
        return "id_min must be below id_max, element by element"
    if not v["elastic_c_min"] <= v["elastic_c0"] <= v["elastic_c_max"]:
        return "elastic_c_min <= elastic_c0 <= elastic_c_max must hold"
    if v["law"] == "kb_identified" and v["theta_hat_0"][1] <= 0:
        return "kb_identified needs θ̂2 = theta_hat_0[1] > 0 (1/β)"
    try:
        law_gains(v)
    except ValueError as err:
        return str(err)
    return None


def _paper_gains(v: dict) -> ForceGains:
    L = (v["L1"], v["L2"], v["L3"]) if v["law"] == "kb_adaptive" else (0.0, 0.0, 0.0)
    return ForceGains(k=v["k"], a=v["a"], L=L, regressor=v["regressor"], theta_min=tuple(v["theta_min"]),
                      theta_max=tuple(v["theta_max"]), projection=v["projection"],
                      theta_floor=tuple(v["theta_floor"]))


def law_gains(v: dict):
    """The gains of the law v['law'] from the controller's parameters (ValueError if bad)."""
    law = v["law"]
    if law in PAPER_LAWS:
        return _paper_gains(v)
    if law == "kb_identified":
        return IdentifiedGains(a=v["id_a"], a_start=v["a"], pole=v["pole_target"], k_max=v["k_max"],
                               k_start=v["k_start"],
                               warmup=v["id_warmup"], filter_time=v["id_filter_time"],
                               forgetting_time=v["id_forgetting_time"], min_force=v["id_min_force"],
                               bounds_min=tuple(v["id_min"]), bounds_max=tuple(v["id_max"]))
    if law == "elastic_adaptive":
        return ElasticGains(k=v["k"], a=v["a"], L=v["elastic_L"], c_0=v["elastic_c0"], c_min=v["elastic_c_min"],
                            c_max=v["elastic_c_max"])
    if law == "impedance":
        return AdmittanceGains(v["admittance_mass"], v["admittance_damping"], v["admittance_stiffness"],
                               v["admittance_kp"], v["admittance_kd"])
    return PIGains(v["pi_kp"], v["pi_ki"], v["pi_kv"])


def make_law(v: dict):
    """The force law the controller's parameters v choose, in its initial state."""
    law, gains = v["law"], law_gains(v)
    if law == "kb_true":
        return AdaptiveForceLaw(gains, true_theta(*(v[n] for n in TRUE_TISSUE)))
    if law in PAPER_LAWS:
        return AdaptiveForceLaw(gains, v["theta_hat_0"])
    if law == "kb_identified":
        return IdentifiedForceLaw(gains, v["theta_hat_0"])
    return {"elastic_adaptive": ElasticAdaptiveLaw, "impedance": AdmittanceLaw, "pi": PIForceLaw}[law](gains)
