"""kb_controller_side: the controller side (force_filter, force_reference,
adaptive_force_controller) in one process, wired in process, spun in one wait set.

    kb_controller_side --ros-args --params-file SCENARIO.yaml -p realtime:=true [-p NAME:=VALUE ...]

The same three nodes, parameters and services as their separate processes. The process takes
only the robot's messages (joint states, the raw wrench, the tracker) and publishes the command:
the filter hands F̂, dF̂/dt of each period to the controller by a call, and the controller asks
the reference for Fd, Ḟd, F̈d of the period it computes, with no DDS message in between, which is
what a 1 kHz wall-clock loop against a robot driver needs on a small machine (docs/HARDWARE.md).
The filter's and the reference's topics still go out for a recorder: in real time only while
they have a subscriber. A filter that stops (no valid force reading for `max_coast` periods)
latches the controller's safe stop, which the process goes on commanding. `-p NAME:=VALUE` sets
NAME on each of the three that declares it; a name none of them declares is refused. Exit
statuses as every node's (kb_common.node_main).
"""
from __future__ import annotations

import functools
import sys

from kb_common import node_main, params
from kb_force_control.config import CONTROLLER_PARAMS, FILTER_PARAMS, REFERENCE_PARAMS
from kb_force_control.controller_node import AdaptiveForceControllerNode
from kb_force_control.filter_node import ForceFilterNode
from kb_force_control.reference_node import ForceReferenceNode

NAME = "kb_controller_side"


def in_process(node_class):
    """A factory of node_class built for the in-process wiring (named as the node, for errors)."""
    factory = functools.partial(node_class, in_process=True)
    factory.NODE_NAME = node_class.NODE_NAME
    return factory


NODES = tuple(map(in_process, (ForceFilterNode, ForceReferenceNode, AdaptiveForceControllerNode)))


def connect(nodes):
    """The filter's outputs and faults to the controller, the controller's reference to the reference node."""
    force_filter, reference, controller = nodes
    force_filter.deliver, force_filter.on_fault = controller.take_force, controller.filter_fault
    controller.reference_at = reference.at


def main(args=None):
    params.share_command_line(p.name for specs in (FILTER_PARAMS, REFERENCE_PARAMS, CONTROLLER_PARAMS) for p in specs)
    sys.exit(node_main.run_nodes(NODES, args, name=NAME, doc=__doc__, connect=connect))


if __name__ == "__main__":
    main()
