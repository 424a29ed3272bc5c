"""What kb_run --overwrite may replace: a bag as a run writes it, and nothing else."""
from __future__ import annotations

from pathlib import Path

import yaml

from kb_common.spec import ConfigError

PIDS_FILE = "suite_pids"  # the run's processes, for the watch of unnamed publishers (kb_common.publishers)
LOG_FILES = ("*.log", "run_overrides.yaml", PIDS_FILE)  # what a run leaves in BAG/logs/


def _storage_name(path: Path, name: str) -> bool:
    """A storage file of the bag at path, named as rosbag2 and rosbags name them."""
    stem, _, suffix = name.partition(".")
    split = stem[len(path.name) + 1:]
    return (suffix in ("mcap", "db3", "db3-shm", "db3-wal")
            and (stem == path.name or (stem.startswith(path.name + "_") and split.isdigit())))


def _not_bag(path: Path) -> list[str]:
    """What in directory path is not part of a bag (storage files named after it, a rosbag2
    metadata.yaml, logs/ of node logs); ["no storage file"] if it holds none."""
    other, storage = [], 0
    for p in sorted(path.iterdir()):
        if p.is_file() and not p.is_symlink() and _storage_name(path, p.name):
            storage += 1
        elif p.name == "metadata.yaml" and p.is_file() and not p.is_symlink() and _is_bag_metadata(p):
            continue
        elif p.name == "logs" and p.is_dir() and not p.is_symlink() and all(
                f.is_file() and any(f.match(pattern) for pattern in LOG_FILES) for f in p.iterdir()):
            continue
        else:
            other.append(p.name + ("/" if p.is_dir() else ""))
    return other or ([] if storage else ["no storage file"])


def _is_bag_metadata(path: Path) -> bool:
    try:
        meta = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return False
    return isinstance(meta, dict) and "rosbag2_bagfile_information" in meta


def refuse_non_bag(path: Path):
    """--overwrite replaces a bag (what a run writes: its storage files, its metadata.yaml,
    logs/ of node logs) and nothing else: ConfigError for a file, a link or any other directory."""
    if path.is_symlink() or not path.is_dir():
        raise ConfigError(f"--overwrite: {path} is not a bag directory (it is a "
                          f"{'link' if path.is_symlink() else 'file'}); kb_run replaces only a bag")
    other = _not_bag(path)
    if other:
        shown = ", ".join(other[:5]) + (f" and {len(other) - 5} more" if len(other) > 5 else "")
        raise ConfigError(f"--overwrite: {path} is not a bag directory (it holds {shown}); kb_run replaces only "
                          f"a bag: {path.name}.mcap (or .db3), a rosbag2 metadata.yaml and logs/ of node logs")
