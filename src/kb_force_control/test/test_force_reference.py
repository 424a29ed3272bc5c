"""The force reference (eq. 26) against hand-computed values."""
import math

import pytest

from kb_force_control.reference import ForceReference

pytestmark = pytest.mark.unit

PAPER_FD = ForceReference(3.0, (1.2, 0.5, 0.8), (1.5, 1.0, 2.0), (0.0, 0.0, 0.0))


def test_eq26_at_zero():
    fd, fd_dot, fd_ddot = PAPER_FD.sample(0.0)
    assert fd == pytest.approx(3.0)
    assert fd_dot == pytest.approx(1.2 * 1.5 + 0.5 * 1.0 + 0.8 * 2.0)  # 3.9 N/s
    assert fd_ddot == pytest.approx(0.0)


def test_eq26_at_half_pi():
    t = math.pi / 2
    fd, fd_dot, fd_ddot = PAPER_FD.sample(t)
    assert fd == pytest.approx(3 + 1.2 * math.sin(1.5 * t) + 0.5 * 1.0 + 0.8 * 0.0)
    assert fd_dot == pytest.approx(1.8 * math.cos(1.5 * t) + 0.0 + 1.6 * (-1.0))
    assert fd_ddot == pytest.approx(-2.7 * math.sin(1.5 * t) - 0.5 - 0.0)


def test_reference_lengths_must_agree():
    with pytest.raises(ValueError, match="same length"):
        ForceReference(3.0, (1.0, 2.0), (1.0,), (0.0,))
