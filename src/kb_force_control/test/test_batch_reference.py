"""make_reference_batch equals N single profiles (multisine eq. 26, steps, random): Fd, Ḟd, F̈d."""
import numpy as np
import pytest
from batch_equal import assert_close

from kb_common.spec import resolve
from kb_force_control import config
from kb_force_control.batch.reference import make_reference_batch

pytestmark = [pytest.mark.unit, pytest.mark.simd]

N = 9


def _runs(profile, rng):
    base = resolve(config.REFERENCE_PARAMS, {})
    vs = []
    for i in range(N):
        terms = int(rng.integers(1, 5))  # runs of different lengths: padded in the twin
        vs.append({**base, "profile": profile, "offset": rng.uniform(2, 4), "amplitudes": list(rng.uniform(-1, 1, terms)),
                   "frequencies": list(rng.uniform(0, 10, terms)), "phases": list(rng.uniform(-3, 3, terms)),
                   "steps.levels": list(rng.uniform(1, 5, int(rng.integers(1, 4)))),
                   "steps.hold": rng.uniform(0.01, 0.2), "steps.edge": rng.uniform(0.01, 0.1),
                   "random.bounds": [1.0, rng.uniform(2, 6)], "random.bandwidth": rng.uniform(0.5, 20),
                   "random.components": int(rng.integers(1, 9)), "random.seed": int(rng.integers(0, 1000))})
    return vs


@pytest.mark.parametrize("profile", ["multisine", "steps", "random"])
def test_every_profile_equals_its_singles(profile):
    rng = np.random.default_rng(7)
    vs = _runs(profile, rng)
    batch, singles = make_reference_batch(vs), [config.make_reference(v) for v in vs]
    for i, t in enumerate(np.concatenate([[-0.1, 0.0], np.sort(rng.uniform(0, 3, 300))])):
        if i == 150:  # runs end: the others go on
            keep = np.array([0, 2, 3, 7])
            batch.keep(keep)
            singles = [singles[j] for j in keep]
        got = batch.sample(t)
        want = np.array([s.sample(t) for s in singles])
        for k, name in enumerate(("Fd", "Fd_dot", "Fd_ddot")):
            assert_close(got[k], want[:, k], f"{profile} {name} at t = {t}")


def test_a_batch_of_two_profiles_is_refused():
    vs = _runs("multisine", np.random.default_rng(1))
    vs[1]["profile"] = "steps"
    with pytest.raises(ValueError, match="one profile"):
        make_reference_batch(vs)
