"""What the batched engine's own arithmetic saves against the single objects called per run, per
period of N runs: the Kalman filter (the batch's block arithmetic, filterpy's KalmanFilter per
run) and the robot's kinematics (d2m2_description.batch's chain, Pinocchio per run). Prints a
Markdown table (docs/results/performance.md quotes it).

    python -m kb_experiments.bench_batch_parts [--sizes 100 1000] [--repeats 7]
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin

from d2m2_description.batch import Chain
from d2m2_description.model import WORKING_TIP, load_model, tool_frame_id, tool_kinematics, working_pose
from kb_force_control import config
from kb_force_control.batch.kalman import ForceFilterBatch


def median_ms(call, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        call()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def rows(n: int, repeats: int, rng) -> list:
    model = load_model()
    data, fid = model.createData(), tool_frame_id(model)
    q = working_pose(model, data, WORKING_TIP) + 0.01 * rng.standard_normal((n, model.nv))
    v = 0.1 * rng.standard_normal((n, model.nv))
    chain = Chain(model)
    values = {p.name: p.default for p in config.FILTER_PARAMS}
    batch = ForceFilterBatch([config.make_filter(values) for _ in range(n)])
    singles = [config.make_filter(values).kf for _ in range(n)]
    z, valid = rng.standard_normal((n, 3)), np.ones(n, bool)

    def filterpy_per_run():
        for kf, zi in zip(singles, z):
            kf.predict()
            kf.update(zi)
    return [("Kalman filter", median_ms(lambda: batch.update(z, valid), repeats), median_ms(filterpy_per_run, repeats)),
            ("tool kinematics with J̇q̇", median_ms(lambda: chain.tool_kinematics(q, v), repeats),
             median_ms(lambda: [tool_kinematics(model, data, qi, vi) for qi, vi in zip(q, v)], repeats)),
            ("linear Jacobian (the plant's RK4 stages)", median_ms(lambda: chain.linear_jacobian(q), repeats),
             median_ms(lambda: [pin.computeFrameJacobian(model, data, qi, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
                                for qi in q], repeats))]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[100, 1000])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    print("| part | runs | batch, ms a period | single object per run, ms | ratio |\n|---|---|---|---|---|")
    for n in args.sizes:
        for name, batch, single in rows(n, args.repeats, rng):
            print(f"| {name} | {n} | {batch:.3f} | {single:.3f} | {single / batch:.1f} |")


if __name__ == "__main__":
    main()
