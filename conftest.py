"""The suite's test tiers, and fixtures for tests that start real nodes (helpers: testing/node_procs.py).

Every test carries exactly one tier marker (pytest.ini): `unit`, `process` or `soak`; collection
fails naming any test that has none or more than one. Each tier has its own time limit.
"""
from __future__ import annotations

import contextlib
import os
import signal

import pytest

from kb_common.lockstep import SECRET_ENV
from kb_common.publishers import SUITE_PIDS_ENV
from node_procs import Procs, next_domain
from simd_shift import other_cpu

TIERS = ("unit", "process", "soak")
LIMIT_S = {"unit": 120, "process": 600, "soak": 1800}  # pytest-timeout, per test


def tier_of(item) -> str | None:
    tiers = [m.name for m in item.iter_markers() if m.name in TIERS]
    return tiers[0] if len(tiers) == 1 else None


def pytest_report_header(config):
    """Which of numpy's SIMD paths this run takes: the `simd` tests' results depend on it."""
    from numpy._core._multiarray_umath import __cpu_features__  # numpy's own runtime dispatch table
    on = "on" if __cpu_features__.get("AVX512F") else "off"
    return f"numpy AVX-512 kernels: {on} (NPY_DISABLE_CPU_FEATURES={os.environ.get('NPY_DISABLE_CPU_FEATURES', '')!r})"


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    wrong = [f"{item.nodeid}: {[m.name for m in item.iter_markers() if m.name in TIERS] or 'no tier'}"
             for item in items if tier_of(item) is None]
    if wrong:
        raise pytest.UsageError("every test needs exactly one tier marker (unit, process, soak; see pytest.ini):\n  "
                                + "\n  ".join(wrong))
    for item in items:
        if item.get_closest_marker("timeout") is None:
            item.add_marker(pytest.mark.timeout(LIMIT_S[tier_of(item)]))
        if shares_a_module_fixture(item):  # one worker builds it once (pytest-xdist --dist loadgroup)
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))


def shares_a_module_fixture(item) -> bool:
    """Whether the test uses a module- or wider-scoped fixture of the suite's own (a pipeline, a
    cluster, a bag): the module's tests then run on one worker; any other test goes to whichever
    worker is free."""
    info = getattr(item, "_fixtureinfo", None)
    return info is not None and any(d.scope in ("module", "package") and d.baseid
                                    for defs in info.name2fixturedefs.values() for d in defs)


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    report = yield
    if report.failed and "from pytest-timeout" in report.longreprtext:
        limit = item.get_closest_marker("timeout").args[0]
        report.sections.append(("timeout", f"{item.nodeid} ran past its {tier_of(item)} tier's limit of {limit} s"))
    return report


@pytest.fixture(autouse=True)
def _simd_shift(request):
    """KB_SIMD_SHIFT_ULPS=N: the `simd` tests run with numpy's transcendental functions N ulp off
    (testing/simd_shift.py), as another CPU's SIMD kernels could give them."""
    ulps = int(os.environ.get("KB_SIMD_SHIFT_ULPS", "0"))
    if not ulps or request.node.get_closest_marker("simd") is None:
        yield
        return
    with other_cpu(ulps):
        yield


@pytest.fixture
def ros_env(monkeypatch):
    """An environment with a domain of its own, localhost discovery; also set in os.environ."""
    domain = next_domain()
    for key in (SECRET_ENV, SUITE_PIDS_ENV):  # a run's own (kb_run sets them for its nodes)
        monkeypatch.delenv(key, raising=False)
    monkeypatch.setenv("ROS_DOMAIN_ID", domain)
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return dict(os.environ)


@pytest.fixture
def procs(ros_env):
    p = Procs(ros_env)
    yield p
    p.end_all()


@pytest.fixture
def group_ended():
    """Call with a process-group leader's PID: the group (a tool and its workers, started with
    start_new_session) is ended at teardown, even when the test fails."""
    groups = []
    yield groups.append
    for pgid in groups:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(pgid, signal.SIGKILL)
