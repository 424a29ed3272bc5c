"""kb_sweep --scheduler: a study's runs cut into blocks, each block one task on a Dask distributed
cluster (a `dask scheduler` and `dask worker`s started from the same checkout's .venv; how: docs/STUDIES.md).

A block's task is study.summarize_block, imported by reference on the worker (the workers run the
same editable install). A run that raises is already a row with outcome "error" inside the block,
so a task fails only when its worker dies or the block itself breaks: the scheduler then runs it
again (a worker loss: `distributed.scheduler.allowed-failures` times, once when the scheduler is
started with DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=1; an exception: retries=1), and if
that fails too each of its runs gets outcome "error" with a detail naming the loss."""
from __future__ import annotations

import itertools
import logging
import math
import re
from concurrent.futures import CancelledError

from distributed import Client, wait
from distributed.scheduler import KilledWorker

from kb_experiments import study
from kb_suite import batch_engine
from kb_bringup.processes import stop_signals
from kb_common.spec import ConfigError

CONNECT_S = 5.0  # s, how long kb_sweep tries to reach the scheduler before it gives up
ADDRESS = re.compile(r"^(tcp://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")  # [IPv6] or a name


class Unreachable(ConfigError):
    """The scheduler's address is malformed or nothing answered there within CONNECT_S."""


def connect(address: str) -> Client:
    """A client of the scheduler at tcp://HOST:PORT (or HOST:PORT); Unreachable, in one line."""
    match = ADDRESS.match(address)
    if not match or not 0 < int(match[3]) < 65536:
        raise Unreachable(f"--scheduler {address!r} is not an address tcp://HOST:PORT")
    address = address if match[1] else "tcp://" + address
    try:
        return Client(address, timeout=CONNECT_S)  # the default client: distributed.wait uses it
    except OSError:  # refused, no route, no such host: distributed retries each until CONNECT_S, then times out
        raise Unreachable(f"no Dask scheduler answered at {address} within {CONNECT_S:g} s (is it started, "
                          "its port open in the firewall?)") from None


def threads(client: Client) -> int:
    """The worker threads the cluster has now (a worker with --nthreads 1 runs one block at a time)."""
    return sum(w["nthreads"] for w in client.scheduler_info()["workers"].values())


def notes(client: Client) -> list[str]:
    """What kb_sweep says about the cluster before the study: its workers, how often a block is retried."""
    n = threads(client)
    failures = client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.allowed_failures)
    said = [f"kb_sweep: scheduler {client.scheduler.address}: {n} worker thread(s)"
            + ("; the blocks wait until a worker joins" if not n else "")]
    if failures != 1:
        said.append(f"kb_sweep: note: a block whose worker dies is run again {failures} time(s) (the scheduler's "
                    "allowed-failures; start it with DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=1 to retry once)")
    return said


def _scheduler_lost() -> study.WorkerDied:
    """The study's end when the client loses the scheduler (it stopped, or the network went): every
    task is gone. The client's reconnection, cut short by close(), would log a traceback: silenced,
    as this says it in one line."""
    for name in ("distributed.client", "distributed.utils"):
        logging.getLogger(name).setLevel(logging.CRITICAL)
    return study.WorkerDied("lost the connection to the Dask scheduler (did it stop?); its tasks are gone")


def _results(future, n: int) -> list:
    """A block's (Summary, wall s) per run: its task's result, or n of outcome "error" if it failed."""
    if future.status == "finished":
        return future.result()
    if future.status == "cancelled":  # not by kb_sweep: the client lost the scheduler
        raise _scheduler_lost()
    err = future.exception()
    if isinstance(err, KilledWorker):
        detail = (f"the Dask worker running its block died, on each of its {err.allowed_failures + 1} "
                  f"attempt(s) (the last: {err.last_worker.address})")
    else:
        detail = f"its block failed twice on the cluster: {type(err).__name__}: {err}"
    return [(study.Summary("error", detail), math.nan)] * n


def spread(client: Client, tasks: dict, size: int, **options):
    """As study.spread, over the cluster: yield (key, (Summary, wall s)) for each run of tasks
    (summarize_run's arguments), block by block (runs of one structure, at most `size`, at
    least one block per worker thread) as each block's task ends (options go to summarize_block).
    A block is handed to the cluster only when a worker thread is free (so a worker holds only the
    block it runs: the scheduler counts a worker's loss against each block it holds). Ctrl-C or
    SIGTERM hands out no other block, cancels those running and raises
    Stopped; WorkerDied if the client loses the scheduler. The client is closed at the end."""
    stop, running, order = [], {}, list(tasks)
    cut = batch_engine.blocks([tasks[k] for k in order], size, max(threads(client), 1))  # as for --jobs
    todo = iter([[order[i] for i in block] for block in cut])

    def hand_out():
        for block in itertools.islice(todo, max(threads(client), 1) - len(running)):
            running[client.submit(study.summarize_block, [tasks[k] for k in block], pure=False, retries=1,
                                  **options)] = block
    with stop_signals(stop.append):
        try:
            hand_out()
            while running and not stop:
                try:
                    done = wait(list(running), timeout=study.POLL_S, return_when="FIRST_COMPLETED").done
                except TimeoutError:
                    continue
                except CancelledError:  # the client lost the scheduler: it cancels every future
                    raise _scheduler_lost() from None
                for future in done:
                    keys = running.pop(future)
                    results = _results(future, len(keys))
                    if not stop:
                        hand_out()
                    yield from zip(keys, results)
        finally:
            client.cancel(list(running))  # a study that stops early leaves no task on the cluster
            client.close()
    if stop and (running or next(todo, None) is not None):
        raise study.Stopped(stop[0])
