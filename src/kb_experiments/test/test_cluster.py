"""kb_sweep --scheduler: a study on a local Dask cluster (a `dask scheduler`, `dask worker`s with
--nthreads 1, each ended by PID) gives the local path's rows; a worker killed during a study has its
block retried, or its runs end `error`; Ctrl-C cancels the tasks; a lost or an unreachable scheduler is one line."""
import contextlib
import csv
import functools
import io
import os
import re
import signal
import socket
import subprocess
import threading

import pytest
from distributed import Client

from node_procs import BIN, stop, wait_for
from kb_experiments import sweep

pytestmark = pytest.mark.process

STUDY = ("--param", "tissue_sim.seed", "1", "2", "3", "--param", "adaptive_force_controller.k", "0.25", "0.5",
         "--duration", "0.3")  # 6 runs of 0.3 s simulated
RUNS = 6
WORKER_START_S = 60.0  # s, how long a new worker may take to join (a generous bound on a loaded machine)


def sweep_run(*args) -> tuple[int, list, str]:
    """kb_sweep in this process: its exit status, its CSV rows (dicts) and its stderr."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = sweep.main(list(args))
    return code, list(csv.DictReader(io.StringIO(out.getvalue()))), err.getvalue()


def without_wall(rows) -> list:
    return sorted((tuple(v for k, v in r.items() if k != "wall_s") for r in rows), key=lambda r: int(r[0]))


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Cluster:
    """A scheduler on a free port and its workers (no nanny: a worker's PID is the worker), their
    logs in `logs`; ended by PID at teardown. The scheduler retries a block once after a worker loss."""

    def __init__(self, logs):
        self.logs, self.started, self.workers = logs, [], {}
        self.address = f"tcp://127.0.0.1:{free_port()}"
        env = dict(os.environ, DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES="1")
        self._start("scheduler", ["scheduler", "--host", "127.0.0.1", "--port", self.address.rsplit(":", 1)[1],
                                  "--no-dashboard"], env)

    @functools.cached_property
    def client(self) -> Client:
        """The test's own client (kb_sweep has its own): to watch and steer the cluster."""
        return Client(self.address, timeout=WORKER_START_S, set_as_default=False)

    def _start(self, name, argv, env=None) -> subprocess.Popen:
        with open(self.logs / f"{name}.log", "w") as log:
            proc = subprocess.Popen([str(BIN / "dask"), *argv], stdout=log, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, env=env)
        self.started.append(proc)
        return proc

    def workers_up(self, n: int = 2):
        """Start workers until n are alive, and wait until the scheduler has those and no other."""
        alive = [name for name, proc in self.workers.items() if proc.poll() is None]
        for i in range(len(self.workers), len(self.workers) + n - len(alive)):
            alive.append(f"w{i}")
            self.workers[f"w{i}"] = self._start(f"w{i}", ["worker", self.address, "--name", f"w{i}", "--nthreads",
                                                          "1", "--no-nanny", "--no-dashboard"])
        wait_for(lambda: sorted(w["name"] for w in self.client.scheduler_info()["workers"].values()) == sorted(alive),
                 WORKER_START_S, f"workers {', '.join(alive)} on the scheduler")

    def busy_worker(self) -> str | None:
        """The name of a worker running a block now, or None."""
        names = {a: w["name"] for a, w in self.client.scheduler_info()["workers"].items()}
        return next((names[a] for a, keys in sorted(self.client.processing().items()) if keys and a in names), None)

    def allowed_failures(self, n: int):
        self.client.run_on_scheduler(lambda dask_scheduler: setattr(dask_scheduler, "allowed_failures", n))

    def tasks(self) -> int:
        return self.client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks))

    def end(self):
        if "client" in self.__dict__:
            self.client.close()
        for proc in reversed(self.started):  # the workers, then the scheduler
            stop(proc)


@pytest.fixture(scope="module")
def local_rows():
    """The study through the local pool (made before this process has a Dask client: the pool forks),
    batched as the cluster's blocks are (a --block given batches a block whatever its size)."""
    code, rows, err = sweep_run(*STUDY, "--jobs", "2", "--block", "3", "--quiet")
    assert code == 0 and len(rows) == RUNS, err
    return without_wall(rows)


@pytest.fixture(scope="module")
def cluster(local_rows, tmp_path_factory):
    c = Cluster(tmp_path_factory.mktemp("dask_cluster"))
    try:
        yield c
    finally:
        c.end()


def study_while(cluster, action, *args) -> tuple[int, list, str, list]:
    """kb_sweep --scheduler in this process while `action()` is called in a thread every 0.05 s
    until it returns something (or the study ends): (status, rows, stderr, what action returned)."""
    ended, got = threading.Event(), []

    def watch():
        while not ended.is_set() and not got:
            value = action()
            got.extend([value] if value else [])
            ended.wait(0.05)
    thread = threading.Thread(target=watch)
    thread.start()
    try:
        return (*sweep_run(*STUDY, "--scheduler", cluster.address, "--block", "2", *args), got)
    finally:
        ended.set()
        thread.join()


