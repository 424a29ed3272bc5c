"""A node's declared parameters through rclpy's own parameter services (rclpy nodes in this
process, a domain of their own): a request for a parameter the node lacks is refused naming it."""
import pytest
import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from rclpy.executors import SingleThreadedExecutor

from kb_common import params
from kb_common.spec import Param

pytestmark = pytest.mark.process

DEADLINE_S = 60.0  # s wall: a bound for a failing test on a loaded machine, not a measured time
PREFIX = "Invalid access to undeclared parameter(s): "


@pytest.fixture
def node_and_client(ros_env):
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("declared", context=context)
    params.declare(node, (Param("k", 0.5, "gain, s", 0.0, 100.0),))
    client = rclpy.create_node("direct_client", context=context)
    executor = SingleThreadedExecutor(context=context)
    for n in (node, client):
        executor.add_node(n)

    def call(srv_type, request):
        name = {SetParameters: "set_parameters", SetParametersAtomically: "set_parameters_atomically"}[srv_type]
        service = client.create_client(srv_type, f"/declared/{name}")
        assert service.wait_for_service(DEADLINE_S)
        future = service.call_async(request)
        executor.spin_until_future_complete(future, DEADLINE_S)
        return future.result()
    yield call
    executor.shutdown()
    for n in (client, node):
        n.destroy_node()
    rclpy.shutdown(context=context)


def double(name: str, value: float = 1.0) -> ParameterMsg:
    return ParameterMsg(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))


def test_a_set_request_for_an_undeclared_parameter_is_refused_naming_it(node_and_client):
    """rclpy's own reason was "Invalid access to undeclared parameter(s): []"."""
    call = node_and_client
    [result] = call(SetParameters, SetParameters.Request(parameters=[double("k_typo")])).results
    assert not result.successful
    assert result.reason == (f"{PREFIX}'k_typo': not declared by node /declared (`kb_param list /declared` names "
                             "its parameters)")
    huge = "y" * 5_000_000
    result = call(SetParametersAtomically, SetParametersAtomically.Request(
        parameters=[double("k"), *(double(f"{huge}{i}") for i in range(5))])).result
    assert not result.successful and result.reason.startswith(f"{PREFIX}'yyy")
    assert "(5000003 characters)" in result.reason and " and 2 more: not declared by node /declared" in result.reason
    assert len(result.reason) < 400
    [result] = call(SetParameters, SetParameters.Request(parameters=[double("k", 2.0)])).results
    assert result.successful  # a declared one is set as before
