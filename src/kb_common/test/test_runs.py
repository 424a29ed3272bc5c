"""kb_common.runs: a block's state for any single-run class (stack, take, where), and the kernels'
branches."""
from collections import deque
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pytest

from kb_common import runs

pytestmark = pytest.mark.unit


@dataclass(frozen=True)
class Steps:
    levels: tuple
    hold: float

    def __post_init__(self):
        if not self.hold > 0:
            raise ValueError("hold > 0")


class State(NamedTuple):
    x: float
    v: np.ndarray
    mode: str


def test_stack_take_and_where_keep_the_run_axis_last():
    block = runs.stack([State(float(i), np.array([i, 10 * i]), "a") for i in range(4)])
    assert block.x.shape == (4,) and block.v.shape == (2, 4) and block.mode == "a"
    two = runs.take(block, [3, 1])
    assert two.x.tolist() == [3.0, 1.0] and two.v.tolist() == [[3, 1], [30, 10]]
    mixed = runs.where(np.array([True, False]), two._replace(x=two.x * 0, v=two.v * 0), two)
    assert mixed.x.tolist() == [0.0, 1.0] and mixed.v.tolist() == [[0, 1], [0, 10]]


def test_a_block_of_two_str_settings_is_refused_naming_the_field():
    with pytest.raises(ValueError, match="a batch holds runs of one mode"):
        runs.stack([State(0.0, np.zeros(2), "a"), State(0.0, np.zeros(2), "b")])


def test_a_stacked_dataclass_skips_its_checks_and_keeps_its_methods():
    steps = runs.stack([Steps((1.0, 2.0), 0.1 * (i + 1)) for i in range(3)])
    assert steps.levels.shape == (2, 3) and steps.hold.tolist() == pytest.approx([0.1, 0.2, 0.3])


def test_select_and_clip_branch_for_one_run_and_for_runs():
    assert runs.select(True, 1.0, 2.0) == 1.0 and runs.clip(5.0, 0.0, 1.0) == 1.0
    assert np.isnan(runs.clip(float("nan"), 0.0, 1.0))
    assert runs.select(np.array([True, False]), 1.0, 2.0).tolist() == [1.0, 2.0]
    assert runs.clip(np.array([-1.0, np.nan, 3.0]), 0.0, 1.0).tolist()[::2] == [0.0, 1.0]


@dataclass(frozen=True)
class Signals(runs.Rows):
    p: np.ndarray  # (N, 3): the run axis first


class Inner(runs.Runs):
    def __init__(self):
        self.x = np.arange(3.0)


class Block(runs.Runs):
    def __init__(self):
        self.rows = np.arange(6.0).reshape(3, 2)  # (N, 2)
        self.names = ["a", "b", "c"]
        self.state = runs.stack([State(float(i), np.array([i, 10 * i]), "a") for i in range(3)])  # (2, N)
        self.signals = Signals(np.arange(9.0).reshape(3, 3))
        self.delay = deque([np.arange(3.0), np.arange(3.0) + 10])
        self.last = (0.5, np.arange(3.0))
        self.inner = Inner()
        self.period, self.model, self.pending = 0.001, object(), None


def test_keep_keeps_the_runs_of_every_attribute_on_its_run_axis():
    block = Block()
    model = block.model
    block.keep([2, 0])
    assert block.rows.tolist() == [[4.0, 5.0], [0.0, 1.0]] and block.names == ["c", "a"]
    assert block.state.x.tolist() == [2.0, 0.0] and block.state.v.tolist() == [[2, 0], [20, 0]]
    assert block.signals.p.tolist() == [[6.0, 7.0, 8.0], [0.0, 1.0, 2.0]]
    assert block.signals.take([1]).p.tolist() == [[0.0, 1.0, 2.0]]
    assert [d.tolist() for d in block.delay] == [[2.0, 0.0], [12.0, 10.0]]
    assert block.last[0] == 0.5 and block.last[1].tolist() == [2.0, 0.0] and block.inner.x.tolist() == [2.0, 0.0]
    assert block.period == 0.001 and block.model is model and block.pending is None



def test_runs_last_and_every_for_one_run_and_for_runs():
    rows = runs.runs_last(Signals(np.arange(6.0).reshape(2, 3)))
    assert rows.p.shape == (3, 2) and rows.p[2].tolist() == [2.0, 5.0]
    assert runs.every(True) and not runs.every(np.array([True, False])) and runs.every(np.array([True, True]))
