"""A run of the node pipeline: the five nodes as processes (Run) or built in this process
(ComposedRun), the recorder in this process, the watch loop, the checks, the clean stop."""
from __future__ import annotations

import os
import secrets
import shutil
import sys
import threading
import time
import uuid
from pathlib import Path

import rclpy
import yaml
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from kb_bringup import composed, run_watch
from kb_bringup.bag_dir import PIDS_FILE
from kb_bringup.bag_process import BagError
from kb_bringup.processes import NodeProcess
from kb_bringup.recorder import Recorder
from kb_bringup.run_safety import RunSafety
from kb_bringup.run_setup import node_argv, security_args, write_overrides
from kb_suite.scenario import Plan
from kb_suite.suite import NODES, loop_topics, recorded_topics
from kb_common import graph_watch, lean, realtime
from kb_common.node_main import RCLError
from kb_common.lockstep import FIRST_PERIOD_TIMEOUT, SECRET_ENV, ReadyNodes
from kb_common.publishers import SUITE_PIDS_ENV, suite_pids
from kb_common.stamps import NS, period_ns
from kb_common.topics import (CLOCK, CONTROL_PUBLISHERS, CONTROLLER, DIAGNOSTICS, PARAMETERS_KEY, RECORDER,
                              RUN_KEY)
from kb_ros2cli.api.lifecycle_client import LifecycleClient
from kb_ros2cli.api.param_client import ParamClient, ParamError

STARTUP_TIMEOUT = 60.0  # s wall for every node to come up, and then for the loop's first period
REALTIME_SETTLE = 3.0  # s wall the nodes may take to catch up once the real-time plant is done


class RunFailed(Exception):
    """The run could not complete; the message names the node and the reason."""


class Squatted(RunFailed):
    """Another participant holds a suite node name, topic or service (kb_run's exit 4)."""


