"""batch.chain's numpy kinematics and dynamics terms equal Pinocchio's (model.tool_kinematics,
dynamics_terms) run by run, at random states and mass scales; ModelTerms either way."""
import numpy as np
from batch_equal import assert_close

from d2m2_description.model import dynamics_terms, load_model, tool_kinematics
from kb_force_control.batch.chain import Chain, is_chain
from kb_force_control.batch.dynamics import ModelTerms

N = 6


def _runs(rng):
    models = [load_model(mass_scale=s) for s in rng.uniform(0.5, 2.0, N)]
    return models, rng.uniform(-2.0, 2.0, (N, 5)), rng.normal(0.0, 2.0, (N, 5))


def test_the_chain_equals_pinocchio_run_by_run():
    models, q, v = _runs(np.random.default_rng(0))
    assert is_chain(models[0])
    got = Chain(models).terms(q, v)
    want = []
    for model, qi, vi in zip(models, q, v):
        data = model.createData()
        tool = tool_kinematics(model, data, qi, vi)
        want.append((*dynamics_terms(model, data, qi, vi), tool.p, tool.R, tool.v_lin, tool.omega, tool.J, tool.Jdot_qdot))
    for k, name in enumerate(("M", "h", "p", "R", "v_lin", "omega", "J", "Jdot_qdot")):
        assert_close(got[k], [w[k] for w in want], name)


def test_model_terms_through_the_chain_equal_pinocchio_run_by_run():
    models, q, v = _runs(np.random.default_rng(1))
    chain, per_run = ModelTerms(models), ModelTerms(models)
    per_run.chain = None  # a model that is not the D2M2 chain goes through Pinocchio run by run
    chain.keep(np.array([4, 0, 2]))
    per_run.keep(np.array([4, 0, 2]))
    got, want = chain.terms(q[[4, 0, 2]], v[[4, 0, 2]]), per_run.terms(q[[4, 0, 2]], v[[4, 0, 2]])
    for name in ("p", "R", "v_lin", "omega", "Mx", "bias"):
        assert_close(getattr(got, name), getattr(want, name), name)
