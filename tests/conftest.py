"""Shared fixtures and helpers for the quadsmc test suite.

The expensive objects (the 40 s paper run, compiled-kernel warm-up) are session-scoped so
every test module reuses them; each module builds its own specialised runs with
module-scoped fixtures.
"""

from __future__ import annotations

import contextlib
import io
import os

import numpy as np
import pytest

import quadsmc

CHANNELS = ("roll", "pitch", "yaw", "altitude")
ATTITUDE = ("roll", "pitch", "yaw")

#: Overrides that switch off every disturbance of the paper scenario: the three rate_sine
#: uncertainties of eq. (62) (entries 0..2) and d_z of eq. (63) (entry 3).
NO_DISTURBANCE = tuple(f"disturbance.{i}.amplitude=0" for i in range(4))
#: Overrides that hold every reference of the paper scenario at zero.
NO_REFERENCE = tuple(f"reference.{i}.amplitude=0" for i in range(3))
#: A plant mass off the design's 0.65 kg, for comparing two code paths over a whole run:
#: the paper scenario starts in exact hover balance with sigma_z = 0, where sgn() is
#: decided by the last bit of the vertical acceleration, which two correct paths round
#: differently (0 and -3e-19 after one step, measured with strict IEEE kernels; 1e-7 apart
#: two steps later). Off balance the comparison is well-posed and exercises every term.
OFF_BALANCE_MASS = "plant.mass=0.66"


#: Set to 1 to run the tests marked ``slow`` too (`.ci/run` and the mutation harness do):
#: each compiles a kernel specialisation no other test needs or runs a whole CLI study.
SLOW = os.environ.get("QUADSMC_TEST_SLOW") == "1"


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "slow: opt-in (QUADSMC_TEST_SLOW=1): a compile or a whole study of its own"
    )


def pytest_collection_modifyitems(config, items):
    if SLOW:
        return
    skip = pytest.mark.skip(reason="slow: QUADSMC_TEST_SLOW=1 runs it (CI does)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


def paper(*overrides):
    """The paper scenario with ``FIELD=VALUE`` overrides."""
    return quadsmc.load_scenario("paper", list(overrides))


def run_cli(argv):
    """Run ``quadsmc.cli.main(argv)`` in-process; returns (exit code, stdout, stderr)."""
    from quadsmc.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(list(argv))
    return rc, out.getvalue(), err.getvalue()


def first_time(t, mask):
    """First time at which ``mask`` holds, or ``None`` when it never does."""
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if idx.size else None


def window(result, t0, t1):
    """Boolean mask of the saved samples in [t0, t1]."""
    return (result.t >= t0 - 1e-12) & (result.t <= t1 + 1e-12)


@pytest.fixture(scope="session")
def paper_result():
    """The paper scenario as shipped (measured acceleration, dt = 1e-3, 40 s)."""
    r = quadsmc.simulate(paper())
    assert r.status == "ok", r.message
    return r


def load_tool(name):
    """The module ``tools/<name>.py`` (the project's tools are scripts, not a package)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "tools" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def chromium_or_skip(exe):
    """``exe`` (a Chromium found on PATH, or None) when the browser tests can run; else a
    skip, or a failure under ``QUADSMC_REQUIRE_BROWSER=1`` (CI, which installs it)."""
    import importlib.util

    required = os.environ.get("QUADSMC_REQUIRE_BROWSER") == "1"
    if importlib.util.find_spec("playwright") is None:
        if required:
            pytest.fail("QUADSMC_REQUIRE_BROWSER=1 but playwright is not installed")
        pytest.skip("playwright is not installed")
    if exe is None:
        if required:
            pytest.fail("QUADSMC_REQUIRE_BROWSER=1 but no chromium on PATH")
        pytest.skip("no chromium on PATH (CI installs Debian's package)")
    return exe