class Run:
    """The five nodes as processes of their own over DDS; the recorder in this process's spin thread."""

    engine = "nodes"

    def __init__(self, plan: Plan, bag: Path, env: dict, quiet: bool, timing: bool = False, late_limit: float = 1.0):
        self.plan, self.bag, self.env, self.quiet, self.timing = plan, bag, env, quiet, timing
        self.late_limit, self.late_share = late_limit, 0.0  # --realtime: the share of late periods allowed, seen
        self.logs = Path(str(bag) + ".logs")
        self.procs: list[NodeProcess] = []
        self.recorder = None
        self.bag_error = None  # why the bag writer process failed (composed), found at the stop
        self.stop_signal = None
        self.safe_stop, self.plant_status = None, {}
        self.safety = RunSafety(self._say)  # foreign publishers, the robot guard's stop
        self._spin_thread = None
        self._spun = []  # the nodes of this process's spin thread: the recorder (and, composed, the suite's)
        self._spin_error = None
        self._stop_spin = threading.Event()
        self._plant_done = None
        self.run_id = f"{os.getpid()}-{uuid.uuid4().hex[:12]}"  # nodes of another run never count (lockstep)
        # the lock-step protocol's key (kb_common.lockstep) and the list of the run's processes
        # (kb_common.publishers), in the environment of the nodes, never a parameter; set in this
        # process's too (the composed engine's nodes) until stop() puts back what was there
        self.pids_file = self.logs / PIDS_FILE
        self._outer_env = {k: os.environ.get(k) for k in (SECRET_ENV, SUITE_PIDS_ENV, "ROS_LOG_DIR")}
        os.environ.update({SECRET_ENV: secrets.token_hex(16), SUITE_PIDS_ENV: str(self.pids_file)})
        self.env = dict(env, **{k: os.environ[k] for k in (SECRET_ENV, SUITE_PIDS_ENV)})
        self.managed = [n.name for n in NODES if "autostart" in plan.values[n.name]]
        self.names = [n.name for n in NODES] + [RECORDER]
        self.step = period_ns(plan.rate)
        self.expected = round(plan.duration * plan.rate)
        self.final_ns = (self.expected - 1) * self.step

    def _rclpy_args(self, overrides: Path) -> list[str]:
        """The arguments of this process's rclpy context."""
        return ["kb_run", "--ros-args", *security_args("kb_run")]

    def _start_nodes(self, overrides: Path):
        for node in NODES:
            proc = NodeProcess(node.name, node_argv(node.executable, self.plan, overrides),
                               self.logs / f"{node.name}.log", self.env)
            self.procs.append(proc)
            self._say(f"started {node.name} (pid {proc.pid})")
        self._write_pids()

    def _write_pids(self):
        """The run's processes, for the watch of unnamed publishers (kb_common.publishers)."""
        fd = os.open(self.pids_file, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w", encoding="ascii") as f:
            f.write(" ".join(str(p) for p in [os.getpid()] + [proc.pid for proc in self.procs]))

    def _refuse_squatters(self, pids=None):
        """Nothing else may hold a suite name, topic or service: before any node starts (pids None),
        and again before the loop can start, once the run's nodes are up (`pids`: their processes;
        a participant discovered late, on a loaded machine, is found then)."""
        topics = [t for t, _ in loop_topics()] + list(CONTROL_PUBLISHERS)
        names = self.names if pids is None else [n.name for n in NODES]  # the recorder is not up yet
        found = graph_watch.squatters(self.helper, names + ["kb_run"], topics,
                                      graph_watch.suite_services(names, self.managed),
                                      graph_watch.DISCOVERY_S if pids is None else 0.0, pids)
        if found:
            raise Squatted(f"refusing to start{'' if pids is None else ' the loop'}: ROS_DOMAIN_ID "
                           f"{self.env['ROS_DOMAIN_ID']} already has {'; '.join(found)} (another participant on "
                           "the suite's names; end it or use another ROS_DOMAIN_ID)")

    def _nodes_up(self):
        """Once this process's rclpy context is up (ComposedRun builds its nodes here)."""

    def start(self):
        self.logs.mkdir(parents=True, exist_ok=True)
        overrides = write_overrides(self.plan, self.logs / "run_overrides.yaml", self.run_id)
        try:
            rclpy.init(args=self._rclpy_args(overrides), signal_handler_options=SignalHandlerOptions.NO)
            self.helper = rclpy.create_node("kb_run")
        except RCLError as err:  # e.g. DDS security asked for, and its enclave or libraries missing
            raise RunFailed(f"cannot start ROS in kb_run: {' '.join(str(err).split())}") from None
        self._refuse_squatters()
        self._start_nodes(overrides)
        self._nodes_up()
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.helper)
        params = self._fetch_parameters(ParamClient(self.helper, self.executor))
        self._refuse_squatters(suite_pids())
        self._activate_managed_nodes(LifecycleClient(self.helper, self.executor))
        run_info = {"scenario": str(self.plan.scenario), "controller": self.plan.controller, "engine": self.engine,
                    "duration": self.plan.duration, "rate": self.plan.rate,
                    "seed": self.plan.values["tissue_sim"]["seed"], "domain_id": int(self.env["ROS_DOMAIN_ID"])}
        self.recorder = Recorder(str(self.bag), recorded_topics(), {
            PARAMETERS_KEY: yaml.safe_dump(params, sort_keys=True), RUN_KEY: yaml.safe_dump(run_info)},
            self.expected, self.step, self.timing, writer_process=self.engine == "composed", run_id=self.run_id)
        self.ready = ReadyNodes(self.recorder, self.run_id, [n.name for n in NODES[1:]])
        self.recorder.watch(DIAGNOSTICS, "diagnostic_msgs/msg/DiagnosticArray", self._on_diagnostics)
        self.safety.watch(self.recorder, self.names + ["kb_run"],
                          graph_watch.suite_services(self.names + ["kb_run"], self.managed))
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

    def _on_diagnostics(self, msg):
        for status in msg.status:
            self.safety.on_status(status)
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

    def _check_processes(self):
        err = self._spin_error
        if isinstance(err, BagError):  # the recorder's bag (e.g. a full disk): its message says all
            raise RunFailed(str(err))
        if err is not None:
            raise RunFailed(f"node {getattr(err, 'node_name', 'kb_recorder')} failed: {err}")
        for proc in self.procs:
            code = proc.exit_code()
            if code is not None:
                error = proc.last_error()
                if "the loop stopped" in error and self.recorder is not None:  # the plant's watchdog: who stalled
                    error += f" ({run_watch.stall_message(self.recorder, self.step)})"
                raise RunFailed(f"node {proc.name} (pid {proc.pid}) exited with status {code}: {error}")

    def watch(self):
        """Until every loop topic holds the final period, a node fails, or a signal comes."""
        t_wall0, last_progress, last_count, last_print = time.monotonic(), time.monotonic(), -1, 0.0
        # before the plant's own timeouts, so that the error names the node that stopped answering
        timeout = self.plan.values["d2m2_plant"]["command_timeout"]
        while self.stop_signal is None:
            time.sleep(graph_watch.ROUND_S)
            self._check_processes()
            self.safety.names.tick()  # here, not in the spin thread: its timers come late in a busy loop
            self._check_squatters()
            if self._complete():
                return
            started = self.recorder.covered[CLOCK] > 0  # a period of /clock: a malformed one is no start
            if not started and time.monotonic() - t_wall0 > STARTUP_TIMEOUT:
                raise RunFailed(run_watch.not_started(self.recorder, self.ready, STARTUP_TIMEOUT))
            now_ns = self.recorder.latest_ns
            recorded = sum(self.recorder.covered.values())
            if recorded != last_count:
                last_count, last_progress = recorded, time.monotonic()
            stall = 0.8 * (timeout if now_ns > 0 else max(timeout, FIRST_PERIOD_TIMEOUT))  # t = 0: the plant's 30 s
            if started and time.monotonic() - last_progress > stall:
                raise RunFailed(run_watch.stall_message(self.recorder, self.step))
            if time.monotonic() - last_print > 5.0:
                last_print = time.monotonic()
                sim = now_ns / NS if now_ns > 0 else 0.0
                self._say(f"t = {sim:7.3f} / {self.plan.duration:g} s sim, "
                          f"real-time factor {sim / (time.monotonic() - t_wall0):.2f}")

    def _check_squatters(self):
        if self.safety.squatters:
            raise Squatted(f"another participant took the suite's names during the run: "
                           f"{'; '.join(self.safety.squatters)}; the run ends")

    def _complete(self) -> bool:
        r = self.recorder
        if self.plan.realtime:  # periods may be skipped downstream: done once the plant is, and the rest
            if r.covered[CLOCK] < self.expected:  # settled (or REALTIME_SETTLE s later)
                return False
            self._plant_done = self._plant_done or time.monotonic()
            settled = all(r.last_ns.get(t) == self.final_ns for t, _ in loop_topics() if t in r.covered) and \
                "command latency p50 (ms)" in self.plant_status  # the plant's last /diagnostics: its statistics
            return settled or time.monotonic() - self._plant_done > REALTIME_SETTLE
        return all(r.covered.get(t, r.counts[t]) >= self.expected for t, _ in loop_topics())

    def _stop_nodes(self):
        if self.recorder is not None and not self.plan.realtime and self._spin_error is None:
            run_watch.catch_up(self.recorder, self.step, self._say)
        for proc in self.procs:
            proc.stop()
        self._stop_spin.set()
        if self._spin_thread is not None:
            self._spin_thread.join(timeout=5.0)

    def stop(self):
        """End every node by PID, close the bag; safe to call more than once."""
        self._stop_nodes()
        if self.recorder is not None:
            try:
                self.recorder.close()
            except BagError as err:  # composed: the writer process failed; what it wrote is closed
                self.bag_error = str(err)
            shutil.move(str(self.logs), str(self.bag / "logs"))
        elif self.logs.exists():  # the run ended before its bag opened (a node failed at start)
            print(f"kb_run: no bag was written; the nodes' logs are in {self.logs}", file=sys.stderr, flush=True)
        nodes, self._spun = self._spun + [self.__dict__.pop("helper", None)], []
        for node in filter(None, nodes):  # gone from the graph at once: a next run in this process (kb_demo)
            machine = getattr(node, "_state_machine", None)  # finds none of them; a lifecycle node's state
            if machine is not None:  # machine holds its node's handle (rclpy keeps the node alive for it)
                machine.destroy_when_not_in_use()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
        self._restore_env()

    def _restore_env(self):
        """This process's environment as before the run: a next run or node started from this
        process (kb_demo, a test) never inherits this run's secret, process list and log folder."""
        for key, value in self._outer_env.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value

    def _realtime_verdict(self, gaps: dict):
        """The share of late periods, always printed (also with --quiet); kept in late_share."""
        status = self.plant_status
        late = status.get("late periods")
        print(f"kb_run: real time: {late if late is not None else 'unknown (no plant diagnostics)'} of "
              f"{self.expected} periods were late (no command yet, or the tick behind the wall clock), worst "
              f"lateness {status.get('worst lateness (s)', '?')} s"
              + (f"; periods recorded per topic: {gaps}" if gaps else ""), flush=True)
        if "command latency p50 (ms)" in status:
            print("kb_run: real time: command latency (state published to command received) "
                  + ", ".join(f"{q} {status[f'command latency {q} (ms)']} ms" for q in ("p50", "p99", "p99.9", "worst"))
                  + f"; {status['periods without their command']} of {status['periods ticked']} periods ticked "
                  "without their command", flush=True)
        self.late_share = int(late) / self.expected if late is not None else 1.0

    def verify(self):
        """Lock-step check: every period on every loop topic; extra messages (another publisher
        on a suite topic) are reported, not hidden; the suite's names are looked at once more (a
        short run may end between two rounds of the watch)."""
        self.safety.names.tick()
        self._check_squatters()
        r = self.recorder
        gaps = {t: r.covered[t] for t, _ in loop_topics() if t in r.covered and r.covered[t] != self.expected}
        if self.plan.realtime:
            self._realtime_verdict(gaps)
        elif gaps:
            raise RunFailed(f"lock-step broken: expected {self.expected} periods per topic, recorded {gaps}")
        extra = {t: r.counts[t] - self.expected for t, _ in loop_topics() if r.counts[t] > self.expected}
        if extra:
            self._say(f"warning: messages beyond one per period (another publisher?): {extra}")


