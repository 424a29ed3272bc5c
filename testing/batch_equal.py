"""Equality of two numerical paths (a batched twin and N single objects, one engine and another):
their gap relative to the quantity's scale, checked against a tolerance that each test derives from
its computation (testing/simd_shift.py) and states beside it.

With KB_GAPS=FILE, every check also appends `test<TAB>gap` to FILE: how tolerances are measured.
"""
import os

import numpy as np


def gap(got, want) -> float:
    """max |got - want| over the largest |want| (a value crossing zero is compared with the size of
    its signal, not with itself); 0 where both are 0, inf where they are not finite at the same places."""
    got, want = np.asarray(got, float), np.asarray(want, float)
    assert got.shape == want.shape, (got.shape, want.shape)
    finite = np.isfinite(want)
    if not np.array_equal(finite, np.isfinite(got)) or not np.array_equal(got[~finite], want[~finite], equal_nan=True):
        return np.inf
    diff = np.max(np.abs(got[finite] - want[finite]), initial=0.0)
    scale = np.max(np.abs(want[finite]), initial=0.0)
    return float(diff / scale) if diff else 0.0


# A batched twin of the controller side (kb_force_control.batch) against its single objects, over
# these tests' horizons (up to 300 periods): the largest gap with another CPU's numpy emulated
# (KB_SIMD_SHIFT_ULPS=2, testing/simd_shift.py) is 2.3e-12 (kb_identified's closed loop), 6.3e-13
# for every other law; 400 times that, for the BLAS kernels (OpenBLAS also picks them by CPU) that
# the emulation leaves as they are.
RTOL = 1e-9


def assert_close(got, want, what: str = "", rtol: float = RTOL):
    """got equals want to rtol of its scale (rtol 0: bit for bit)."""
    g = gap(got, want)
    if os.environ.get("KB_GAPS"):
        with open(os.environ["KB_GAPS"], "a") as out:
            out.write(f"{os.environ.get('PYTEST_CURRENT_TEST', '?').split(' ')[0]}\t{g!r}\n")
    assert g <= rtol, f"{what}: {g:.3g} of its scale apart, more than {rtol:g}"
