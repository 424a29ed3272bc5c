"""The harmonic tissue-motion estimator behind a 30 Hz camera, 40 ms late, 0.1 mm noise: true against
estimated tissue position and velocity (Z), from one in-process run of the paper scenario.

    .venv/bin/python docs/results/world/estimator_figure.py OUT.png [NODE.NAME=VALUE ...]

Prints the estimator's RMS errors (position mm, velocity mm/s) and the RMS of the true force error
over the last 10 s of 30 s; draws seconds 25-28. NODE.NAME=VALUE (YAML values) change the
scenario further, e.g. tissue_sim.heart_rate_variability=0.05 or
adaptive_force_controller.tissue_filter_mode=continuous.
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402

from kb_suite import engine  # noqa: E402
from kb_suite.scenario import make_plan  # noqa: E402

DURATION, WINDOW, SHOWN = 30.0, 10.0, (25.0, 28.0)


class Recorded:
    """The run's tissue filter, with each period's capture, sample and estimate kept (Z)."""

    def __init__(self, tissue_filter):
        self.tissue_filter, self.rows = tissue_filter, []

    def update(self, p, v, a, captured, now):
        out = self.tissue_filter.update(p, v, a, captured, now)
        self.rows.append((now, captured, p[2], out[0][2], out[1][2]))
        return out


def main(out: str, *given: str):
    changes = {"tissue_sim": {"tracking_rate": 30.0, "tracking_delay": 0.04, "tracking_noise": 1e-4},
               "adaptive_force_controller": {"tissue_filter_mode": "harmonic"}}
    for item in given:
        name, value = item.split("=", 1)
        node, param = name.split(".", 1)
        changes.setdefault(node, {})[param] = yaml.safe_load(value)
    plan = make_plan("paper", duration=DURATION, changes=changes)
    loop = engine.Loop(plan.values)
    loop.tissue_filter = recorded = Recorded(loop.tissue_filter)
    truth = []
    trace = engine.run(plan.values, DURATION, loop=loop,
                       on_step=lambda ns, r: truth.append((r[1].tissue.position[2], r[1].tissue.velocity[2])))
    t, captured, sample, p_hat, v_hat = np.array(recorded.rows).T
    p_true, v_true = np.array(truth).T
    last = t >= DURATION - WINDOW - 1e-9
    rms = lambda x: float(np.sqrt(np.mean(np.square(x[last]))))  # noqa: E731
    print(f"estimator RMS over the last {WINDOW:g} s: position {1e3 * rms(p_hat - p_true):.4f} mm, "
          f"velocity {1e3 * rms(v_hat - v_true):.3f} mm/s; the held camera sample {1e3 * rms(sample - p_true):.3f}"
          f" mm; force error RMS {rms(trace.error):.4f} N")
    shown = (t >= SHOWN[0]) & (t < SHOWN[1])
    fig, (ax_p, ax_v) = plt.subplots(2, 1, sharex=True, figsize=(9, 6))
    ax_p.plot(t[shown], 1e3 * (p_true[shown] - p_true[0]), "k", label="true")
    ax_p.plot(t[shown], 1e3 * (sample[shown] - p_true[0]), color="0.6", label="camera (held, late, noisy)")
    ax_p.plot(t[shown], 1e3 * (p_hat[shown] - p_true[0]), "r--", label="estimated")
    ax_p.set_ylabel("tissue z (mm)")
    ax_p.legend(loc="upper right", fontsize=8)
    ax_v.plot(t[shown], 1e3 * v_true[shown], "k", label="true")
    ax_v.plot(t[shown], 1e3 * v_hat[shown], "r--", label="estimated")
    ax_v.set_ylabel("tissue ż (mm/s)")
    ax_v.set_xlabel("t (s)")
    ax_v.legend(loc="upper right", fontsize=8)
    v = plan.values
    fig.suptitle(f"{v['adaptive_force_controller']['tissue_filter_mode']} tissue filter, 30 Hz camera, 40 ms, 0.1 mm; "
                 f"heart-rate variability {100 * v['tissue_sim']['heart_rate_variability']:g} %")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main(*sys.argv[1:])
