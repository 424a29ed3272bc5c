"""Scenario names (kb_suite.scenario.find_scenario): an unknown one is refused in one short line."""
import pytest

from kb_common.spec import ConfigError
from kb_suite.scenario import find_scenario

pytestmark = pytest.mark.unit


def test_a_huge_scenario_name_gives_a_short_error():
    """A 900 KB --scenario gave a 1.8 MB error line."""
    with pytest.raises(ConfigError) as err:
        find_scenario("x" * 900_000)
    assert str(err.value).startswith("unknown scenario 'xxx") and "(900002 characters)" in str(err.value)
    assert len(str(err.value)) < 1000
