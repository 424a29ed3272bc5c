"""A lean spin loop for the 1 kHz lock-step loop, for one node or several in one process.

rclpy's SingleThreadedExecutor rebuilds its wait set from Python objects and schedules every
callback as a coroutine task: about half a millisecond per message on these machines, more than
the control work itself (docs/results/benchmarks.md). This loop keeps the node's entities, waits on one
rcl wait set (one for all the nodes it spins: a composed process), drains every ready
subscription and runs timers and services (so the parameter services keep working) directly.
Exceptions from callbacks propagate as they do from rclpy.spin, with the name of the node whose
callback raised in `err.node_name`.
"""
from __future__ import annotations

import time

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

WAKE_NS = 100_000_000  # re-check shutdown at least every 0.1 s
CHECK_S = 0.01  # look for entities a node added (e.g. a timer) at most this often
POLL_S = 0.0005  # keep taking without a wait for at most this long (then timers and services)


class _Entities:
    """The entities of the nodes, with their rcl handles and wait-set keys looked up once."""

    def __init__(self, nodes):
        self.nodes = nodes
        self.subs = [(n, s, s.handle) for n in nodes for s in n.subscriptions]
        self.timers = [(n, t, t.handle) for n in nodes for t in n.timers]
        self.services = [(n, s, s.handle) for n in nodes for s in n.services]
        self.key = self._key()
        self.checked = time.monotonic()
        self.wait_set = _rclpy.WaitSet(len(self.subs), 0, len(self.timers), 0, len(self.services), 0,
                                       nodes[0].context.handle)

    def _key(self):
        return tuple((len(list(n.subscriptions)), len(list(n.timers)), len(list(n.services))) for n in self.nodes)

    def stale(self) -> bool:
        """Whether a node added or removed an entity (looked at every CHECK_S, not every wake-up)."""
        now = time.monotonic()
        if now - self.checked < CHECK_S:
            return False
        self.checked = now
        return self._key() != self.key

    def wait(self):
        ws = self.wait_set
        ws.clear_entities()
        for _, _, h in self.subs:
            ws.add_subscription(h)
        for _, _, h in self.timers:
            ws.add_timer(h)
        for _, _, h in self.services:
            ws.add_service(h)
        ws.wait(WAKE_NS)
        return (set(ws.get_ready_entities("subscription")), set(ws.get_ready_entities("timer")),
                set(ws.get_ready_entities("service")))


def _drain(sub, handle) -> int:
    """Take and handle every message sub holds; how many."""
    n = 0
    while True:
        taken = handle.take_message(sub.msg_type, sub.raw)
        if taken is None:
            return n
        sub.callback(taken[0])
        n += 1


def _fire(tmr, handle):
    handle.call_timer()
    tmr.callback()


def _serve(node, srv):
    """Answer one request. A request the service cannot handle (e.g. a lifecycle transition that
    does not exist from the current state: rclpy raises) gets a default, failed, response and a
    logged error: a bad request from outside must not end the control loop."""
    request, header = srv.handle.service_take_request(srv.srv_type.Request)
    if header is None:
        return
    try:
        response = srv.callback(request, srv.srv_type.Response())
    except Exception as err:  # noqa: BLE001
        node.get_logger().error(f"request to {srv.srv_name} refused: {err}")
        response = srv.srv_type.Response()
    srv.send_response(response, header)


def _dispatch(entities, ready):
    subs_ready, timers_ready, services_ready = ready
    for node, sub, h in entities.subs:
        if h.pointer in subs_ready:
            yield node, _drain, sub, h
    for node, tmr, h in entities.timers:
        if h.pointer in timers_ready and h.is_timer_ready():
            yield node, _fire, tmr, h
    for node, srv, h in entities.services:
        if h.pointer in services_ready:
            yield node, lambda s, _h, n=node: _serve(n, s), srv, h


def _run(node, run, entity, handle):
    try:
        return run(entity, handle)
    except Exception as err:
        err.node_name = node.get_name()
        raise


def _poll(entities) -> bool:
    """Take what every subscription holds, without waiting; whether anything was taken."""
    return any([_run(node, _drain, sub, h) for node, sub, h in entities.subs])


def spin(nodes, until=lambda: False):
    """Spin one node, or a list of nodes in one wait set, until their context shuts down
    (Ctrl-C, SIGTERM, rclpy.shutdown) or until(). Nodes appended to the list join the wait set.

    After each wait the loop keeps taking from every subscription without waiting, for at most
    POLL_S, while messages keep coming (in a composed process a callback's output is ready for
    the next node at once): a wait costs more than a take. Timers and services are served at the
    next wait."""
    nodes = nodes if isinstance(nodes, list) else [nodes]  # a list may grow while spinning (kb_run)
    entities = _Entities(nodes)
    while nodes[0].context.ok() and not until():
        if entities.stale():
            entities = _Entities(nodes)
        for item in _dispatch(entities, entities.wait()):
            _run(*item)
        deadline = time.monotonic() + POLL_S
        while time.monotonic() < deadline and _poll(entities):
            pass
