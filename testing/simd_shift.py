"""Another CPU's numpy, emulated: its transcendental functions' results moved by a few ulp in every
module of the suite (math, the C library's, stays as it is).

numpy's float64 exp, log, sin, cos (its own SIMD kernels, AVX-512 among them, or the C library's
where it has none) are each within 1 ulp of the exact value (numpy's accuracy tests,
umath-validation-set-*.csv), so two CPUs' results differ by at most 2 ulp on one operand. Moving
every such result by 2 ulp, the same way at every call, is the most a change of SIMD path can do at
each step; how far two paths then drift apart over a test's horizon is what its tolerance must allow.

KB_SIMD_SHIFT_ULPS=2 (conftest.py) runs the `simd` tests so.
"""
from __future__ import annotations

import contextlib
import sys
import types

import numpy as np

MOVED = ("exp", "expm1", "log", "log1p", "sin", "cos", "tan", "tanh", "arctan", "arctan2", "power")
PACKAGES = ("d2m2_description", "kb_")


def _moved(ufunc, ulps: int):
    def call(*args, **kw):
        out = ufunc(*args, **kw)
        for _ in range(abs(ulps)):
            out = np.nextafter(out, np.inf if ulps > 0 else -np.inf)
        return out
    return call


def shifted_numpy(ulps: int) -> types.SimpleNamespace:
    """A stand-in for the numpy module whose MOVED functions answer `ulps` ulp off (up if > 0)."""
    ns = types.SimpleNamespace(**{k: getattr(np, k) for k in dir(np) if not k.startswith("__")})
    for name in MOVED:
        setattr(ns, name, _moved(getattr(np, name), ulps))
    return ns


@contextlib.contextmanager
def other_cpu(ulps: int = 2):
    """Within: every loaded module of the suite sees shifted_numpy(ulps) as its `np`."""
    shifted = shifted_numpy(ulps)
    modules = [m for name, m in list(sys.modules.items())
               if name.startswith(PACKAGES) and getattr(m, "np", None) is np]
    try:
        for m in modules:
            m.np = shifted
        yield
    finally:
        for m in modules:
            m.np = np
