"""kb_run: run the suite's nodes (processes, or composed here), record the run into a bag, stop cleanly.

    kb_run [--scenario paper] [--controller fixed|adaptive|LAW] [--duration S] [--rate HZ]
           [--seed N] [--bag PATH] [--overwrite] [--realtime] [--engine nodes|composed|inprocess]

Without --controller the scenario's law runs (config/paper.yaml: kb_identified, the
stability-aware law of docs/CONTROL.md); --controller fixed / adaptive run the paper's laws
kb_fixed / kb_adaptive (its Fig. 6 / Fig. 7 runs, make demo), any other law is given by its name.

Exit status: 0 run complete and every loop topic recorded once per period; 1 a node failed or
the loop stalled (the message names the node); 2 bad configuration (nothing started); 3 the
controller latched its safe stop or the robot's guard stopped the robot (the run goes on to its
end, retracting and holding); 4 a foreign publisher was seen on a loop or lock-step topic (named,
with its GID; the nodes failed safe), whatever else ended the run, or another participant held a
suite node name, topic or service (before the start: nothing started; during the run: it ends); 5
--realtime: more than --late-limit of the periods were late (the loop did not keep the wall
clock's pace); 130/143 stopped by Ctrl-C/SIGTERM (the bag is closed and readable either way).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import yaml

from kb_bringup import engine_bag
from kb_bringup.bag_process import BagError
from kb_bringup.node_run import ComposedRun, Run, RunFailed, Squatted
from kb_bringup.processes import stop_signals
from kb_bringup.run_setup import bag_path, ros_environment
from kb_common.spec import ConfigError
from kb_common.topics import PARAMETERS_KEY, RUN_KEY
from kb_suite import engine
from kb_suite.scenario import CONTROLLERS, Plan, make_plan

EXIT_SAFE_STOP = 3
EXIT_FOREIGN = 4
EXIT_LATE = 5


def parse_args(argv):
    p = argparse.ArgumentParser(prog="kb_run", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="paper", help="parameter file, or its name in config/ (default: paper)")
    p.add_argument("--controller", choices=CONTROLLERS,
                   help="fixed / adaptive: the paper's laws kb_fixed (L = 0) / kb_adaptive (eq. 10-17), with the "
                        "scenario's gains; or a law by its name (default: the scenario's law, kb_identified in paper)")
    p.add_argument("--duration", type=float, help="simulated seconds (default: the scenario's)")
    p.add_argument("--rate", type=float, help="control rate, Hz (default: the scenario's)")
    p.add_argument("--seed", type=int, help="sensor noise seed (default: the scenario's)")
    p.add_argument("--bag", type=Path, help="bag directory to write (default: bags/<scenario>_<controller>_<time>)")
    p.add_argument("--overwrite", action="store_true", help="replace the bag directory if it exists")
    p.add_argument("--engine", choices=("nodes", "composed", "inprocess"), default="nodes",
                   help="nodes: every node its own process over DDS (default); composed: the same nodes in "
                        "this process, spun with the recorder in one wait set; inprocess: the same core modules "
                        "in this process, no transport, the same topics in the bag")
    p.add_argument("--realtime", action="store_true",
                   help="pace the plant by the wall clock instead of lock-step; reports late commands")
    p.add_argument("--late-limit", type=float, default=0.05, metavar="SHARE",
                   help="--realtime: the share of late periods (0 to 1) above which the run fails with exit 5 "
                        "(default 0.05)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    args = p.parse_args(argv)
    if not 0.0 <= args.late_limit <= 1.0:  # also refuses nan
        p.error(f"--late-limit {args.late_limit!r}: give a share of the periods, from 0 to 1")
    if args.realtime and args.engine == "inprocess":
        p.error("--realtime needs --engine nodes or composed (the in-process engine has no wall clock to keep)")
    return args


def execute(run: Run) -> int:
    """Start, watch, verify and stop a run (Ctrl-C and SIGTERM stop it cleanly); its exit status."""
    def on_signal(signum):
        run.stop_signal = signum

    code = 0
    with stop_signals(on_signal):
        try:
            run.start()
            run.watch()
            if run.stop_signal is None:
                run.verify()
                code = _stop_verdict(run)
                if not code and run.late_share > run.late_limit:
                    print(f"kb_run: error: the loop did not keep the wall clock's pace: {run.late_share:.1%} of the "
                          f"periods were late, more than --late-limit {run.late_limit:g}", file=sys.stderr)
                    code = EXIT_LATE
        except Squatted as err:
            print(f"kb_run: error: {err}", file=sys.stderr, flush=True)
            code = EXIT_FOREIGN
        except (RunFailed, BagError) as err:  # BagError: the recorder could not open the bag (or its writer start)
            print(f"kb_run: error: {err}", file=sys.stderr, flush=True)
            code = 1
        except (ConfigError, FileNotFoundError) as err:  # ConfigError: a composed node refused its parameters
            print(f"kb_run: error: {err}", file=sys.stderr, flush=True)
            code = 2
        finally:
            run.stop()
    if run.bag_error is not None:
        print(f"kb_run: error: {run.bag_error}", file=sys.stderr, flush=True)
        code = code or 1
    if run.safety.foreign:  # whatever else ended the run (a forged input can stall the lock-step loop)
        print(f"kb_run: error: foreign publisher(s) on the suite's topics: {'; '.join(run.safety.foreign)}",
              file=sys.stderr, flush=True)
        code = EXIT_FOREIGN
    if run.stop_signal is not None:
        code = 128 + run.stop_signal
        print(f"kb_run: stopped by signal {run.stop_signal}; bag {run.bag} closed", file=sys.stderr)
    return code


def _stop_verdict(run: Run) -> int:
    """EXIT_SAFE_STOP, saying why, when the controller's safe stop or the robot's guard ended the run."""
    code = 0
    if run.safe_stop is not None:
        print(f"kb_run: error: the run ended in the controller's safe stop: {run.safe_stop}", file=sys.stderr)
        code = EXIT_SAFE_STOP
    if run.safety.guard_stop is not None:
        print(f"kb_run: error: the robot's guard stopped the robot: {run.safety.guard_stop}", file=sys.stderr)
        code = EXIT_SAFE_STOP
    return code


def _run_inprocess(plan: Plan, bag: Path, custom_data: dict, until) -> engine.Trace:
    loop = engine.Loop(plan.values)
    writer = engine_bag.BagWriter(str(bag), plan.values, custom_data, loop)
    try:
        trace = engine.run(plan.values, plan.duration, on_step=writer, until=until, loop=loop)
    finally:
        writer.close()  # what was handed over is in the bag, whatever ended the run
    return trace


def execute_inprocess(plan: Plan, bag: Path) -> int:
    """The in-process engine writing the pipeline's topics, in lock-step (kb_run refuses --realtime
    with it); 3 if the run ended in the safe stop. Ctrl-C or SIGTERM ends the run at the next
    period, the bag closed with every period before it."""
    run_info = {"scenario": str(plan.scenario), "controller": plan.controller, "duration": plan.duration,
                "rate": plan.rate, "seed": plan.values["tissue_sim"]["seed"], "engine": "inprocess"}
    stop = []
    try:
        with stop_signals(stop.append):
            trace = _run_inprocess(plan, bag, {PARAMETERS_KEY: yaml.safe_dump(plan.values, sort_keys=True),
                                               RUN_KEY: yaml.safe_dump(run_info)}, until=lambda: bool(stop))
    except BagError as err:
        print(f"kb_run: error: {err}", file=sys.stderr)
        return 1
    if stop:
        print(f"kb_run: stopped by signal {stop[0]} at t = {trace.t[-1] if trace.t.size else 0.0:.3f} s; "
              f"bag {bag} closed", file=sys.stderr)
        return 128 + stop[0]
    if trace.fault:
        print(f"kb_run: error: {trace.fault}", file=sys.stderr)
        return 1
    if trace.guard_stop:
        print(f"kb_run: error: the robot's guard stopped the robot: {trace.guard_stop}", file=sys.stderr)
    if trace.safe_stop_at is not None:
        print(f"kb_run: error: the run ended in the controller's safe stop at t = {trace.safe_stop_at:.3f} s: "
              f"{trace.safe_stop_reason}", file=sys.stderr)
    return EXIT_SAFE_STOP if trace.guard_stop or trace.safe_stop_at is not None else 0


def main(argv=None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        plan = make_plan(args.scenario, args.controller, args.duration, args.rate, args.seed,
                         True if args.realtime else None)
        bag = bag_path(args, plan)
        env = ros_environment()
    except (ConfigError, FileNotFoundError) as err:
        print(f"kb_run: error: {err}", file=sys.stderr)
        return 2
    print(f"kb_run: {plan.scenario.name}, {plan.controller} controller, {plan.duration:g} s at {plan.rate:g} Hz, "
          f"{args.engine} engine, ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, bag {bag}", flush=True)
    t0 = time.monotonic()
    if args.engine == "inprocess":
        code = execute_inprocess(plan, bag)
    else:
        run_class = ComposedRun if args.engine == "composed" else Run
        code = execute(run_class(plan, bag, env, args.quiet, late_limit=args.late_limit))
    wall = time.monotonic() - t0
    rtf = f" (real-time factor {plan.duration / wall:.2f})" if code == 0 else ""  # a finished run's only
    print(f"kb_run: {'done' if code == 0 else 'ended'} in {wall:.1f} s wall{rtf}; bag: {bag}", flush=True)
    return code


if __name__ == "__main__":
    sys.exit(main())
