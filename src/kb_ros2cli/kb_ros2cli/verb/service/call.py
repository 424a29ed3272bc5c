"""kb_service call SERVICE TYPE [YAML]: one request, its response printed as YAML."""
from __future__ import annotations

from kb_ros2cli.api.graph import wait_for_service_type
from kb_ros2cli.api.messages import from_yaml, interface_class, message_text
from kb_ros2cli.api.tool import CliError, add_timeout, tool_node

HELP = "call a service"


def add_arguments(parser):
    parser.add_argument("service", metavar="SERVICE")
    parser.add_argument("srv_type", metavar="TYPE", help="e.g. lifecycle_msgs/srv/GetState")
    parser.add_argument("values", metavar="YAML", nargs="?", default="{}",
                        help="the request's fields as a YAML mapping (default: all defaults)")
    add_timeout(parser, "the service and its response")


def run(args) -> int:
    cls = interface_class(args.srv_type, "srv")
    request = from_yaml(cls.Request, args.values)
    with tool_node(args.prog) as (node, executor):
        offered = wait_for_service_type(node, executor, args.service, args.timeout)
        wanted = f"{cls.__module__.split('.')[0]}/srv/{cls.__name__}"
        if offered != wanted:
            raise CliError(f"service {args.service} is a {offered}, not a {wanted}")
        client = node.create_client(cls, args.service)
        if not client.wait_for_service(timeout_sec=args.timeout):
            raise CliError(f"service {args.service} is not available within {args.timeout:g} s")
        print(f"requester: making request: {request!r}\n", flush=True)
        future = client.call_async(request)
        executor.spin_until_future_complete(future, timeout_sec=args.timeout)
        if not future.done():
            raise CliError(f"service {args.service} did not answer within {args.timeout:g} s")
        print("response:\n" + message_text(future.result()), end="")
    return 0
