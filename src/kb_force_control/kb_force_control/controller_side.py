"""kb_controller_side: the controller side (force_filter, force_reference,
adaptive_force_controller) in one process, spun in one wait set.

    kb_controller_side --ros-args --params-file SCENARIO.yaml -p realtime:=true [-p NAME:=VALUE ...]

The same three nodes, parameters, topics and services as their separate processes; the filtered
force and the reference reach the controller inside one participant, without a process switch
per hop, which is what a 1 kHz wall-clock loop against a robot driver needs on a small machine
(docs/HARDWARE.md). `-p NAME:=VALUE` sets NAME on each of the three that declares it; a name none
of them declares is refused. Exit statuses as every node's (kb_common.node_main).
"""
from __future__ import annotations

import sys

from kb_common import node_main, params
from kb_force_control.config import CONTROLLER_PARAMS, FILTER_PARAMS, REFERENCE_PARAMS
from kb_force_control.controller_node import AdaptiveForceControllerNode
from kb_force_control.filter_node import ForceFilterNode
from kb_force_control.reference_node import ForceReferenceNode

NAME = "kb_controller_side"
NODES = (ForceFilterNode, ForceReferenceNode, AdaptiveForceControllerNode)  # the controller last: its inputs first


def main(args=None):
    params.share_command_line(p.name for specs in (FILTER_PARAMS, REFERENCE_PARAMS, CONTROLLER_PARAMS) for p in specs)
    sys.exit(node_main.run_nodes(NODES, args, name=NAME, doc=__doc__))


if __name__ == "__main__":
    main()
