"""The package as it is shipped: a wheel builds from the source tree and, installed on its
own (no source tree on the path), carries its scenarios and tuned gains and reports the
version its metadata gives."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

CHECK = """
import sys, pathlib
import quadsmc
from quadsmc.core.provenance import package_version
from quadsmc.scenario.loading import builtin_scenarios
from quadsmc.studies.comparison import shipped_gains
from quadsmc.studies.tuning import load_gains
target = pathlib.Path(sys.argv[1]).resolve()
assert pathlib.Path(quadsmc.__file__).resolve().is_relative_to(target), quadsmc.__file__
names = builtin_scenarios()
assert {"paper", "paper-realistic", "figure-eight", "tuning"} <= set(names), names
for n in names:
    quadsmc.load_scenario(n)
for kind in ("pid", "smc", "super_twisting", "backstepping", "adaptive_smc"):
    assert load_gains(shipped_gains(kind))["kind"] == kind
assert quadsmc.__version__ == package_version() == sys.argv[2], quadsmc.__version__
print("ok", len(names))
"""


@pytest.mark.slow  # a wheel build (setuptools fetched into an isolated environment)
def test_the_wheel_installs_with_its_scenarios_and_gains(tmp_path):
    import re

    version = re.search(r'^version = "([^"]+)"', (ROOT / "pyproject.toml").read_text(), re.M)
    wheels, target = tmp_path / "wheels", tmp_path / "site"
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run([*pip, "wheel", "--no-deps", str(ROOT), "-w", str(wheels)], check=True)
    (wheel,) = wheels.glob("quadsmc-*.whl")
    subprocess.run([*pip, "install", "--no-deps", "--target", str(target), str(wheel)], check=True)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {"PYTHONPATH": str(target)}
    proc = subprocess.run(
        [sys.executable, "-c", CHECK, str(target), version.group(1)],
        cwd=tmp_path,  # no source tree beside it
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0 and proc.stdout.startswith("ok"), proc.stderr
