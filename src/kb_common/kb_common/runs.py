"""Many runs as one object: the state layout of the batched engine, for any single-run class.

A kernel (an update's arithmetic, written once) takes a state and settings object whose numeric
fields are floats and small arrays for one run, or the same fields with a trailing run axis N
for N runs: a float becomes (N,), a (3,) vector (3, N), a (3, 3) matrix (3, 3, N). With the run
axis last, the kernel's plain operators, its unpacking (`a, b, c = theta`) and numpy's
broadcasting work on both, and a run mask (N,) broadcasts against every field as it is.

    stack(items)              the runs' single objects -> one object of N runs
    kind(obj)                 what stack needs equal in every run: the class, the str and bool fields
    take(obj, idx)            only the runs idx, in that order
    where(mask, new, old)     new for the runs of mask, old for the others (the runs not active)

str and bool fields are a stack's structure (kind): equal in every run, they stay single values
(a block of runs that differ holds one stack per kind: kb_common.variants).
select and clip are the kernels' branches, a Python branch on one run and numpy's on N; matvec
and dot their products, numpy's @ on one run (its cost on a 3-vector is half einsum's).

The batched engine's signals between the parts (a pose, a force, a wrench) are (N, k) rows, the
run axis first: runs_last gives a kernel their (k, N) view, and a class with RUN_AXIS = 0 holds
such rows (take keeps them so). every(condition) is the kernels' early exit. Runs is the base of
a batch object: its keep(idx) keeps the runs idx in every attribute.
"""
from __future__ import annotations

import dataclasses
from collections import deque

import numpy as np


def _fields(kind) -> tuple:
    if dataclasses.is_dataclass(kind):
        return tuple(f.name for f in dataclasses.fields(kind))
    return kind._fields  # a NamedTuple


def _build(kind, values: dict):
    """An object of kind with these field values, without its constructor's checks (each run's
    object passed them; the stacked arrays would not)."""
    if not dataclasses.is_dataclass(kind):
        return kind(**values)
    obj = object.__new__(kind)
    for name, value in values.items():
        object.__setattr__(obj, name, value)
    return obj


def _single(value) -> bool:
    return value is None or isinstance(value, (str, bool, np.bool_))


def kind(obj) -> tuple:
    """What the runs stacked together must share: obj's class and its str and bool field values
    (kb_common.variants splits a block's runs by it)."""
    kind_ = type(obj)
    return (kind_, *((name, v) for name in _fields(kind_) for v in (getattr(obj, name),) if _single(v)))


def stack(items: list):
    """One object of the items' class, each numeric field the runs' values on a trailing run axis;
    ValueError naming a str or bool field whose value differs between the runs."""
    kind = type(items[0])
    values = {}
    for name in _fields(kind):
        column = [getattr(x, name) for x in items]
        if _single(column[0]):
            if any(c != column[0] for c in column):
                raise ValueError(f"a batch holds runs of one {name}, got {sorted(set(map(str, column)))}")
            values[name] = column[0]
        else:
            values[name] = np.stack([np.asarray(c) for c in column], axis=-1)
    return _build(kind, values)


def take(obj, idx):
    """obj with only the runs idx, in that order (on its class's RUN_AXIS, the last by default)."""
    idx = np.asarray(idx, int)
    kind = type(obj)
    axis = getattr(kind, "RUN_AXIS", -1)
    return _build(kind, {name: v if _single(v) else np.take(v, idx, axis)
                         for name in _fields(kind) for v in (getattr(obj, name),)})


def where(mask: np.ndarray, new, old):
    """new's fields for the runs of mask (N,), old's for the others."""
    kind = type(new)
    return _build(kind, {name: n if _single(n) else np.where(mask, n, getattr(old, name))
                         for name in _fields(kind) for n in (getattr(new, name),)})


def every(condition) -> bool:
    """Whether condition holds for the one run (a bool) or for every one of N ((N,) bool)."""
    return condition.all() if isinstance(condition, np.ndarray) else condition


def runs_last(obj):
    """A dataclass or NamedTuple of (N, …) rows as the kernels take N runs: each array's run axis
    moved last (views; other fields as they are)."""
    kind = type(obj)
    return _build(kind, {name: np.moveaxis(v, 0, -1) if isinstance(v, np.ndarray) else v
                         for name in _fields(kind) for v in (getattr(obj, name),)})


def select(condition, a, b):
    """a where condition holds, else b: a Python branch for one run (bool), np.where for N."""
    if isinstance(condition, np.ndarray) and condition.ndim:
        return np.where(condition, a, b)
    return a if condition else b


def pick(items, k):
    """items[k] of one run (k a whole float or int) or, for N runs, each run's own: items (K, N), k (N,)."""
    if isinstance(k, np.ndarray):
        return items[k.astype(int), np.arange(len(k))]
    return items[int(k)]


def clip(x, lo, hi):
    """x within [lo, hi] (nan stays nan): min/max on floats, numpy's on arrays."""
    if isinstance(x, float) and isinstance(lo, float) and isinstance(hi, float):
        return min(max(x, lo), hi)
    return np.minimum(np.maximum(x, lo), hi)


def matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A·x for one run (A (n, n), x (n,)) or for each of N (A (n, n, N), x (n, N))."""
    return A @ x if A.ndim == 2 else np.einsum("ij...,j...->i...", A, x)


def dot(a: np.ndarray, b: np.ndarray):
    """a·b for one run ((n,) each) or for each of N ((n, N) each)."""
    return a @ b if a.ndim == 1 else np.einsum("i...,i...->...", a, b)


class Rows:
    """The base of a batch's signals of N rows (a dataclass, the run axis first): take(idx)."""
    RUN_AXIS = 0

    def take(self, idx):
        return take(self, idx)


class Runs:
    """The base of a batch object: keep(idx) keeps only the runs idx, in that order, in each of its
    attributes (kept())."""

    def keep(self, idx):
        idx = np.asarray(idx, int)
        for name, value in vars(self).items():
            setattr(self, name, kept(value, idx))


def kept(value, idx):
    """The runs idx of a batch object's attribute: a nested batch object (Runs, variants.Variants:
    anything with keep) keeps them itself; an array its
    rows (the run axis first); a list or deque one item a run, or one item of rows each (a delay
    line); a plain tuple item by item; a stacked state or settings object through take; anything
    else (a model, a period, a flag) is the block's and stays."""
    if hasattr(type(value), "keep"):
        value.keep(idx)
        return value
    if isinstance(value, np.ndarray):
        return value[idx] if value.ndim else value
    if isinstance(value, list):
        return [value[i] for i in idx]
    if isinstance(value, deque):
        return deque(kept(x, idx) for x in value)
    if type(value) is tuple:
        return tuple(kept(x, idx) for x in value)
    if dataclasses.is_dataclass(value) or (isinstance(value, tuple) and hasattr(value, "_fields")):
        return take(value, idx)
    return value
