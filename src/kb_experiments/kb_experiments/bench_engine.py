"""kb_bench's engine measures: the in-process engine's real-time factor and each core module's
cost per period, the library calls' floor, a parameter study's throughput, the RK4 substep error."""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from kb_bringup import run
from kb_experiments import study
from kb_suite import engine
from kb_suite.scenario import make_plan
from kb_common.stamps import period_ns


# (label, Loop attribute, method): the core modules one engine period runs, in order
STAGES = (("tissue contact (motion, Kelvin-Boltzmann, sensor)", "tissue", "update"),
          ("Kalman filter (filterpy)", "filter", "update"), ("force reference", "reference", "sample"),
          ("controller (CartesianController.update)", "controller", "update"),
          ("plant (RK4 with Pinocchio ABA)", "plant", "advance"))


def _timed(obj, method: str, out: list):
    """Wrap obj.method so that each call's duration (ns) is appended to out."""
    call = getattr(obj, method)

    def timed(*args):
        t0 = time.perf_counter_ns()
        result = call(*args)
        out.append(time.perf_counter_ns() - t0)
        return result
    object.__setattr__(obj, method, timed)  # some stages are frozen dataclasses


def _engine_loop(plan, stages: dict | None = None) -> float:
    """Run plan through the engine's Loop (stage durations into `stages` if given); wall s."""
    loop = engine.Loop(plan.values)
    for label, attr, method in STAGES if stages is not None else ():
        _timed(getattr(loop, attr), method, stages.setdefault(label, []))
    step = period_ns(plan.rate)
    t0 = time.monotonic()
    for i in range(round(plan.duration * plan.rate)):
        loop.step(i * step)
    return time.monotonic() - t0


def engine_once(duration: float) -> dict:
    plan = make_plan("paper", "adaptive", duration=duration)
    rtf = duration / _engine_loop(plan)
    stages = {}
    _engine_loop(plan, stages)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.monotonic()
        if run.execute_inprocess(plan, Path(tmp) / "bag") != 0:
            raise SystemExit("kb_bench: the in-process run failed")
        rtf_bag = duration / (time.monotonic() - t0)
    return {"rtf": rtf, "rtf_bag": rtf_bag, "stages_us": {k: np.array(v) / 1e3 for k, v in stages.items()}}


FLOOR_CALLS = 2000  # periods per timed batch of library_floor


def library_floor(batches: int = 30, calls: int = FLOOR_CALLS) -> np.ndarray:
    """µs per period of the library calls alone that one engine period makes (Pinocchio, filterpy,
    numpy's generator, LAPACK), back to back on the engine's own objects after 1 s of the paper
    run, with none of the Python that links them: what a period would cost if that Python were
    free. One value per batch of `calls` periods."""
    import pinocchio as pin
    from scipy.linalg.lapack import dposv

    from d2m2_description.model import tool_frame_id

    plan = make_plan("paper", "adaptive", duration=1.0)
    loop, step = engine.Loop(plan.values), period_ns(plan.rate)
    for i in range(round(plan.rate)):
        loop.step(i * step)
    plant, ctrl, kf, rng = loop.plant, loop.controller, loop.filter.kf, loop.tissue.rng
    q, v, lwa, fid = plant.state.q, plant.state.v, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED, tool_frame_id(plant.model)
    tau, z, spd = np.zeros(plant.model.nv), np.zeros(3), np.eye(plant.model.nv)

    def period():
        for _ in range(4):  # the plant's RK4 stages (kb_tissue_sim.dynamics)
            pin.computeFrameJacobian(plant.model, plant.data, q, fid, lwa)
            pin.aba(plant.model, plant.data, q, v, tau)
        for model, data in ((plant.model, plant.data), (ctrl.model, ctrl.data)):  # tool_kinematics, twice
            pin.forwardKinematics(model, data, q, v, tau)
            pin.computeJointJacobians(model, data)
            pin.updateFramePlacement(model, data, fid)
            pin.getFrameVelocity(model, data, fid, lwa)
            pin.getFrameClassicalAcceleration(model, data, fid, lwa)
            pin.getFrameJacobian(model, data, fid, lwa)
        pin.crba(ctrl.model, ctrl.data, q)  # dynamics_terms
        pin.nonLinearEffects(ctrl.model, ctrl.data, q, v)
        dposv(spd, spd)  # operational_space's two Cholesky solves
        dposv(spd, spd)
        kf.predict_steadystate()  # the Kalman filter once converged
        kf.update_steadystate(z)
        rng.uniform(-1.0, 1.0, 3)  # the sensor noise

    def batch():
        t0 = time.perf_counter_ns()
        for _ in range(calls):
            period()
        return (time.perf_counter_ns() - t0) / calls / 1e3
    return np.array([batch() for _ in range(batches)])


STUDY_RUNS = 4  # engine runs per timed study


def study_once(duration: float) -> float:
    """Real-time factor of a parameter study as kb_sweep runs it: STUDY_RUNS paper runs (seeds 1, 2, ...)
    spread over one worker per core, all runs' simulated time over the study's wall time."""
    tasks = {i: (make_plan("paper", "adaptive", duration=duration, seed=i + 1).values, duration)
             for i in range(STUDY_RUNS)}
    t0 = time.monotonic()
    outcomes = [summary.outcome for _, (summary, _) in study.spread(study.summarize_run, tasks, os.cpu_count())]
    wall = time.monotonic() - t0
    if outcomes != ["ok"] * STUDY_RUNS:
        raise SystemExit(f"kb_bench: a study run did not end ok: {outcomes}")
    return STUDY_RUNS * duration / wall


def substep_error(duration: float) -> float:
    """Max |ΔFe| (N) between the default plant integration (substeps) and ten RK4 steps per period."""
    forces = []
    for substeps in (make_plan("paper", "adaptive").values["d2m2_plant"]["substeps"], 10):
        plan = make_plan("paper", "adaptive", duration=duration)
        plan.values["d2m2_plant"]["substeps"] = substeps
        forces.append(engine.run(plan.values, duration).f_e)
    return float(np.max(np.abs(forces[0] - forces[1])))


