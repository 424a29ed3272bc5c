"""kb_run: run the suite's nodes (processes, or composed here), record the run into a bag, stop cleanly.

    kb_run [--scenario paper] [--controller fixed|adaptive] [--duration S] [--rate HZ]
           [--seed N] [--bag PATH] [--overwrite] [--realtime] [--engine nodes|composed|inprocess]

Exit status: 0 run complete and every loop topic recorded once per period; 1 a node failed or
the loop stalled (the message names the node); 2 bad configuration (nothing started); 3 the
controller latched its safe stop (the run goes on to its end, retracting and holding); 5
--realtime: more than --late-limit of the periods were late (the loop did not keep the wall
clock's pace); 130/143 stopped by Ctrl-C/SIGTERM (the bag is closed and readable either way).
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import threading
import time
import uuid
from datetime import datetime
from pathlib import Path

import rclpy
import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from kb_common import lean
from kb_common.qos import LOOP_DEPTH
from kb_common.spec import ConfigError
from kb_common.lockstep import FIRST_PERIOD_TIMEOUT, ReadyNodes
from kb_common.stamps import NS, period_ns
from kb_common.topics import CLOCK, SUBSCRIBES
from kb_bringup import composed, engine
from kb_bringup.bag_dir import refuse_non_bag
from kb_bringup.bag_process import BagError
from kb_bringup.lifecycle_client import LifecycleClient
from kb_bringup.param_client import ParamClient, ParamError
from kb_bringup.processes import NodeProcess, executable, stop_signals
from kb_bringup.recorder import Recorder
from kb_bringup.scenario import CONFIG_DIR, Plan, make_plan
from kb_bringup.suite import BY_NAME, CONTROLLER, NODES, loop_topics, publisher_of, recorded_topics

BAGS_DIR = CONFIG_DIR.parent / "bags"
STARTUP_TIMEOUT = 60.0  # s wall for every node to come up, and then for the loop's first period
EXIT_SAFE_STOP = 3
EXIT_LATE = 5
RECORD_WINDOW = 200  # periods the recorder may fall behind before the plant waits for it (< LOOP_DEPTH)
REALTIME_SETTLE = 3.0  # s wall the nodes may take to catch up once the real-time plant is done
CATCH_UP_S = 5.0  # s wall the recorder may take at a stop to receive what was published (Run._catch_up)
QUIET_S = 0.2  # s wall without a new message: the composed recorder has taken what was published


class RunFailed(Exception):
    """The run could not complete; the message names the node and the reason."""


def parse_args(argv):
    p = argparse.ArgumentParser(prog="kb_run", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", default="paper", help="parameter file, or its name in config/ (default: paper)")
    p.add_argument("--controller", choices=("fixed", "adaptive"), default="adaptive",
                   help="fixed: L1 = L2 = L3 = 0 (default: adaptive, the scenario's gains)")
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


def ros_environment() -> dict:
    """The environment of the run: the caller's ROS_DOMAIN_ID, or one of our own; localhost only."""
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(10 + os.getpid() % 90))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
    return env


