"""A Monte Carlo study's numbers do not depend on where its kernels were compiled: the
fast path's metrics computed by a process that compiles the lane kernel and the compiled
metrics into an empty cache equal, bit for bit, those of a process that loads them from
that cache, for both twins (`quadsmc.core.jit.FASTMATH`
says why this needs strict IEEE arithmetic: with fused multiply-add allowed, one value of
this very set differed by 2.5e-16 relative, and a resumed study was not bit-identical)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

_CHUNKS = """
import json, sys
import numpy as np
import quadsmc
from quadsmc.studies import mc_fast
from quadsmc.studies.montecarlo import Study, parse_vary

def metrics(serial):
    s = quadsmc.load_scenario("paper", ["solver.t_final=6", "report.metrics_window=[0.0, 6.0]"])
    study = Study(
        s,
        (parse_vary("plant.mass=±20%"), parse_vary("disturbance.3.amplitude=10..30")),
        14,
        ("asotbsmc",),
        seed=7,
        chunk=4,
    )
    fp = mc_fast.plan_for(study, "asotbsmc")
    rows = []
    for i0 in range(0, 14, 4):
        idx = list(range(i0, min(i0 + 4, 14)))
        cols = mc_fast.chunk_columns(study, "asotbsmc", idx, fp, serial)
        rows.append([cols[n].to_pylist() for n in mc_fast.fastmetrics.NAMES])
    return np.concatenate([np.array(r, dtype=float).T for r in rows])

out = {k: metrics(k == "serial").tolist() for k in ("serial", "parallel")}
print(json.dumps(out))
"""


def _run(env):
    done = subprocess.run(
        [sys.executable, "-c", _CHUNKS], env=env, capture_output=True, text=True, check=True
    )
    return {k: np.array(v, dtype=float) for k, v in json.loads(done.stdout).items()}


@pytest.mark.slow
def test_metrics_are_the_same_bits_compiled_here_or_loaded(tmp_path):
    env = dict(os.environ, QUADSMC_COMPILE_NOTICE="0", NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    compiled = _run(env)  # into an empty cache: compiled in that process
    loaded = _run(env)  # the same cache: loaded
    assert np.isfinite(compiled["serial"]).mean() > 0.9
    pairs = {
        "compiled vs loaded, serial": (compiled["serial"], loaded["serial"]),
        "compiled vs loaded, parallel": (compiled["parallel"], loaded["parallel"]),
        "serial vs parallel, compiled": (compiled["serial"], compiled["parallel"]),
        "serial vs parallel, loaded": (loaded["serial"], loaded["parallel"]),
    }
    for what, (a, b) in pairs.items():
        same = (a == b) | (np.isnan(a) & np.isnan(b))
        assert same.all(), (what, np.argwhere(~same)[:5].tolist())
