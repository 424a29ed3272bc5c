"""Client of the standard parameter services (/NODE/list_parameters, get_, set_, describe_)."""
from __future__ import annotations

from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from rclpy.parameter import Parameter, parameter_value_to_python


class ParamError(Exception):
    """A parameter service did not answer or refused; the message says which and why."""


def node_path(name: str) -> str:
    """'/d2m2_plant' or 'd2m2_plant' -> '/d2m2_plant'."""
    return "/" + name.strip().lstrip("/")


class ParamClient:
    def __init__(self, node, executor, timeout: float = 5.0):
        self.node = node
        self.executor = executor
        self.timeout = timeout
        self._clients = {}

    def _call(self, target: str, srv_type, service: str, request):
        path = f"{node_path(target)}/{service}"
        client = self._clients.get(path)
        if client is None:
            client = self._clients[path] = self.node.create_client(srv_type, path)
        if not client.wait_for_service(timeout_sec=self.timeout):
            raise ParamError(f"node {node_path(target)} does not answer (no service {path})")
        future = client.call_async(request)
        self.executor.spin_until_future_complete(future, timeout_sec=self.timeout)
        if not future.done():
            raise ParamError(f"node {node_path(target)} did not answer {service} within {self.timeout} s")
        return future.result()

    def list(self, target: str) -> list[str]:
        return sorted(self._call(target, ListParameters, "list_parameters", ListParameters.Request()).result.names)

    def get(self, target: str, names) -> dict:
        names = list(names)
        reply = self._call(target, GetParameters, "get_parameters", GetParameters.Request(names=names))
        values = {n: parameter_value_to_python(v) for n, v in zip(names, reply.values)}
        missing = [n for n, v in zip(names, reply.values) if v.type == 0]
        if missing:
            raise ParamError(f"node {node_path(target)} has no parameter {', '.join(missing)}")
        return values

    def dump(self, target: str) -> dict:
        return self.get(target, self.list(target))

    def describe(self, target: str, names) -> list:
        request = DescribeParameters.Request(names=list(names))
        return list(self._call(target, DescribeParameters, "describe_parameters", request).descriptors)

    def set(self, target: str, name: str, value):
        """Set one parameter; raises ParamError with the node's reason when refused."""
        try:
            msg = Parameter(name, value=value).to_parameter_msg()
        except (TypeError, ValueError) as err:
            raise ParamError(f"cannot set {name} to {value!r}: {err}") from None
        reply = self._call(target, SetParameters, "set_parameters", SetParameters.Request(parameters=[msg]))
        result = reply.results[0]
        if not result.successful:
            raise ParamError(f"{node_path(target)} refused {name}={value!r}: {result.reason}")
