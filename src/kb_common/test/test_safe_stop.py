"""The safe-stop line: what the controller writes, the analysis reads back (kb_common.safe_stop)."""
import pytest

from kb_common.safe_stop import format_safe_stop, parse_safe_stop

pytestmark = pytest.mark.unit


def test_the_line_reads_back_its_time_to_the_ms_and_its_whole_reason():
    reason = "foreign publisher on /x from node /hostile (gid ab): not /force_filter\nsecond line"
    line = format_safe_stop(1.23456, reason)
    assert line.startswith("SAFE STOP since t = 1.235 s: ")
    assert parse_safe_stop(line) == ("1.235", reason)


def test_a_line_not_in_the_form_is_not_read():
    assert parse_safe_stop("tracking the force reference") is None
    assert parse_safe_stop("SAFE STOP at 1 s") is None

