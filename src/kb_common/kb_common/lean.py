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

from kb_common import realtime

WAKE_NS = 100_000_000  # re-check shutdown at least every 0.1 s
CHECK_S = 0.01  # look for entities a node added (e.g. a timer) at most this often
POLL_S = 0.0005  # keep taking without a wait for at most this long (then timers and services)
SERVICE_S = 0.01  # services join a wait at most this often while wake-ups come faster (1 kHz)


class _Entities:
    """The entities of the nodes, with their rcl handles, wait-set keys and handlers looked up once."""

    def __init__(self, nodes):
        self.nodes = nodes
        self.subs = [(n, s, s.handle) for n in nodes for s in n.subscriptions]
        self.timers = [(n, t, t.handle) for n in nodes for t in n.timers]
        self.services = [(n, s, s.handle) for n in nodes for s in n.services]
        self.key = self._key()
        self.checked = self.served = time.monotonic()
        self.wait_set = _rclpy.WaitSet(len(self.subs), 0, len(self.timers), 0, len(self.services), 0,
                                       nodes[0].context.handle)
        self._adds = ((self.wait_set.add_subscription, [h for _, _, h in self.subs]),
                      (self.wait_set.add_timer, [h for _, _, h in self.timers]))
        self._service_handles = [h for _, _, h in self.services]
        self._handlers = (  # wait-set kind -> {handle pointer: (node, run, entity, handle)}
            ("subscription", {h.pointer: (n, _drain, s, h) for n, s, h in self.subs}),
            ("timer", {h.pointer: (n, _fire, t, h) for n, t, h in self.timers}),
            ("service", {h.pointer: (n, _serve, s, h) for n, s, h in self.services}))

    def _key(self):
        return tuple((len(list(n.subscriptions)), len(list(n.timers)), len(list(n.services))) for n in self.nodes)

    def stale(self) -> bool:
        """Whether a node added or removed an entity (looked at every CHECK_S, not every wake-up)."""
        now = time.monotonic()
        if now - self.checked < CHECK_S:
            return False
        self.checked = now
        return self._key() != self.key

    def ready(self) -> list:
        """Wait; the (node, run, entity, handle) of every entity that is ready, subscriptions first.
        The services (a composed process has dozens: parameters, lifecycle) join the wait only
        if the last wait that had them is SERVICE_S old (at 1 kHz one wait in ten, idle every one);
        a wait without them lasts at most SERVICE_S."""
        ws = self.wait_set
        ws.clear_entities()
        for add, handles in self._adds:
            for h in handles:
                add(h)
        now = time.monotonic()
        timeout = round(SERVICE_S * 1e9)  # a request waits at most SERVICE_S for its wait
        if now - self.served >= SERVICE_S:
            self.served, timeout = now, WAKE_NS
            for h in self._service_handles:
                ws.add_service(h)
        ws.wait(timeout)
        return [table[p] for kind, table in self._handlers for p in ws.get_ready_entities(kind)]


def _drain(sub, handle, node=None) -> int:
    """Take and handle every message sub holds; how many."""
    n = 0
    while True:
        taken = handle.take_message(sub.msg_type, sub.raw)
        if taken is None:
            return n
        sub.callback(taken[0])
        n += 1


def _fire(tmr, handle, node=None) -> int:
    if not handle.is_timer_ready():
        return 0
    handle.call_timer()
    tmr.callback()
    return 1


def _serve(srv, handle, node) -> int:
    """Answer one request. A request the service cannot handle (e.g. a lifecycle transition that
    does not exist from the current state: rclpy raises) gets a default, failed, response and a
    logged error: a bad request from outside must not end the control loop."""
    request, header = handle.service_take_request(srv.srv_type.Request)
    if header is None:
        return 0
    try:
        response = srv.callback(request, srv.srv_type.Response())
    except Exception as err:  # noqa: BLE001
        node.get_logger().error(f"request to {srv.srv_name} refused: {err}")
        response = srv.srv_type.Response()
    srv.send_response(response, header)
    return 0


def _run(node, run, entity, handle) -> int:
    """run the entity's handler: how many messages or timer calls it handled."""
    try:
        return run(entity, handle, node)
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
    next wait. A wake-up that handled nothing (a service request) does not poll. Between two
    wake-ups the garbage collector runs, if it is due (kb_common.realtime)."""
    nodes = nodes if isinstance(nodes, list) else [nodes]  # a list may grow while spinning (kb_run)
    entities = _Entities(nodes)
    while nodes[0].context.ok() and not until():
        if entities.stale():
            entities = _Entities(nodes)
        handled = 0
        for item in entities.ready():
            handled += _run(*item)
        if handled:  # a callback may have published what another subscription of the process takes
            deadline = time.monotonic() + POLL_S
            while time.monotonic() < deadline and _poll(entities):
                pass
        realtime.collect_between_periods()
