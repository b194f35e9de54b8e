"""What a warm first run loads (`quadsmc.core.jit._numpy_support_without_blas_probe`): a
simulation in a fresh process does not import ``scipy.linalg`` (0.26-0.41 s of a 0.77 s
warm load, measured), and numba's BLAS-backed functions still work afterwards."""

from __future__ import annotations

import os
import subprocess
import sys

_PROBE = """
import sys
import quadsmc
quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=0.002", "solver.save_every=1"]))
print("scipy.linalg" in sys.modules)
import numba, numpy as np

@numba.njit
def dot(a):
    return np.dot(a, a)

print(dot(np.arange(3.0)), "scipy.linalg" in sys.modules)
"""


def test_a_run_does_not_import_scipy_linalg_and_blas_still_works():
    env = dict(os.environ, QUADSMC_COMPILE_NOTICE="0")
    out = subprocess.run(
        [sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, check=True
    )
    first, second = out.stdout.split("\n")[:2]
    assert first == "False"  # the run did not need it
    assert second == "5.0 True"  # np.dot compiled: numba imported scipy for its BLAS then


def test_nothing_is_hidden_once_scipy_linalg_is_imported():
    code = (
        "import scipy.linalg, sys\n"
        "from quadsmc.core import jit\n"
        "import numba.np.arraymath as m\n"
        "print(m._HAVE_BLAS, sys.modules['scipy.linalg.cython_blas'] is not None)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True True"
