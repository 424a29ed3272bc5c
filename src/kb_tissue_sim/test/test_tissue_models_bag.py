"""Each tissue model's contact force, recomputed from a bag's own poses and twists with the model's
equation and the parameters the bag recorded, matches the recorded true force."""
import numpy as np
import pytest

from bag_io import custom_data, read_topics
from node_procs import CONFIG
from kb_common import topics

pytestmark = pytest.mark.process

DURATION = 0.8  # s
SUBSTEPS = 200  # fine Euler steps per period for the models with memory (an independent integration)


def compression(bag) -> tuple:
    """(t, xc, ẋc, recorded Fe) along the inward normal: xc = z_tissue − z_tool (eq. 1)."""
    m = read_topics(bag, {topics.EE_POSE, topics.EE_TWIST, topics.TISSUE_POSE, topics.TISSUE_TWIST,
                          topics.CONTACT_WRENCH})
    z = lambda topic, f: np.array([f(msg) for _, msg in m[topic]])  # noqa: E731
    x_c = z(topics.TISSUE_POSE, lambda p: p.pose.position.z) - z(topics.EE_POSE, lambda p: p.pose.position.z)
    x_c_dot = z(topics.TISSUE_TWIST, lambda t: t.twist.linear.z) - z(topics.EE_TWIST, lambda t: t.twist.linear.z)
    f_e = z(topics.CONTACT_WRENCH, lambda w: w.wrench.force.z)
    return np.arange(f_e.size) * 1e-3, x_c, x_c_dot, f_e


def lag(x_c, x_c_dot, tau: float, drive) -> np.ndarray:
    """τ·Ḟ + F = drive(xc, ẋc), F >= 0, F(0) = 0: forward Euler on SUBSTEPS steps a period, the drive
    interpolated linearly between stamps."""
    g = drive(x_c, x_c_dot)
    f, out, h = 0.0, [0.0], 1e-3 / SUBSTEPS
    for k in range(1, g.size):
        for j in range(SUBSTEPS):
            f += h * (g[k - 1] + (g[k] - g[k - 1]) * (j + 0.5) / SUBSTEPS - f) / tau
        f = max(f, 0.0)
        out.append(f)
    return np.array(out)


def recomputed(model: str, p: dict, x_c, x_c_dot) -> np.ndarray:
    inside = x_c > 0
    if model == "kelvin_boltzmann":  # Fe = γ·xc + β·ẋc − α·Ḟe
        return lag(x_c, x_c_dot, p["alpha"], lambda x, v: p["gamma"] * x + p["beta"] * v)
    if model == "maxwell":  # F + (b/k)·Ḟ = b·ẋc
        k, b = p["maxwell.stiffness"], p["maxwell.damping"]
        return lag(x_c, x_c_dot, b / k, lambda x, v: b * v)
    if model == "kelvin_voigt":  # F = k·xc + b·ẋc
        f = p["kelvin_voigt.stiffness"] * x_c + p["kelvin_voigt.damping"] * x_c_dot
    elif model == "hunt_crossley":  # F = k·xcⁿ + λ·xcⁿ·ẋc
        xn = np.where(inside, x_c, 0.0) ** p["hunt_crossley.exponent"]
        f = p["hunt_crossley.stiffness"] * xn + p["hunt_crossley.damping"] * xn * x_c_dot
    else:  # elastic: F = k·xc
        f = p["elastic.stiffness"] * x_c
    f = np.where(inside, np.maximum(f, 0.0), 0.0)
    f[0] = 0.0  # first contact
    return f


@pytest.mark.parametrize("model", ["kelvin_boltzmann", "kelvin_voigt", "maxwell", "hunt_crossley", "elastic"])
def test_the_recorded_force_is_the_models_equation_of_the_recorded_motion(procs, tmp_path, model):
    scenario = tmp_path / f"{model}.yaml"
    scenario.write_text((CONFIG / "paper.yaml").read_text().replace(
        "tissue_sim:\n  ros__parameters:\n", f"tissue_sim:\n  ros__parameters:\n    model: {model}\n"))
    bag = tmp_path / "bag"
    result = procs.run("kb_run", "--engine", "inprocess", "--scenario", scenario, "--duration", DURATION,
                       "--bag", bag)
    assert result.returncode in (0, 3), result.stderr  # 3: the safe stop (Kelvin-Voigt), the bag written
    params = custom_data(bag)["kb.parameters"]["tissue_sim"]
    assert params["model"] == model
    t, x_c, x_c_dot, f_e = compression(bag)
    f = recomputed(model, params, x_c, x_c_dot)
    assert np.max(f_e) > 0.3  # in contact: not a comparison of zeros
    assert np.sqrt(np.mean((f - f_e) ** 2)) <= 0.01 * np.sqrt(np.mean(f_e ** 2))
