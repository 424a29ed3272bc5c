"""Imports run one way, down (DEVELOPING.md), in every package's code and tests: read from the
files' import statements, so a test here imports none of the packages it checks. The algorithm
packages import rclpy only in their nodes: a module named `*_node.py` or a console script's own."""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

pytestmark = pytest.mark.unit

SRC = Path(__file__).resolve().parents[2]
LAYERS = (  # bottom first; a package imports only packages of the layers below its own
    ("d2m2_description", "kb_common"),
    ("kb_tissue_sim", "kb_force_control"),  # the simulated world, the controller side: never each other
    ("kb_suite", "kb_analysis", "kb_ros2cli"),
    ("kb_bringup",),
    ("kb_experiments",),
)
LAYER = {pkg: i for i, layer in enumerate(LAYERS) for pkg in layer}
ALGORITHMS = ("d2m2_description", "kb_tissue_sim", "kb_force_control", "kb_suite")


def files(pkg: str):
    return [f for f in (SRC / pkg).rglob("*.py") if ".egg-info" not in str(f) and "build" not in f.parts]


def imported(path: Path) -> set[str]:
    """The top-level names of the modules a file imports (absolute imports only)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module.split(".")[0])
    return out


def test_every_package_of_src_has_a_layer():
    assert sorted(p.name for p in SRC.iterdir() if (p / "setup.py").exists()) == sorted(LAYER)


@pytest.mark.parametrize("pkg", sorted(LAYER))
def test_a_package_and_its_tests_import_only_the_layers_below(pkg):
    wrong = [f"{f.relative_to(SRC)} imports {other}" for f in files(pkg) for other in sorted(imported(f))
             if other in LAYER and other != pkg and LAYER[other] >= LAYER[pkg]]
    assert wrong == []


@pytest.mark.parametrize("pkg", ALGORITHMS)
def test_rclpy_only_in_the_nodes_of_an_algorithm_package(pkg):
    scripts = set(re.findall(rf"= {pkg}\.(\w+):main", (SRC / pkg / "setup.py").read_text()))
    wrong = [str(f.relative_to(SRC)) for f in files(pkg) if "test" not in f.parts and "rclpy" in imported(f)
             and not f.name.endswith("_node.py") and f.stem not in scripts]
    assert wrong == []
