"""What a run of the node pipeline starts from: its ROS environment, its bag's path, the runner's
parameter overrides (every node's run_id, the plant's start and flow control) and each node's
command line."""
from __future__ import annotations

import os
import shutil
from datetime import datetime
from pathlib import Path

import yaml

from kb_bringup.bag_dir import refuse_non_bag
from kb_bringup.processes import executable
from kb_suite.scenario import Plan
from kb_suite.suite import NODES
from kb_common.spec import ConfigError

BAGS_DIR = Path("bags")  # the default bags' directory, in the directory kb_run runs in
RECORD_WINDOW = 200  # periods the recorder may fall behind before the plant waits for it (< LOOP_DEPTH)


def ros_environment() -> dict:
    """The environment of the run: the caller's ROS_DOMAIN_ID, or one of our own; localhost only."""
    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(10 + os.getpid() % 90))
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.update({k: env[k] for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")})
    return env


def bag_path(args, plan: Plan) -> Path:
    if args.bag is None:
        stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
        path = BAGS_DIR / f"{plan.scenario.stem}_{plan.controller}_{stamp}"
    else:
        path = args.bag
    if path.exists() or path.is_symlink():
        if not args.overwrite:
            raise ConfigError(f"bag {path} exists (use --overwrite or another --bag)")
        refuse_non_bag(path)
        shutil.rmtree(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:  # e.g. a file where the bag's parent directory should be
        raise ConfigError(f"cannot make the bag's directory {path.parent}: {err.strerror}") from None
    return path


def write_overrides(plan: Plan, path: Path, run_id: str) -> Path:
    """The runner's own settings as a parameter file read after the scenario's: every node's run_id,
    and the plant's start and flow control (kb_common.lockstep).

    (A node's own section in a file wins over `-p`, which rcl applies to every node as `/**`.)
    """
    sections = {n.name: {"ros__parameters": {**plan.overrides.get(n.name, {}), "run_id": run_id}} for n in NODES}
    sections["d2m2_plant"]["ros__parameters"].update(
        wait_for_nodes=",".join([n.name for n in NODES[1:]] + ["kb_recorder"]),
        record_window=0 if plan.realtime else RECORD_WINDOW)
    path.write_text(yaml.safe_dump(sections, sort_keys=True), encoding="utf-8")
    return path


def security_args(name: str) -> list[str]:
    """With DDS security on (ROS_SECURITY_ENABLE=true, passed on to every node with the rest of the
    environment), each process runs in its own enclave, /kb/NAME, of ROS_SECURITY_KEYSTORE
    (docs/SECURITY.md)."""
    return ["--enclave", f"/kb/{name}"] if os.environ.get("ROS_SECURITY_ENABLE") == "true" else []


def node_argv(name: str, plan: Plan, overrides: Path) -> list[str]:
    return [executable(name), "--ros-args", "--params-file", str(plan.scenario), "--params-file", str(overrides),
            *security_args(name)]
