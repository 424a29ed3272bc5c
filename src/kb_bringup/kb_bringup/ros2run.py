"""ros2run: `ros2 run` for this suite (the ros2 CLI is not on PyPI).

    ros2run PACKAGE EXECUTABLE [ARGS...]   run a node of PACKAGE (ARGS as for the node, e.g. --ros-args ...)
    ros2run PACKAGE                        list PACKAGE's executables
"""
from __future__ import annotations

import json
import os
import sys
from importlib.metadata import PackageNotFoundError, distribution, distributions
from pathlib import Path

from kb_bringup.processes import executable


def executables(package: str) -> list[str]:
    """Console scripts of an installed ROS package of this environment."""
    try:
        dist = distribution(package)
    except PackageNotFoundError:
        raise LookupError(f"package '{package}' not found; packages: {', '.join(ros_packages())}") from None
    return sorted(ep.name for ep in dist.entry_points if ep.group == "console_scripts")


def ros_packages() -> list[str]:
    """Installed Python distributions that are ROS packages with executables.

    A ROS package installs share/<name>/package.xml; an editable install (pip install -e, as
    `make venv` does) instead has package.xml in its source folder.
    """
    found = set()
    for dist in distributions():
        name = dist.metadata["Name"]
        if not any(ep.group == "console_scripts" for ep in dist.entry_points):
            continue
        if any(str(f).endswith(f"share/{name}/package.xml") for f in dist.files or ()) or _source_has_package_xml(dist):
            found.add(name)
    return sorted(found)


def _source_has_package_xml(dist) -> bool:
    url = json.loads(dist.read_text("direct_url.json") or "{}").get("url", "")
    return url.startswith("file://") and (Path(url[len("file://"):]) / "package.xml").is_file()


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__.strip())
        return 0 if argv else 2
    try:
        names = executables(argv[0])
    except LookupError as err:
        print(f"ros2run: error: {err}", file=sys.stderr)
        return 2
    if len(argv) == 1:
        print("\n".join(f"{argv[0]} {n}" for n in names))
        return 0
    if argv[1] not in names:
        print(f"ros2run: error: no executable '{argv[1]}' in package '{argv[0]}' (has: {', '.join(names) or 'none'})",
              file=sys.stderr)
        return 2
    path = executable(argv[1])
    os.execv(path, [path, *argv[2:]])


if __name__ == "__main__":
    sys.exit(main())
