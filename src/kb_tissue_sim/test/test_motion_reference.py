"""Tissue motion (Fig. 4) and force reference (eq. 26) against hand-computed values."""
import math
import os

import numpy as np
import pytest

from kb_force_control.reference import ForceReference
from kb_tissue_sim.motion import MAX_CSV_BYTES, MAX_CSV_ROWS, PhysiologicalMotion, ReplayedMotion

pytestmark = pytest.mark.unit

PAPER_FD = ForceReference(3.0, (1.2, 0.5, 0.8), (1.5, 1.0, 2.0), (0.0, 0.0, 0.0))
MOTION = PhysiologicalMotion(0.25, (0.003, 0.001, 0.003), (0.0, 1.0, 0.5), 1.2, (0.002, 0.0007, 0.002),
                             (0.0, 0.6, 0.3), (1.0, 0.4, 0.2))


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


def test_motion_starts_at_rest_position():
    assert np.allclose(MOTION.sample(0.0).position, 0.0)


def test_motion_derivatives_are_consistent():
    h = 1e-5
    for t in (0.3, 2.7, 11.1):
        m, mp, mm = MOTION.sample(t), MOTION.sample(t + h), MOTION.sample(t - h)
        assert np.allclose((mp.position - mm.position) / (2 * h), m.velocity, atol=1e-8)
        assert np.allclose((mp.velocity - mm.velocity) / (2 * h), m.acceleration, atol=1e-6)


def test_motion_amplitude_of_fig4():
    z = np.array([MOTION.sample(t).position for t in np.arange(0.0, 15.0, 0.01)])
    span = z.max(axis=0) - z.min(axis=0)
    assert 0.006 < span[0] < 0.014 and 0.006 < span[2] < 0.014  # about ±5 mm on X and Z
    assert 0.002 < span[1] < 0.005  # about -1..2 mm on Y


def test_replay_interpolates_and_holds_after_the_end(tmp_path):
    t = np.linspace(0, 2, 201)
    xyz = np.stack([0.01 * np.sin(t), 0.0 * t, 0.002 * t], axis=1) + 0.5
    csv = tmp_path / "motion.csv"
    np.savetxt(csv, np.column_stack([t, xyz]), delimiter=",", header="t,x,y,z")
    replay = ReplayedMotion.from_csv(str(csv))
    s = replay.sample(1.0)
    assert s.position == pytest.approx([0.01 * math.sin(1.0), 0.0, 0.002], abs=1e-7)
    assert s.velocity == pytest.approx([0.01 * math.cos(1.0), 0.0, 0.002], abs=1e-5)
    end = replay.sample(5.0)
    assert np.allclose(end.velocity, 0.0) and end.position[2] == pytest.approx(0.004)


@pytest.mark.parametrize("content, message", [
    ("0,1,2\n1,2,3\n2,3,4\n3,4,5\n", "4 columns"),
    ("0,0,0,0\n1,0,0,0\n1,0,0,0\n2,0,0,0\n", "increase"),
    ("0,0,0,0\n1,nan,0,0\n2,0,0,0\n3,0,0,0\n", "non-finite"),
    ("0,0,0,0\nx,y\n", "cannot read"),
    ("", "has no rows"),
    ("t,x,y,z\n", "has no rows"),
])
def test_bad_replay_files_are_refused(tmp_path, content, message):
    csv = tmp_path / "bad.csv"
    csv.write_text(content)
    with pytest.raises(ValueError, match=message):
        ReplayedMotion.from_csv(str(csv))


def test_missing_replay_file_is_refused(tmp_path):
    with pytest.raises(ValueError, match="cannot read motion CSV"):
        ReplayedMotion.from_csv(str(tmp_path / "none.csv"))


def test_a_header_line_and_a_byte_order_mark_are_skipped(tmp_path):
    rows = "".join(f"{t},0,0,{0.001 * t}\n" for t in range(5))
    for text in ("t,x,y,z\n" + rows, "\ufeff" + rows, "\ufeff# a comment\nt, x, y, z\n" + rows):
        csv = tmp_path / "motion.csv"
        csv.write_text(text, encoding="utf-8")
        assert ReplayedMotion.from_csv(str(csv)).sample(2.0).position == pytest.approx([0.0, 0.0, 0.002])


def test_a_replay_file_past_the_byte_limit_is_refused_before_it_is_read(tmp_path):
    csv = tmp_path / "huge.csv"
    csv.write_text("0,0,0,0\n")
    os.truncate(csv, MAX_CSV_BYTES + 1)  # sparse: 16 MiB that would take seconds to parse
    with pytest.raises(ValueError, match=rf"cannot read motion CSV {csv}: it is {MAX_CSV_BYTES + 1} bytes, past the "
                                         rf"limit of {MAX_CSV_BYTES} \(kb_tissue_sim.motion.MAX_CSV_BYTES\)"):
        ReplayedMotion.from_csv(str(csv))


def test_a_replay_file_past_the_row_limit_is_refused(tmp_path):
    csv = tmp_path / "long.csv"
    csv.write_text("".join(f"{t},0,0,0\n" for t in range(MAX_CSV_ROWS + 1)))
    with pytest.raises(ValueError, match=rf"motion CSV {csv} has more than {MAX_CSV_ROWS} rows, past the limit"):
        ReplayedMotion.from_csv(str(csv))
    csv.write_text("".join(f"{t},0,0,0\n" for t in range(MAX_CSV_ROWS)))
    assert ReplayedMotion.from_csv(str(csv)).sample(1.0).position == pytest.approx([0, 0, 0])  # at the limit: read


def test_a_replay_file_that_is_not_a_regular_file_is_refused():
    with pytest.raises(ValueError, match="cannot read motion CSV /dev/zero: it is not a regular file"):
        ReplayedMotion.from_csv("/dev/zero")
