"""kb_param load and kb_lifecycle nodes/list against a ros2run-started controller."""
from __future__ import annotations

import pytest
import yaml

from cli_calls import error, ok, parallel, settled

pytestmark = pytest.mark.process

CTRL = "adaptive_force_controller"


def test_param_load_sets_live_names_what_was_refused_and_lifecycle_lists(procs, tmp_path):
    procs.node("ros2run", "kb_force_control", CTRL)
    assert "k" in ok(procs.run("kb_param", "list", CTRL, "--timeout", "20")).split()
    good, bad, dump = tmp_path / "good.yaml", tmp_path / "bad.yaml", tmp_path / "dump.yaml"
    good.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"k": 0.7, "offset": 9.0}},  # offset: not its
                                    CTRL: {"ros__parameters": {"L3": 2, "control_rate": 1000}}}))  # read-only, unchanged
    bad.write_text(yaml.safe_dump({CTRL: {"ros__parameters": {"a": -1.0, "L1": 0.5, "k_typo": 1.0}}}))
    (tmp_path / "broken.yaml").write_text("{" + CTRL + ": [")

    loaded = ok(procs.run("kb_param", "load", CTRL, good))
    assert "Set parameter k successful" in loaded and "Set parameter L3 successful" in loaded
    assert "Parameter control_rate unchanged" in loaded and "offset" not in loaded
    refused = error(procs.run("kb_param", "load", "/" + CTRL, bad), f"/{CTRL} refused 2 parameter(s) of {bad}",
                    "a=-1.0", "k_typo: no such parameter")
    assert "L1" not in refused
    k, l1, l3, a = parallel(procs, ["kb_param", "get", CTRL, "k", "--hide-type"], ["kb_param", "get", CTRL, "L1",
                            "--hide-type"], ["kb_param", "get", CTRL, "L3", "--hide-type"],
                            ["kb_param", "get", CTRL, "a", "--hide-type"])
    assert (ok(k), ok(l1), ok(l3)) == ("0.7\n", "0.5\n", "2.0\n") and float(ok(a)) > 0  # set live; a kept

    # a dump loads back unchanged (its read-only values equal the node's); files that are not one
    ok(procs.run("kb_param", "dump", CTRL, "--output", dump))
    again, broken, other = parallel(procs, ["kb_param", "load", CTRL, str(dump)],
                                    ["kb_param", "load", CTRL, str(tmp_path / "broken.yaml")],
                                    ["kb_param", "load", "force_filter", str(bad), "--timeout", "1"])
    assert all(line.endswith("unchanged") for line in ok(again).splitlines())
    error(broken, "is not valid YAML")
    error(other, "node /force_filter does not answer")

    transitions, plain = parallel(procs, ["kb_lifecycle", "list", CTRL], ["kb_lifecycle", "list", "nobody", "--timeout", "1"])
    nodes, = settled(procs, (["kb_lifecycle", "nodes", "--wait", "3.5"], lambda out: f"/{CTRL}" in out.split(),
                             f"/{CTRL} listed"))
    assert ok(nodes).split() == [f"/{CTRL}"]
    assert "- deactivate [4]\n\tStart: active\n\tGoal: deactivating" in ok(transitions)  # autostart: active
    error(plain, "does not answer", "the managed nodes are force_filter, adaptive_force_controller")


def test_a_refusal_for_an_undeclared_parameter_names_it():
    """rclpy's reason names no parameter ("Invalid access to undeclared parameter(s): []")."""
    from rclpy.exceptions import ParameterNotDeclaredException

    from kb_ros2cli.api.param_client import refusal
    assert refusal("k_typo", str(ParameterNotDeclaredException([]))) == "the node has no parameter k_typo"
    assert refusal("k", "k=-1.0 is outside [0.0, 10.0]") == "k=-1.0 is outside [0.0, 10.0]"
