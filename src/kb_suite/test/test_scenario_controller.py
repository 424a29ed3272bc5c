"""A plan's controller: the scenario's law by default, the paper's two laws by the demo's names."""
import numpy as np
import pytest

from kb_common.spec import ConfigError
from kb_suite import engine
from kb_suite.scenario import make_plan

pytestmark = pytest.mark.unit

LAW = "adaptive_force_controller"


def test_without_a_controller_the_scenarios_law_runs_and_paper_yaml_ships_kb_identified():
    plan = make_plan("paper")
    assert plan.values[LAW]["law"] == plan.controller == "kb_identified"
    assert make_plan("paper_printed").values[LAW]["law"] == "kb_adaptive"  # the printed numbers: the paper's law


@pytest.mark.parametrize("controller, law", [("fixed", "kb_fixed"), ("adaptive", "kb_adaptive"), ("pi", "pi")])
def test_fixed_and_adaptive_are_the_papers_laws_any_other_is_a_law_by_name(controller, law):
    plan = make_plan("paper", controller)
    assert plan.values[LAW]["law"] == law and plan.overrides[LAW]["law"] == law  # the nodes get it too
    assert plan.controller == controller


def test_the_fixed_run_is_the_adaptive_law_with_no_adaptation_to_the_last_bit():
    """kb_fixed is what --controller fixed ran before it had a name (L1 = L2 = L3 = 0): the demo's
    fixed result is unchanged."""
    fixed = engine.run(make_plan("paper", "fixed", duration=0.3).values, 0.3)
    frozen = engine.run(make_plan("paper", "adaptive", duration=0.3,
                                  changes={LAW: {"L1": 0.0, "L2": 0.0, "L3": 0.0}}).values, 0.3)
    assert np.array_equal(fixed.f_e, frozen.f_e) and np.array_equal(fixed.u, frozen.u)
    assert np.max(np.abs(fixed.f_e)) > 0.1


@pytest.mark.parametrize("controller, changes, message", [
    ("magic", {}, "unknown controller 'magic'"),
    ("adaptive", {LAW: {"law": "pi"}}, "the law is given twice"),
    ("fixed", {LAW: {"L1": 1.0}}, "the fixed controller does not adapt")])
def test_a_controller_that_cannot_be_run_is_refused(controller, changes, message):
    with pytest.raises(ConfigError, match=message):
        make_plan("paper", controller, changes=changes)
