"""Tissue motion (Fig. 4) and its replay from a file, against hand-computed values."""
import math
import os

import numpy as np
import pytest

from kb_tissue_sim.motion import MAX_CSV_BYTES, MAX_CSV_ROWS, PhysiologicalMotion, ReplayedMotion

pytestmark = pytest.mark.unit

MOTION = PhysiologicalMotion(0.25, (0.003, 0.001, 0.003), (0.0, 1.0, 0.5), 1.2, (0.002, 0.0007, 0.002),
                             (0.0, 0.6, 0.3), (1.0, 0.4, 0.2))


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


def _motion(**changes):
    from kb_common.spec import resolve
    from kb_tissue_sim import config
    return config.make_motion(resolve(config.TISSUE_PARAMS, changes))


def test_without_variability_the_motion_is_the_papers_metronome_bit_for_bit():
    motion = _motion()
    assert type(motion) is PhysiologicalMotion
    for t in (0.0, 0.123, 7.7, 29.999):
        a, b = motion.sample(t), MOTION.sample(t)
        assert all(np.array_equal(x, y) for x, y in ((a.position, b.position), (a.velocity, b.velocity),
                                                     (a.acceleration, b.acceleration)))


def test_heart_rate_variability_gives_beat_intervals_of_that_spread_and_smooth_derivatives():
    from kb_tissue_sim.rhythm import Rhythm
    rhythm = Rhythm(1 / 1.2, 0.05, [1, 2])
    rhythm.count(600.0)
    intervals = rhythm._lengths[:720]
    assert intervals.std() / intervals.mean() == pytest.approx(0.05, rel=0.15)
    assert rhythm.count(float(rhythm._starts[100]))[0] == pytest.approx(100.0, abs=1e-9)  # exact at each beat
    motion = _motion(heart_rate_variability=0.05, respiration_variability=0.1, respiration_depth_variability=0.1,
                     ectopic_beat_rate=0.05)
    assert np.allclose(motion.sample(0.0).position, 0.0)
    h = 1e-6
    for t in np.linspace(0.01, 20.0, 400):
        m, mp, mm = motion.sample(t), motion.sample(t + h), motion.sample(t - h)
        assert np.allclose((mp.position - mm.position) / (2 * h), m.velocity, atol=1e-8)
        assert np.allclose((mp.velocity - mm.velocity) / (2 * h), m.acceleration, atol=1e-6)


def test_an_ectopic_beat_comes_early_and_its_pause_makes_up_the_two():
    from kb_tissue_sim.rhythm import ECTOPIC, Rhythm
    rhythm = Rhythm(1.0, 0.0, [1, 2], ectopic_rate=0.1)
    early = np.flatnonzero(np.isclose(rhythm._lengths, ECTOPIC))
    assert early.size > 20
    assert np.allclose(rhythm._lengths[early] + rhythm._lengths[early + 1], 2.0)


def test_a_variability_of_a_still_rhythm_is_refused():
    from kb_common.spec import resolve
    from kb_tissue_sim import config
    values = resolve(config.TISSUE_PARAMS, {"heart_frequency": 0.0, "heart_rate_variability": 0.05})
    assert "needs heart_frequency > 0" in config.check_tissue(values)