def test_a_study_on_the_cluster_gives_the_local_rows(cluster, local_rows):
    cluster.workers_up(2)
    code, rows, err = sweep_run(*STUDY, "--scheduler", cluster.address, "--block", "4")
    assert code == 0, err
    assert without_wall(rows) == local_rows  # every column but the wall time, in blocks of at most 4 runs
    assert f"kb_sweep: scheduler {cluster.address}: 2 worker thread(s)\n" in err and "note: a block" not in err
    assert all(float(r["wall_s"]) > 0 for r in rows)


def _kill_busy(cluster):
    name = cluster.busy_worker()
    if name:
        os.kill(cluster.workers[name].pid, signal.SIGKILL)
    return name


def test_a_block_whose_worker_is_killed_is_run_again_elsewhere(cluster, local_rows):
    cluster.workers_up(2)
    code, rows, err, killed = study_while(cluster, lambda: _kill_busy(cluster), "--quiet")
    assert killed, "no worker was seen running a block"
    assert code == 0, err
    assert without_wall(rows) == local_rows  # the killed worker's block ran again on the other one


def test_a_block_whose_worker_dies_past_the_retries_gives_its_runs_outcome_error(cluster, local_rows):
    cluster.workers_up(2)
    cluster.allowed_failures(0)  # the first loss is the last (1, kb_sweep's advice: the second)
    try:
        code, rows, err, killed = study_while(cluster, lambda: _kill_busy(cluster))
    finally:
        cluster.allowed_failures(1)
    assert killed, "no worker was seen running a block"
    assert code == 1 and "Traceback" not in err
    assert sorted(int(r["run"]) for r in rows) == list(range(RUNS))  # a row for every run
    lost = [r for r in rows if r["outcome"] == "error"]
    died = r"the Dask worker running its block died, on each of its 1 attempt\(s\) \(the last: tcp://127\.0\.0\.1:\d+\)"
    assert len(lost) == 2 and all(re.fullmatch(died, r["detail"]) for r in lost)  # the killed worker's block
    assert all(r["force_error_rms_window_N"] == "" for r in lost)
    ok = without_wall(r for r in rows if r["outcome"] == "ok")
    assert len(ok) == RUNS - 2 and set(ok) <= set(local_rows)
    assert re.search(r"kb_sweep: error in run \d: the Dask worker running its block died", err)
    assert "note: a block whose worker dies is run again 0 time(s)" in err  # what the scheduler was told


def test_ctrl_c_cancels_the_blocks_not_yet_ended(cluster):
    cluster.workers_up(1)

    def ctrl_c():  # while a block runs: two others wait, so the study is still going on
        if cluster.busy_worker():
            os.kill(os.getpid(), signal.SIGINT)
            return True
    code, rows, err, sent = study_while(cluster, ctrl_c, "--quiet")
    assert sent and code == 130, err
    assert re.search(rf"kb_sweep: stopped by SIGINT: {len(rows)} of {RUNS} runs written", err), err
    assert len(rows) < RUNS and "Traceback" not in err
    wait_for(lambda: cluster.tasks() == 0, 30, "the scheduler to forget the study's tasks")


def test_a_lost_scheduler_ends_the_study_in_one_line_with_the_rows_written(procs, tmp_path):
    lone = Cluster(tmp_path)
    try:
        lone.workers_up(1)
        seeds = map(str, range(1, 21))  # 20 runs of one a block: far more than run before the scheduler is killed
        proc = procs.start([BIN / "kb_sweep", "--param", "tissue_sim.seed", *seeds, "--duration", "0.3", "--quiet",
                            "--block", "1", "--scheduler", lone.address])
        head = proc.stdout.readline() + proc.stdout.readline()  # the header, then the first run's row
        os.kill(lone.started[0].pid, signal.SIGKILL)  # the scheduler
        rest, err = proc.communicate(timeout=120)
    finally:
        lone.end()
    rows = list(csv.DictReader(io.StringIO(head + rest)))
    assert proc.returncode == 1 and 1 <= len(rows) < 20, err
    assert err.splitlines()[-1] == ("kb_sweep: error: lost the connection to the Dask scheduler (did it stop?); "
                                    f"its tasks are gone; {len(rows)} of 20 runs written")
    assert "Traceback" not in err and all(r["outcome"] == "ok" for r in rows)


def test_an_unreachable_scheduler_is_one_line_and_exit_2(procs):
    proc = procs.run("kb_sweep", *STUDY, "--scheduler", f"tcp://127.0.0.1:{free_port()}", timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [f"kb_sweep: error: no Dask scheduler answered at {proc.args[-1]} within "
                                        "5 s (is it started, its port open in the firewall?)"]
    assert proc.stdout == ""
    code, _, err = sweep_run(*STUDY, "--scheduler", "host:port", "--quiet")
    assert code == 2 and err == "kb_sweep: error: --scheduler 'host:port' is not an address tcp://HOST:PORT\n"
