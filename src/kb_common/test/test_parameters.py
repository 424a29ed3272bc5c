"""Parameter specs, parameter files and the lock-step synchronizer (no ROS graph needed)."""
import math

import pytest

from kb_common import param_file
from kb_common.spec import ConfigError, Param, resolve
from kb_common.sync import StampSync

pytestmark = pytest.mark.unit

SPECS = (Param("k", 0.5, "gain, s", 0.0, 100.0), Param("L", [0.1, 0.2], "gains", 0.0, 1.0),
         Param("mode", "a", "mode", choices=("a", "b")), Param("n", 3, "count", 1, 10))


def test_resolve_takes_defaults_then_overrides():
    assert resolve(SPECS, {"k": 2.0}) == {"k": 2.0, "L": [0.1, 0.2], "mode": "a", "n": 3}


@pytest.mark.parametrize("overrides, message", [
    ({"k_typo": 1.0}, "unknown parameter.*k_typo"),
    ({"k": -1.0}, r"k=-1.0 is outside \[0.0, 100.0\]"),
    ({"k": math.nan}, "must be finite"),
    ({"k": 1}, "wrong type: expected floating-point"),
    ({"L": [0.1, 2.0]}, "outside"),
    ({"mode": "c"}, "not one of"),
    ({"n": 2.5}, "wrong type: expected integer"),
])
def test_resolve_refuses_bad_values_with_a_reason(overrides, message):
    with pytest.raises(ConfigError, match=message):
        resolve(SPECS, overrides, " (somewhere)")


def write(tmp_path, text):
    path = tmp_path / "params.yaml"
    path.write_text(text)
    return str(path)


def test_param_file_sections_and_wildcard(tmp_path):
    path = write(tmp_path, "/**:\n  ros__parameters:\n    control_rate: 500.0\n"
                           "ctrl:\n  ros__parameters:\n    k: 1.0\n    nested:\n      x: 2\n")
    sections = param_file.load(path)
    assert param_file.own_section(sections, "ctrl") == {"k": 1.0, "nested.x": 2}
    assert param_file.for_node(sections, "ctrl")["control_rate"] == 500.0
    assert param_file.own_section(sections, "other") == {}


@pytest.mark.parametrize("text, message", [
    ("ctrl: [unclosed\n", "is not valid YAML"),
    ("- a\n- b\n", "must map node names"),
    ("ctrl:\n  k: 1.0\n", "must hold exactly 'ros__parameters:'"),
    ("ctrl:\n  ros__parameters: 3\n", "must hold exactly"),
])
def test_malformed_param_files_name_the_file(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError, match=message) as err:
        param_file.load(path)
    assert path in str(err.value)


def _nested(levels: int) -> str:
    """A wildcard section whose one parameter is nested `levels` mappings deep (block style)."""
    return "/**:\n  ros__parameters:\n" + "".join("  " * (i + 2) + f"n{i}:\n" for i in range(levels - 1)) \
        + "  " * (levels + 1) + "x: 1\n"


@pytest.mark.parametrize("text, message", [
    ("ctrl:\n  ros__parameters:\n    k: 0.5\n    a: 1.0\n    k: 99.0\n",
     "line 5: duplicate key 'k' (first at line 3)"),
    ("ctrl:\n  ros__parameters:\n    k: 0.5\nother:\n  ros__parameters: {}\nctrl:\n  ros__parameters:\n    a: 1.0\n",
     "line 6: duplicate key 'ctrl' (first at line 1)"),
    ("ctrl:\n  ros__parameters:\n    gains: {k: 1, k: 2}\n", "line 3: duplicate key 'k' (first at line 3)"),
    (_nested(40), "nested deeper than 32 levels"),
    ("/**:\n  ros__parameters:\n    x: " + "[" * 5000 + "]" * 5000 + "\n", "line 3: nested deeper than 32 levels"),
    ("/**:\n  ros__parameters:\n    x: 1\n" + "# padding\n" * 110_000, "is larger than 1024 KiB"),
])
def test_duplicate_keys_deep_nesting_and_huge_files_are_refused(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        param_file.load(path)
    assert message in str(err.value) and path in str(err.value)


def test_nesting_up_to_the_limit_and_merge_keys_are_read(tmp_path):
    # every node counts: the document's mapping, the section, ros__parameters, each level, the value
    assert param_file.load(write(tmp_path, _nested(param_file.MAX_DEPTH - 3)))["/**"]
    with pytest.raises(ConfigError, match="nested deeper"):
        param_file.load(write(tmp_path, _nested(param_file.MAX_DEPTH - 2)))
    text = "ctrl:\n  ros__parameters:\n    gains: &g {k: 1.0, a: 2.0}\n    more:\n      <<: *g\n      k: 3.0\n"
    assert param_file.load(write(tmp_path, text))["ctrl"] == {"gains.k": 1.0, "gains.a": 2.0, "more.k": 3.0,
                                                              "more.a": 2.0}  # YAML's own override


def test_missing_param_file(tmp_path):
    with pytest.raises(ConfigError, match="cannot read parameter file"):
        param_file.load(str(tmp_path / "nope.yaml"))


def test_cli_overrides():
    assert param_file.cli_overrides(["x", "--ros-args", "-p", "k:=2.0", "--param", "a:=1"]) == {"k": "2.0", "a": "1"}


class Msg:
    def __init__(self, ns):
        self.ns = ns


def make_sync():
    done = []
    sync = StampSync(("a", "b"), lambda ns, m: done.append((ns, m["a"].ns, m["b"].ns)), stamp_of=lambda m: m.ns)
    return sync, done


def test_sync_completes_once_all_inputs_share_a_stamp():
    sync, done = make_sync()
    sync.add("a", Msg(1))
    sync.add("a", Msg(2))
    assert done == []
    sync.add("b", Msg(2))
    assert done == [(2, 2, 2)]
    assert sync.add("b", Msg(1)) is False and sync.stale == 1  # older than the completed stamp


def test_sync_refuses_a_duplicate():
    sync, done = make_sync()
    assert sync.add("a", Msg(5)) is True
    assert sync.add("a", Msg(5)) is False
    assert sync.stale == 1 and sync.pending(5) == {"a"}


def test_a_refused_value_is_quoted_in_at_most_80_characters():
    """A 5 MB string parameter was refused with all 5 MB in the reason."""
    from kb_common.spec import QUOTE_CHARS
    profile = Param("profile", "multisine", "Fd(t)", choices=("multisine", "steps"))
    reason = profile.problem("x" * 5_000_000)
    assert reason.startswith("profile='xxx") and "... (5000002 characters) is not one of ['multisine', 'steps']" \
        in reason and len(reason) < 2 * QUOTE_CHARS
    assert Param("offset", 3.0, "N", -100.0, 100.0).problem(1e3) == "offset=1000.0 is outside [-100.0, 100.0]"
