"""`kb_bag analyze` and `kb_bag recover`: the existing tools under ros2 bag's names. They are run
as their own executables (beside this one), not imported: kb_bringup, which has kb_bag_recover,
imports kb_ros2cli, and a package must not depend on one that depends on it."""
from __future__ import annotations

import os
import sys
from pathlib import Path


def add_arguments(parser):
    parser.add_argument("rest", nargs="*", metavar="ARGS", help="the tool's own arguments (see its --help)")


def exec_tool(name: str, argv) -> int:
    path = Path(sys.executable).parent / name  # console scripts sit beside the environment's python
    if not path.is_file():
        print(f"kb_bag: error: {name} is not installed beside kb_bag ({path.parent})", file=sys.stderr)
        return 1
    os.execv(path, [str(path), *argv])
    return 1  # not reached
