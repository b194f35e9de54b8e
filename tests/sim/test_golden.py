"""The numbers a refactor must not change: the paper run, the comparison table, a 512-run
Monte Carlo store and two runs of the realistic vehicle's sampled control, recomputed and
held to the values recorded in tests/golden by
``tools/golden.py --write`` (``make golden`` checks them bit for bit on one machine)."""

import importlib.util
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location(
    "golden", Path(__file__).resolve().parents[2] / "tools" / "golden.py"
)
golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(golden)


@pytest.mark.parametrize("name", list(golden.SETS))
def test_numbers_are_the_recorded_ones(name):
    values = golden.SETS[name]()
    arrays, _ = golden.load(name)
    assert len(values) == len(arrays) > 3
    lines = golden.differences(name, values, rtol=golden.GOLDEN_RTOL)
    assert not lines, "\n".join(lines[:20])


def test_the_check_sees_a_difference():
    """The comparison the test makes can fail: one recorded sample moved by 1e-8 relative
    is reported, and by 1e-12 is not."""
    arrays, _ = golden.load("paper")
    key = "z" if "z" in arrays else sorted(arrays)[1]
    base = {k: (v, "") for k, v in arrays.items()}
    moved = dict(base)
    a = arrays[key].copy()
    a[len(a) // 2] = a[len(a) // 2] * (1 + 1e-8) + 1e-300
    moved[key] = (a, "")
    assert golden.differences("paper", moved, rtol=golden.GOLDEN_RTOL)
    a = arrays[key].copy()
    a[len(a) // 2] *= 1 + 1e-12
    moved[key] = (a, "")
    assert not golden.differences("paper", moved, rtol=golden.GOLDEN_RTOL)
