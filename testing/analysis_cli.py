"""kb_bag_analyze run from tests as a user runs it: its own process, matplotlib's file backend."""
from __future__ import annotations

import os
import subprocess
import sys

from node_procs import BIN, ROOT

SRC = ROOT / "src" / "kb_analysis"  # the package's source, when it is not installed yet


def cli(*args: str) -> subprocess.CompletedProcess:
    script = BIN / "kb_bag_analyze"
    cmd = [str(script)] if script.exists() else [sys.executable, "-m", "kb_analysis.cli"]
    env = dict(os.environ, MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run(cmd + list(args), capture_output=True, text=True, timeout=120, env=env)
