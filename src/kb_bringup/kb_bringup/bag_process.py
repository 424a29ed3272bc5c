"""A rosbag2 (MCAP) bag written with rosbags by a child process, so that the writer's own cost
(a Python call for each of the 17 messages of a period) runs on another core.

BagProcess(path, topics, custom_data) opens the bag in the child and raises BagError at once if it
cannot (e.g. the path exists); write(topic, ns, data) queues a serialized message, handed to the
child a batch at a time (BATCH messages, or what came within FLUSH_S); close() hands over the rest and returns once the child has closed the
bag. With expand="module:function", write(*item) queues anything picklable instead and the child
writes the (topic, ns, data) messages that function(*item, *expand_args) yields: the in-process engine hands
over one row of numbers per period and the child encodes its messages, off the loop's core;
write_raw(topic, ns, data) then queues one message as it is.
If the child fails or dies, the next write or close raises BagError with its reason. The
child ignores Ctrl-C (the parent decides when the bag ends), and closes the bag with everything
it was handed if the parent dies.
"""
from __future__ import annotations

import importlib
import signal
import socket
import subprocess
import sys
import time
from multiprocessing.connection import Connection
from typing import NamedTuple

from kb_bringup.bag_writer import BagError, InlineBag  # BagError: what BagProcess raises too

BATCH = 4096  # messages per hand-over to the child
FLUSH_S = 0.1  # s wall: at most this much is held here, lost if this process is killed
START_TIMEOUT = 60.0  # s for the child to start and open the bag


class Raw(NamedTuple):
    """A serialized message to write as it is, in a BagProcess that expands its other items."""
    topic: str
    ns: int
    data: bytes


def _serve(conn):
    """The child: open the bag, write every batch received, close the bag at the end (None) or
    when the parent is gone (EOF)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    path, topics, custom_data, expand, args = conn.recv()
    try:
        writer = InlineBag(path, topics, custom_data)
        expanded = _function(expand) if expand else None  # item -> its (topic, ns, data) messages
    except Exception as err:  # noqa: BLE001 (reported to the parent, which raises it)
        conn.send(str(err) if isinstance(err, BagError) else f"cannot open the bag {path}: {err}")
        return
    conn.send(None)
    error = None
    try:
        while (batch := conn.recv()) is not None:
            for item in batch:
                for topic, ns, data in expanded(*item, *args) if expanded and not isinstance(item, Raw) else (item,):
                    writer.write(topic, ns, data)
    except EOFError:
        pass  # the parent died: keep what it handed over
    except BagError as err:  # a full disk: the bag is already closed, or cut at a whole chunk
        error = str(err)
    except Exception as err:  # noqa: BLE001
        error = f"writing the bag {path} failed: {err}"
    try:
        writer.close()  # nothing more after a BagError
    except BagError as err:
        error = error or str(err)
    try:
        conn.send(error)
    except OSError:
        pass


def _function(name: str):
    module, _, function = name.partition(":")
    return getattr(importlib.import_module(module), function)


class BagProcess:
    """write(topic, ns, data) / close() on a bag that a child process writes."""

    def __init__(self, path: str, topics, custom_data: dict, expand: str = "", expand_args: tuple = ()):
        # a new interpreter, not a fork (the parent may run DDS threads) nor multiprocessing's
        # spawn (which re-imports the parent's __main__)
        ours, theirs = socket.socketpair()
        self._proc = subprocess.Popen([sys.executable, "-m", "kb_bringup.bag_process", str(theirs.fileno())],
                                      pass_fds=(theirs.fileno(),))
        theirs.close()
        self._conn = Connection(ours.detach())
        self._conn.send((str(path), list(topics), custom_data, expand, expand_args))
        self._batch = []
        self._flush_at = time.monotonic() + FLUSH_S
        self._closed = False
        if not self._conn.poll(START_TIMEOUT):
            self._proc.kill()
            self._end()
            raise BagError(f"the bag writer process did not start within {START_TIMEOUT:g} s")
        reason = self._receive()
        if reason is not None:
            self._end()
            raise BagError(reason)

    @property
    def pid(self) -> int:
        """The writer process's PID."""
        return self._proc.pid

    def write(self, *item):
        """Queue (topic, ns, data), or with expand, the arguments of one call of it."""
        self._queue(item)

    def write_raw(self, topic: str, ns: int, data: bytes):
        """Queue one serialized message, written as it is even when the items are expanded."""
        self._queue(Raw(topic, ns, data))

    def _queue(self, item):
        self._batch.append(item)
        if len(self._batch) >= BATCH or time.monotonic() > self._flush_at:
            self.flush()

    def flush(self):
        """Hand the queued messages to the child now."""
        self._flush_at = time.monotonic() + FLUSH_S
        if self._batch:
            self._send(self._batch)
            self._batch = []

    def close(self):
        """Hand over the rest and wait until the bag is closed; BagError if the child failed."""
        if self._closed:
            return
        self._closed = True
        try:
            self.flush()
            self._send(None)
            reason = self._receive()
        finally:
            self._end()
        if reason is not None:
            raise BagError(reason)

    def _send(self, item):
        try:
            self._conn.send(item)
        except OSError:  # the child has gone: say why
            self._closed = True
            reason = self._receive() or "the bag writer process ended early; the bag is incomplete"
            self._end()
            raise BagError(reason) from None

    def _receive(self):
        try:
            return self._conn.recv()
        except (EOFError, OSError):
            return f"the bag writer process died (exit code {self._end()}); the bag is incomplete"

    def _end(self) -> int | None:
        """Wait for the child to exit (it does once the bag is closed); its exit code."""
        try:
            code = self._proc.wait(START_TIMEOUT)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            code = self._proc.wait()
        self._conn.close()
        return code


if __name__ == "__main__":  # the child: run from the module itself, whose Raw the pickles name
    from kb_bringup import bag_process
    bag_process._serve(Connection(int(sys.argv[1])))