class ComposedRun(Run):
    """The five nodes built in this process and spun with the recorder in one wait set (DDS
    delivers between them inside one participant); the bag written by a child process."""

    engine = "composed"
    QUIET_S = 0.2  # s wall without a new message: the recorder has taken what was published

    def _rclpy_args(self, overrides: Path) -> list[str]:
        os.environ["ROS_LOG_DIR"] = str(self.logs)  # their log lines to their file in BAG/logs, not the console
        return node_argv("kb_run", self.plan, overrides) + ["--disable-stdout-logs"]

    def _start_nodes(self, overrides: Path):
        self._write_pids()  # this process alone

    def _nodes_up(self):
        self._spun.extend(composed.node_class(n.node_class)() for n in NODES)
        realtime.prepare(self._spun)  # the collector frozen and kept out of the loop, as in a node's process
        self._say(f"started {', '.join(n.name for n in NODES)} in this process (pid {os.getpid()})")
        self._start_spin()

    def _stop_nodes(self):
        self._stop_spin.set()
        if self._spin_thread is not None:
            self._spin_thread.join(timeout=5.0)
        failed_node = self._spin_error is not None and not isinstance(self._spin_error, BagError) and getattr(
            self._spin_error, "node_name", "") != "kb_recorder"
        if self.recorder is not None and failed_node:
            self._drain_recorder()

    def _drain_recorder(self):
        """A composed node's callback raised and ended the spin; the nodes, and their publishers'
        history, are still in this process. The recorder spins alone (in this thread, the spin
        thread has ended) until each of its subscriptions is matched and QUIET_S passes without a
        message (CATCH_UP_S at most): the bag then holds what was published up to the fault (in CI
        a fault 0.3 s in came before the recorder had received anything: an empty bag)."""
        r, deadline, seen = self.recorder, time.monotonic() + run_watch.CATCH_UP_S, [-1, time.monotonic()]

        def done() -> bool:
            now, count = time.monotonic(), sum(r.counts.values())
            if count != seen[0]:
                seen[:] = [count, now]
            return now > deadline or (not r.unmatched() and now - seen[1] > self.QUIET_S)
        try:
            lean.spin([r], done)
        except BagError as err:  # the writer process died meanwhile: said at the end, with the node's error
            self.bag_error = str(err)
        except Exception as err:  # noqa: BLE001 - the node's error stays the run's; this one is said too
            print(f"kb_run: warning: the recorder failed while taking the last messages: {err}", file=sys.stderr)
