"""A lean single-node spin loop for the 1 kHz lock-step loop.

rclpy's SingleThreadedExecutor rebuilds its wait set from Python objects and schedules every
callback as a coroutine task: about half a millisecond per message on these machines, more than
the control work itself (docs/BENCHMARKS.md). This loop keeps the node's entities, waits on one
rcl wait set, drains every ready subscription and runs timers and services (so the parameter
services keep working) directly. Exceptions from callbacks propagate as they do from rclpy.spin.
"""
from __future__ import annotations

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

WAKE_NS = 100_000_000  # re-check shutdown at least every 0.1 s


class _Entities:
    def __init__(self, node):
        self.node = node
        self.subs = list(node.subscriptions)
        self.timers = list(node.timers)
        self.services = list(node.services)
        self.key = self._key()
        self.wait_set = _rclpy.WaitSet(len(self.subs), 0, len(self.timers), 0, len(self.services), 0,
                                       node.context.handle)

    def _key(self):
        n = self.node
        return (len(list(n.subscriptions)), len(list(n.timers)), len(list(n.services)))

    def stale(self) -> bool:
        return self._key() != self.key

    def wait(self):
        ws = self.wait_set
        ws.clear_entities()
        for s in self.subs:
            ws.add_subscription(s.handle)
        for t in self.timers:
            ws.add_timer(t.handle)
        for s in self.services:
            ws.add_service(s.handle)
        ws.wait(WAKE_NS)
        return (set(ws.get_ready_entities("subscription")), set(ws.get_ready_entities("timer")),
                set(ws.get_ready_entities("service")))


def _drain(sub):
    while True:
        taken = sub.handle.take_message(sub.msg_type, sub.raw)
        if taken is None:
            return
        sub.callback(taken[0])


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


def spin(node, until=lambda: False):
    """Spin node until its context shuts down (Ctrl-C, SIGTERM, rclpy.shutdown) or until()."""
    entities = _Entities(node)
    while node.context.ok() and not until():
        if entities.stale():
            entities = _Entities(node)
        subs_ready, timers_ready, services_ready = entities.wait()
        for sub in entities.subs:
            if sub.handle.pointer in subs_ready:
                _drain(sub)
        for tmr in entities.timers:
            if tmr.handle.pointer in timers_ready and tmr.handle.is_timer_ready():
                tmr.handle.call_timer()
                tmr.callback()
        for srv in entities.services:
            if srv.handle.pointer in services_ready:
                _serve(node, srv)