def bag_path(args, plan: Plan) -> Path:
    if args.bag is None:
        stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
        path = BAGS_DIR / f"{plan.scenario.stem}_{plan.controller}_{stamp}"
    else:
        path = args.bag
    if path.exists() or path.is_symlink():
        if not args.overwrite:
            raise ConfigError(f"bag {path} exists (use --overwrite or another --bag)")
        refuse_non_bag(path)
        shutil.rmtree(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:  # e.g. a file where the bag's parent directory should be
        raise ConfigError(f"cannot make the bag's directory {path.parent}: {err.strerror}") from None
    return path


def write_overrides(plan: Plan, path: Path, run_id: str) -> Path:
    """The runner's own settings as a parameter file read after the scenario's: every node's run_id,
    and the plant's start and flow control (kb_common.lockstep).

    (A node's own section in a file wins over `-p`, which rcl applies to every node as `/**`.)
    """
    sections = {n.name: {"ros__parameters": {**plan.overrides.get(n.name, {}), "run_id": run_id}} for n in NODES}
    sections["d2m2_plant"]["ros__parameters"].update(
        wait_for_nodes=",".join([n.name for n in NODES[1:]] + ["kb_recorder"]),
        record_window=0 if plan.realtime else RECORD_WINDOW)
    path.write_text(yaml.safe_dump(sections, sort_keys=True), encoding="utf-8")
    return path


def node_argv(name: str, plan: Plan, overrides: Path) -> list[str]:
    return [executable(name), "--ros-args", "--params-file", str(plan.scenario), "--params-file", str(overrides)]


class Run:
    """One run: the nodes (processes, or composed here), the recorder in this process, the watch loop,
    the clean stop."""

    def __init__(self, plan: Plan, bag: Path, env: dict, quiet: bool, timing: bool = False, composed: bool = False,
                 late_limit: float = 1.0):
        self.plan, self.bag, self.env, self.quiet, self.timing = plan, bag, env, quiet, timing
        self.late_limit, self.late_share = late_limit, 0.0  # --realtime: the share of late periods allowed, seen
        self.composed = composed  # every node in this process, spun with the recorder in one wait set
        self.logs = Path(str(bag) + ".logs")
        self.procs: list[NodeProcess] = []
        self.recorder = None
        self.bag_error = None  # why the bag writer process failed (composed), found at the stop
        self.stop_signal = None
        self._spin_thread = None
        self._spun = []  # the nodes of this process's spin thread: the recorder (and, composed, the suite's)
        self._spin_error = None
        self._stop_spin = threading.Event()
        self._plant_done = None
        self.run_id = f"{os.getpid()}-{uuid.uuid4().hex[:12]}"  # nodes of another run never count (lockstep)
        n_periods = round(plan.duration * plan.rate)
        self.expected = n_periods
        self.final_ns = (n_periods - 1) * period_ns(plan.rate)

    def start(self):
        self.logs.mkdir(parents=True, exist_ok=True)
        overrides = write_overrides(self.plan, self.logs / "run_overrides.yaml", self.run_id)
        args = None
        if self.composed:  # the nodes' parameter files; their log lines to their file in BAG/logs, not the console
            args = node_argv("kb_run", self.plan, overrides) + ["--disable-stdout-logs"]
            os.environ["ROS_LOG_DIR"] = str(self.logs)
        for node in () if self.composed else NODES:
            proc = NodeProcess(node.name, node_argv(node.executable, self.plan, overrides),
                               self.logs / f"{node.name}.log", self.env)
            self.procs.append(proc)
            self._say(f"started {node.name} (pid {proc.pid})")
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        self.helper = rclpy.create_node("kb_run")
        if self.composed:
            self._spun.extend(composed.node_class(n.node_class)() for n in NODES)
            self._say(f"started {', '.join(n.name for n in NODES)} in this process (pid {os.getpid()})")
            self._start_spin()
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.helper)
        params = self._fetch_parameters(ParamClient(self.helper, self.executor))
        self._activate_managed_nodes(LifecycleClient(self.helper, self.executor))
        run_info = {"scenario": str(self.plan.scenario), "controller": self.plan.controller,
                    "engine": "composed" if self.composed else "nodes",
                    "duration": self.plan.duration, "rate": self.plan.rate,
                    "seed": self.plan.values["tissue_sim"]["seed"], "domain_id": int(self.env["ROS_DOMAIN_ID"])}
        self.recorder = Recorder(str(self.bag), recorded_topics(), {
            "kb.parameters": yaml.safe_dump(params, sort_keys=True), "kb.run": yaml.safe_dump(run_info)},
            self.expected, period_ns(self.plan.rate), self.timing, writer_process=self.composed, run_id=self.run_id)
        self.ready = ReadyNodes(self.recorder, self.run_id, [n.name for n in NODES[1:]])
        self.safe_stop = None
        self.plant_status = {}
        self.recorder.watch("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", self._on_diagnostics)
        self._spun.append(self.recorder)  # joins the composed nodes' wait set, or is spun alone
        if self._spin_thread is None:
            self._start_spin()

    def _start_spin(self):
        def spin():
            try:
                lean.spin(self._spun, self._stop_spin.is_set)
            except Exception as err:  # noqa: BLE001 - a node's callback raised: the run ends naming it
                self._spin_error = err
        self._spin_thread = threading.Thread(target=spin, daemon=True)
        self._spin_thread.start()

    def _drain_recorder(self):
        """A composed node's callback raised and ended the spin; the nodes, and their publishers'
        history, are still in this process. The recorder spins alone (in this thread, the spin
        thread has ended) until each of its subscriptions is matched and QUIET_S passes without a
        message (CATCH_UP_S at most): the bag then holds what was published up to the fault (in CI
        a fault 0.3 s in came before the recorder had received anything: an empty bag)."""
        r, deadline, seen = self.recorder, time.monotonic() + CATCH_UP_S, [-1, time.monotonic()]

        def done() -> bool:
            now, count = time.monotonic(), sum(r.counts.values())
            if count != seen[0]:
                seen[:] = [count, now]
            matched = all(sub.get_publisher_count() > 0 for sub in r.subscriptions)
            return now > deadline or (matched and now - seen[1] > QUIET_S)
        try:
            lean.spin([r], done)
        except BagError as err:  # the writer process died meanwhile: said at the end, with the node's error
            self.bag_error = str(err)
        except Exception as err:  # noqa: BLE001 - the node's error stays the run's; this one is said too
            print(f"kb_run: warning: the recorder failed while taking the last messages: {err}", file=sys.stderr)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name == "d2m2_plant":
                self.plant_status = {kv.key: kv.value for kv in status.values}
            if status.name == CONTROLLER and status.level == status.ERROR and self.safe_stop is None:
                self.safe_stop = status.message
                self._say(f"{CONTROLLER}: {status.message}")

    def _say(self, text: str):
        if not self.quiet:
            print(f"kb_run: {text}", flush=True)

    def _fetch_parameters(self, client: ParamClient) -> dict:
        deadline = time.monotonic() + STARTUP_TIMEOUT
        params = {}
        for name in (n.name for n in NODES):
            while name not in params:
                self._check_processes()
                if time.monotonic() > deadline:
                    raise RunFailed(f"node {name} did not come up within {STARTUP_TIMEOUT:g} s")
                try:
                    params[name] = client.dump(name)
                except ParamError:
                    time.sleep(0.2)
        return params

    def _activate_managed_nodes(self, client: LifecycleClient):
        for node in NODES:
            if "autostart" in self.plan.values[node.name]:
                for transition in ("configure", "activate"):
                    try:
                        client.change(node.name, transition)
                    except ParamError as err:
                        raise RunFailed(str(err)) from None
                self._say(f"{node.name}: {client.state(node.name)}")

    def _not_started(self) -> str:
        """Why the loop has not started: who has not announced itself ready (kb_common.lockstep)."""
        missing = self.ready.missing()
        unmatched = self.recorder.unmatched()
        parts = [f"not ready: {', '.join(missing)} (a node is ready once it is active and each of its inputs "
                 "is matched with a publisher)"] if missing else []
        if unmatched:
            parts.append(f"kb_recorder has no publisher of {', '.join(unmatched)} "
                         f"(nodes {', '.join(sorted({publisher_of(t) for t in unmatched}))})")
        return (f"the loop did not start within {STARTUP_TIMEOUT:g} s: " + "; ".join(parts or ["the plant did not "
                "publish the first period"]))

    def _check_processes(self):
        err = self._spin_error
        if err is not None:
            raise RunFailed(f"node {getattr(err, 'node_name', 'kb_recorder')} failed: {err}")
        for proc in self.procs:
            code = proc.exit_code()
            if code is not None:
                error = proc.last_error()
                if "the loop stopped" in error and self.recorder is not None:  # the plant's watchdog: who stalled
                    error += f" ({self._diagnose_stall()})"
                raise RunFailed(f"node {proc.name} (pid {proc.pid}) exited with status {code}: {error}")

    def watch(self):
        """Until every loop topic holds the final period, a node fails, or a signal comes."""
        t_wall0, last_progress, last_ns, last_print = time.monotonic(), time.monotonic(), -1, 0.0
        # before the plant's own timeouts, so that the error names the node that stopped answering
        timeout = self.plan.values["d2m2_plant"]["command_timeout"]
        while self.stop_signal is None:
            time.sleep(0.05)
            self._check_processes()
            if self._complete():
                return
            started = self.recorder.counts[CLOCK] > 0
            if not started and time.monotonic() - t_wall0 > STARTUP_TIMEOUT:
                raise RunFailed(self._not_started())
            now_ns = self.recorder.latest_ns
            if now_ns != last_ns:
                last_ns, last_progress = now_ns, time.monotonic()
            stall = 0.8 * (timeout if now_ns > 0 else max(timeout, FIRST_PERIOD_TIMEOUT))
            if started and time.monotonic() - last_progress > stall:
                raise RunFailed(self._diagnose_stall())
            if time.monotonic() - last_print > 5.0:
                last_print = time.monotonic()
                sim = now_ns / NS if now_ns > 0 else 0.0
                self._say(f"t = {sim:7.3f} / {self.plan.duration:g} s sim, "
                          f"real-time factor {sim / (time.monotonic() - t_wall0):.2f}")

    def _complete(self) -> bool:
        r = self.recorder
        if self.plan.realtime:  # periods may be skipped downstream: done once the plant is, and the rest
            if r.covered["/clock"] < self.expected:  # settled (or REALTIME_SETTLE s later)
                return False
            self._plant_done = self._plant_done or time.monotonic()
            settled = all(r.last_ns.get(t) == self.final_ns for t, _ in loop_topics() if t in r.covered)
            return settled or time.monotonic() - self._plant_done > REALTIME_SETTLE
        return all(r.covered.get(t, r.counts[t]) >= self.expected for t, _ in loop_topics())

    def lost(self) -> dict:
        """Messages the recorder lost, by topic: periods missing below a stamped topic's newest one,
        or (a headerless topic) fewer than the same node's stamped topic: DDS dropped them (a reader
        more than LOOP_DEPTH messages behind) or had not delivered them yet (an overloaded machine)."""
        r, step, lost = self.recorder, period_ns(self.plan.rate), {}
        for topic, _ in loop_topics():
            if topic in r.covered:
                missing = (r.last_ns[topic] // step + 1 - r.covered[topic]) if topic in r.last_ns else 0
            else:
                sibling = next(t for t, _ in BY_NAME[publisher_of(topic)].topics if t in r.covered)
                missing = r.covered[sibling] - r.counts[topic]
            if missing > 0:
                lost[topic] = missing
        return lost

    def _diagnose_stall(self) -> str:
        lost = self.lost()
        if lost:
            return (f"the recorder lost {', '.join(f'{n} message(s) of {t}' for t, n in lost.items())}, and the "
                    "loop stalled: DDS did not deliver them (it drops what a reader falls more than "
                    f"{LOOP_DEPTH} messages behind on, and delivers late on an overloaded machine); the bag is "
                    "incomplete")
        r, step = self.recorder, period_ns(self.plan.rate)
        last = {t: r.last_ns.get(t, -1) for t, _ in loop_topics() if t in r.covered}
        newest = max(last.values())
        behind = [t for t in last if last[t] < newest]
        topic, at = (behind[0], newest) if behind else (CLOCK, newest + step)  # all there: the plant's turn
        node = publisher_of(topic)
        wanted = at - step if node == "d2m2_plant" else at  # the plant steps on the previous period's inputs
        missing = [t for t in SUBSCRIBES[node] if last.get(t, -1) < wanted]
        inputs = (f"it waits for {', '.join(missing)}" if missing else
                  f"its inputs for that period ({', '.join(SUBSCRIBES[node])}) were all published")
        return f"the loop stalled at t = {at / NS:.3f} s: node {node} published no {topic} for that period; {inputs}"

    def stop(self):
        """End every node by PID, close the bag; safe to call more than once."""
        if self.recorder is not None and not self.plan.realtime and self.procs:
            self._catch_up()
        for proc in self.procs:
            proc.stop()
        self._stop_spin.set()
        if self._spin_thread is not None:
            self._spin_thread.join(timeout=5.0)
        failed_node = self._spin_error is not None and getattr(self._spin_error, "node_name", "") != "kb_recorder"
        if self.composed and self.recorder is not None and failed_node:
            self._drain_recorder()
        if self.recorder is not None:
            try:
                self.recorder.close()
            except BagError as err:  # composed: the writer process failed; what it wrote is closed
                self.bag_error = str(err)
            shutil.move(str(self.logs), str(self.bag / "logs"))
        elif self.logs.exists():  # the run ended before its bag opened (a node failed at start)
            print(f"kb_run: no bag was written; the nodes' logs are in {self.logs}", file=sys.stderr, flush=True)
        if rclpy.ok():
            rclpy.shutdown()

    def lagging(self) -> list:
        """Stamped loop topics the recorder holds to an older period than the newest (by more than
        the one period in progress)."""
        last, step = self.recorder.last_ns, period_ns(self.plan.rate)
        stamped = [t for t, _ in loop_topics() if t in self.recorder.covered]
        newest = max((last.get(t, -1) for t in stamped), default=-1)
        return [t for t in stamped if last.get(t, -1) < newest - step]

    def _catch_up(self):
        """Before the nodes stop (a signal, a failure): let the recorder receive what they have
        published. Reliable DDS on a starved machine delivers a topic seconds late after a gap
        (found in CI: a topic hundreds of periods short of the rest), and ending its publisher
        first would lose it. A topic still short after CATCH_UP_S is named."""
        deadline = time.monotonic() + CATCH_UP_S
        while self.lagging() and time.monotonic() < deadline:
            time.sleep(0.05)
        short = self.lagging()
        if short:
            ends = ", ".join(f"{t} (t = {self.recorder.last_ns.get(t, -1) / NS:.3f} s)" for t in short)
            self._say(f"warning: the bag ends early on {ends}: the recorder had not received their last "
                      f"periods within {CATCH_UP_S:g} s")

    def _realtime_verdict(self, gaps: dict):
        """The share of late periods, always printed (also with --quiet); kept in late_share."""
        status = self.plant_status
        late = status.get("late periods")
        print(f"kb_run: real time: {late if late is not None else 'unknown (no plant diagnostics)'} of "
              f"{self.expected} periods were late (no command yet, or the tick behind the wall clock), worst "
              f"lateness {status.get('worst lateness (s)', '?')} s"
              + (f"; periods recorded per topic: {gaps}" if gaps else ""), flush=True)
        self.late_share = int(late) / self.expected if late is not None else 1.0

    def verify(self):
        """Lock-step check: every period on every loop topic; extra messages (another publisher
        on a suite topic) are reported, not hidden."""
        r = self.recorder
        gaps = {t: r.covered[t] for t, _ in loop_topics() if t in r.covered and r.covered[t] != self.expected}
        if self.plan.realtime:
            self._realtime_verdict(gaps)
        elif gaps:
            raise RunFailed(f"lock-step broken: expected {self.expected} periods per topic, recorded {gaps}")
        extra = {t: r.counts[t] - self.expected for t, _ in loop_topics() if r.counts[t] > self.expected}
        if extra:
            self._say(f"warning: messages beyond one per period (another publisher?): {extra}")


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
                if run.safe_stop is not None:
                    print(f"kb_run: error: the run ended in the controller's safe stop: {run.safe_stop}",
                          file=sys.stderr)
                    code = EXIT_SAFE_STOP
                elif run.late_share > run.late_limit:
                    print(f"kb_run: error: the loop did not keep the wall clock's pace: {run.late_share:.1%} of the "
                          f"periods were late, more than --late-limit {run.late_limit:g}", file=sys.stderr)
                    code = EXIT_LATE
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
    if run.stop_signal is not None:
        code = 128 + run.stop_signal
        print(f"kb_run: stopped by signal {run.stop_signal}; bag {run.bag} closed", file=sys.stderr)
    return code


def _run_inprocess(plan: Plan, bag: Path, custom_data: dict, until) -> engine.Trace:
    loop = engine.Loop(plan.values)
    writer = engine.BagWriter(str(bag), plan.values, custom_data, loop)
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
            trace = _run_inprocess(plan, bag, {"kb.parameters": yaml.safe_dump(plan.values, sort_keys=True),
                                               "kb.run": yaml.safe_dump(run_info)}, until=lambda: bool(stop))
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
    if trace.safe_stop_at is not None:
        print(f"kb_run: error: the run ended in the controller's safe stop at t = {trace.safe_stop_at:.3f} s: "
              f"{trace.safe_stop_reason}", file=sys.stderr)
        return EXIT_SAFE_STOP
    return 0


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
        code = execute(Run(plan, bag, env, args.quiet, composed=args.engine == "composed", late_limit=args.late_limit))
    wall = time.monotonic() - t0
    rtf = f" (real-time factor {plan.duration / wall:.2f})" if code == 0 else ""  # a finished run's only
    print(f"kb_run: {'done' if code == 0 else 'ended'} in {wall:.1f} s wall{rtf}; bag: {bag}", flush=True)
    return code


if __name__ == "__main__":
    sys.exit(main())
