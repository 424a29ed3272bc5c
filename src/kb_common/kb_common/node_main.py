"""The entry point every node of the suite shares: init, build, spin, shut down cleanly.

`NODE --help` prints its usage and exits 0. A node that cannot start (bad parameter file, bad
value, an argument that is not a ROS argument)
prints one line naming the node and the problem and exits with status 2; Ctrl-C and SIGTERM (rclpy's signal handlers) end it with
status 0; a RuntimeFailure while running exits 1 with a one-line message. Once the nodes are built,
the process takes their real-time settings and keeps the garbage collector out of the loop
(kb_common.realtime).
"""
from __future__ import annotations

import os
import sys
import traceback
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.utilities import remove_ros_args

from kb_common import lean, param_file, realtime
from kb_common.params import params_files
from kb_common.spec import ConfigError

RCLError = rclpy_implementation.RCLError
EXIT_CONFIG = 2
EXIT_RUNTIME = 1


class RuntimeFailure(Exception):
    """A node found it cannot go on (e.g. an input stopped coming); the message says why."""


class Finished(Exception):
    """A node has done its work (e.g. the driver emulator's run is over): the process exits 0."""


def _shutdown():
    """rclpy.try_shutdown, quiet when rclpy's signal handler shut the context down meanwhile
    (Ctrl-C during a node's start: try_shutdown checks, then shuts down, and can lose that race)."""
    try:
        rclpy.try_shutdown()
    except RCLError:
        if rclpy.ok():
            raise


def _fail(name: str, message: str, code: int):
    print(f"{name}: error: {message}", file=sys.stderr, flush=True)
    return code


def run(node_class, args=None) -> int:
    """Create node_class() in a fresh context and spin it until shutdown."""
    return run_nodes((node_class,), args)


HELP = ("usage: {name} [--ros-args [-p NAME:=VALUE ...] [--params-file FILE ...] [-r FROM:=TO ...]]\n\n{doc}\n\n"
        "Parameters: `kb_param list|describe NODE` on a running node; config/paper.yaml sets them all.\n")


def _node_name(node_class) -> str:
    return getattr(node_class, "NODE_NAME", None) or node_class.__name__


def run_nodes(node_classes, args=None, name: str | None = None, doc: str | None = None,
              connect: Callable[[list], None] | None = None) -> int:
    """Create every class of node_classes (or factory with a NODE_NAME) in one fresh context,
    hand the nodes to connect (in-process wiring between them), and spin them in one wait set
    until shutdown (a composed process when there are several). Errors name the node; -h or
    --help (before any ROS argument) prints the usage with doc (default: the node's module
    docstring) and exits 0."""
    name = name or _node_name(node_classes[0])
    argv = sys.argv if args is None else args
    if argv[1:argv.index("--ros-args") if "--ros-args" in argv else None] in (["-h"], ["--help"]):
        doc = doc or sys.modules[node_classes[0].__module__].__doc__ or ""
        print(HELP.format(name=name, doc=doc.strip()), end="")
        return 0
    try:
        for path in params_files(argv):
            param_file.load(path)  # a clear error naming the file, before rcl's own parser
    except ConfigError as err:
        return _fail(name, str(err), EXIT_CONFIG)
    try:
        rclpy.init(args=args)
    except Exception as err:  # rcl reports a malformed --params-file here  # noqa: BLE001
        return _fail(name, f"cannot start: {err}".replace("\n", " "), EXIT_CONFIG)
    stray = remove_ros_args(argv)[1:]
    if stray:  # e.g. `--duration 5`: a node would otherwise run with the value it did not get
        _shutdown()
        return _fail(name, f"unexpected argument(s) {' '.join(stray)}: a node takes ROS arguments only "
                     "(--ros-args -p NAME:=VALUE, --params-file FILE)", EXIT_CONFIG)
    nodes = []
    try:
        for node_class in node_classes:
            name = _node_name(node_class)
            nodes.append(node_class())
            nodes.extend(getattr(nodes[-1], "companions", ()))  # nodes it built, spun with it
        if connect is not None:
            connect(nodes)
        realtime.prepare(nodes)
        lean.spin(nodes)
        return 0
    except ConfigError as err:
        return _fail(name, str(err), EXIT_CONFIG)
    except (KeyboardInterrupt, ExternalShutdownException, Finished):
        return 0
    except RuntimeFailure as err:
        return _fail(getattr(err, "node_name", name), str(err), EXIT_RUNTIME)
    except Exception as err:  # noqa: BLE001 - one line, not a traceback; KB_DEBUG=1 shows it
        if not rclpy.ok():
            return 0  # a callback publishing while Ctrl-C / SIGTERM shuts the context down
        if os.environ.get("KB_DEBUG"):
            traceback.print_exc()
        return _fail(getattr(err, "node_name", name), f"internal error: {type(err).__name__}: {err}", EXIT_RUNTIME)
    finally:
        for node in nodes:
            node.destroy_node()
        _shutdown()
