"""Client of the standard parameter services (/NODE/list_parameters, get_, set_, describe_)."""
from __future__ import annotations

import time

from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from rclpy.parameter import Parameter, parameter_value_to_python

from kb_common.spec import quote


class ParamError(Exception):
    """A parameter service did not answer or refused; the message says which and why."""


def node_path(name: str) -> str:
    """'/d2m2_plant' or 'd2m2_plant' -> '/d2m2_plant'."""
    return "/" + name.strip().lstrip("/")


# An idempotent query (list, get, describe) with no answer for this long is asked again, until the
# timeout: a request or its reply can be lost while discovery between the two is still completing
# (a node up and serving can leave one list_parameters unanswered for 20 s). Fast DDS's server
# drops a reply when it has not matched the client's reply reader within 100 ms of sending it.
RETRY_S = 2.0
UNDECLARED = "Invalid access to undeclared parameter(s)"  # rclpy's reason, which names no parameter


class ParamClient:
    def __init__(self, node, executor, timeout: float = 5.0):
        self.node = node
        self.executor = executor
        self.timeout = timeout
        self._clients = {}

    def _call(self, target: str, srv_type, service: str, request, idempotent: bool = True, effect=None):
        """The reply to request; an idempotent one is sent again after each RETRY_S without a reply.
        One that must not be sent twice (a set, a lifecycle transition) is sent once; effect(), when
        given, is asked after each RETRY_S without a reply: a reply it returns (the request's effect
        seen by an idempotent query: the node's reply was lost) ends the wait."""
        client = self._client(target, srv_type, service)
        deadline = time.monotonic() + self.timeout
        future = client.call_async(request)
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                client.remove_pending_request(future)
                raise ParamError(f"node {node_path(target)} did not answer {service} within {self.timeout} s")
            sliced = idempotent or effect is not None
            self.executor.spin_until_future_complete(future, timeout_sec=min(left, RETRY_S) if sliced else left)
            if future.done():
                return future.result()
            if effect is not None:
                seen = effect()
                if seen is not None:
                    client.remove_pending_request(future)
                    return seen
            elif idempotent:
                client.remove_pending_request(future)
                future = client.call_async(request)

    def _client(self, target: str, srv_type, service: str):
        """The client of /target/service (one per service), once the service is there."""
        path = f"{node_path(target)}/{service}"
        client = self._clients.get(path)
        if client is None:
            client = self._clients[path] = self.node.create_client(srv_type, path)
        if not client.wait_for_service(timeout_sec=self.timeout):
            raise ParamError(f"node {node_path(target)} does not answer (no service {path})")
        return client

    def list(self, target: str) -> list[str]:
        return sorted(self._call(target, ListParameters, "list_parameters", ListParameters.Request()).result.names)

    def get(self, target: str, names) -> dict:
        names = list(names)
        reply = self._call(target, GetParameters, "get_parameters", GetParameters.Request(names=names))
        if len(reply.values) != len(names):
            raise ParamError(f"node {node_path(target)} has no parameter among {', '.join(names)}")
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

    def set(self, target: str, name: str, value, ptype: int = ParameterType.PARAMETER_NOT_SET):
        """Set one parameter (as type ptype when given: needed for an empty list); raises ParamError
        with the node's reason when refused."""
        try:
            if ptype != ParameterType.PARAMETER_NOT_SET and isinstance(value, list) and not value:
                msg = Parameter(name, Parameter.Type(ptype), value).to_parameter_msg()
            else:
                msg = Parameter(name, value=value).to_parameter_msg()
        except (TypeError, ValueError) as err:
            raise ParamError(f"cannot set {name} to {quote(value)}: {err}") from None
        reply = self._call(target, SetParameters, "set_parameters", SetParameters.Request(parameters=[msg]),
                           idempotent=False)
        result = reply.results[0]
        if not result.successful:
            raise ParamError(f"{node_path(target)} refused {name}={quote(value)}: {refusal(name, result.reason)}")

    def descriptor(self, target: str, name: str):
        """The ParameterDescriptor of one parameter; ParamError if the node has no such parameter."""
        found = self.describe(target, [name])
        if len(found) != 1:
            raise ParamError(f"node {node_path(target)} has no parameter {name}")
        return found[0]

    def get_one(self, target: str, name: str):
        """(value, ParameterType constant) of one parameter; ParamError if the node lacks it."""
        reply = self._call(target, GetParameters, "get_parameters", GetParameters.Request(names=[name]))
        if len(reply.values) != 1 or reply.values[0].type == ParameterType.PARAMETER_NOT_SET:
            raise ParamError(f"node {node_path(target)} has no parameter {name}")
        return parameter_value_to_python(reply.values[0]), reply.values[0].type

    def set_as(self, target: str, name: str, value):
        """Set one parameter as a user typed it: the value is converted to the parameter's declared
        type where that is lossless (1 -> 1.0 for a double, [1, 2] -> [1.0, 2.0], [] -> an empty
        array of the parameter's type); refusals raise ParamError with the node's reason."""
        ptype = self.descriptor(target, name).type
        self.set(target, name, coerce(value, ptype), ptype)


def refusal(name: str, reason: str) -> str:
    """A node's reason for refusing `name`, the parameter named where rclpy names none (its
    "undeclared parameter(s): []")."""
    if reason.startswith(UNDECLARED):
        return f"the node has no parameter {name}"
    return reason


def coerce(value, ptype: int):
    """value converted to ParameterType ptype where that is lossless (an integer for a double);
    otherwise unchanged: the node then refuses it with its own reason (no 2.0 -> 2 truncation)."""
    def to_float(v):
        if isinstance(v, bool):
            return v
        if isinstance(v, int):
            return float(v)
        if isinstance(v, str):  # YAML 1.1 reads '1e3' as a string
            try:
                return float(v)
            except ValueError:
                return v
        return v

    if ptype == ParameterType.PARAMETER_DOUBLE:
        return to_float(value)
    if ptype == ParameterType.PARAMETER_DOUBLE_ARRAY and isinstance(value, (list, tuple)):
        return [to_float(v) for v in value]
    return value
