"""Controllers plug in once: `quadsmc.controllers.registry.LAWS` is the one list from which
kernel ids, the compiled dispatch, ``quadsmc.CONTROLLERS`` and the comparison's entries come.

The last test does what docs/architecture.md's "How to add a controller" says, in a copy of
the package: one new module and one line in the registry, then the new law runs through
the engine, `compare` and the CLI with nothing else changed.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import quadsmc
from quadsmc.controllers import _dispatch, registry
from quadsmc.studies.comparison import BASELINES, PROPOSED, controller_names

SRC = Path(quadsmc.__file__).resolve().parent


def test_kernel_ids_are_positions_in_the_registry():
    mods = registry.law_modules()
    assert [m.__name__ for m in mods] == list(registry.LAWS)
    for kid, m in enumerate(mods):
        for cls in m.CONTROLLER_CLASSES:
            assert cls.kernel_id == kid
            assert registry.CONTROLLERS[cls.name] is cls
    assert quadsmc.CONTROLLERS is registry.CONTROLLERS
    assert _dispatch.MAX_CSTATE == max(m.N_CSTATE for m in mods)


def test_every_registered_kind_is_a_comparison_entry():
    assert (PROPOSED, *BASELINES) == tuple(registry.CONTROLLERS)
    assert set(registry.CONTROLLERS) <= set(controller_names())


def test_the_dispatch_has_one_branch_per_law():
    src = _dispatch.dispatch_source("f", "output", "t, y", 3)
    assert src.count("cid ==") == 3 and "_law2(t, y)" in src and src.count("elif") == 2


def test_a_law_missing_a_function_is_refused(monkeypatch, tmp_path):
    (tmp_path / "half_law.py").write_text("N_CSTATE = 0\nN_DIAG = 0\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(registry, "LAWS", (*registry.LAWS, "half_law"))
    with pytest.raises(TypeError, match="half_law lacks output, derivative, CONTROLLER_CLASSES"):
        registry.law_modules()


#: The new law of docs/architecture.md: PD per channel on the design model.
NEW_LAW = '''
"""Proportional-derivative control per channel on the design model: a' = r'' - k_d e' - k_p e.

The smallest law quadsmc runs: no internal state, the baselines' helpers do the work.
"""

from __future__ import annotations

from dataclasses import dataclass

from quadsmc.controllers.base import (
    POSITIVE,
    SLIDING_DIAG_FIELDS,
    ChannelGainController,
    diag_layout,
    gain_layout,
    inputs_for_accelerations,
    linear_surface,
    store_channel,
)
from quadsmc.core.jit import jit
from quadsmc.core.schema import Spec

# the packed parameters and the diagnostics, each declared once
PARAMS = gain_layout("PDParams", ("damping", "stiffness"), __name__)
C_KD, C_KP, C_MODEL = PARAMS.offsets
DIAG = diag_layout("PDDiag", SLIDING_DIAG_FIELDS, __name__)
N_CSTATE = 0
N_DIAG = DIAG.size


@dataclass(frozen=True)
class ProportionalDerivative(ChannelGainController):
    """Gains of the PD law. Channel order: roll, pitch, yaw, altitude.

    Attributes
    ----------
    damping : tuple of 4 float
        k_d, 1/s. Range (0, inf).
    stiffness : tuple of 4 float
        k_p, 1/s^2. Range (0, inf).
    """

    damping: tuple = (6.0, 6.0, 6.0, 6.0)
    stiffness: tuple = (9.0, 9.0, 9.0, 9.0)

    name = "pd_demo"
    title = "PD per channel (the registry's example)"
    state_labels = ()
    specs = {"damping": Spec("vec4", **POSITIVE), "stiffness": Spec("vec4", **POSITIVE)}
    params_layout = PARAMS
    diag_fields = SLIDING_DIAG_FIELDS
    n_state = N_CSTATE


CONTROLLER_CLASSES = (ProportionalDerivative,)


@jit
def _accel(y, ref, cp, i):
    e, edot, s, a_eq = linear_surface(y, ref, cp[C_KD + i], i)
    return e, edot, s, a_eq - cp[C_KP + i] * e


@jit
def output(t, y, ref, trig, cp, u, hold, sbuf):
    inputs_for_accelerations(
        y,
        trig,
        cp,
        C_MODEL,
        _accel(y, ref, cp, 0)[3],
        _accel(y, ref, cp, 1)[3],
        _accel(y, ref, cp, 2)[3],
        _accel(y, ref, cp, 3)[3],
        u,
    )


@jit
def derivative(t, y, ref, trig, cp, dy, accel, cw, hold, sbuf, diag):
    for i in range(4):
        e, edot, s, a = _accel(y, ref, cp, i)
        store_channel(diag, i, e, edot, s, a)
'''

#: What the copy runs: the engine, a comparison and the CLI, on the paper scenario.
DRIVE = """
import json, sys
import quadsmc
from quadsmc.cli import main
from quadsmc.studies.comparison import compare

s = quadsmc.load_scenario("paper", ["solver.t_final=3", "solver.dt=1e-3"])
r = quadsmc.simulate(s.with_controller({"kind": "pd_demo", "damping": [6, 6, 6, 6]}))
comp = compare(s, ["pd_demo", "pid"])
rc = main(["run", "paper", "--controller", "pd_demo", "--set", "solver.t_final=3",
           "--set", "solver.dt=1e-3", "--quick", "--out", sys.argv[1]])
print(json.dumps({
    "status": r.status,
    "final_roll": float(r["roll"][-1]),
    "kinds": list(quadsmc.CONTROLLERS),
    "compare": [(row["controller"], row["status"]) for row in comp.rows],
    "cli": rc,
}))
"""


@pytest.mark.slow
def test_a_new_controller_is_one_module_and_one_registry_line(tmp_path):
    src = tmp_path / "src"
    shutil.copytree(SRC, src / "quadsmc", ignore=shutil.ignore_patterns("__pycache__"))
    (src / "quadsmc" / "controllers" / "pd_demo.py").write_text(NEW_LAW)
    reg = src / "quadsmc" / "controllers" / "registry.py"
    text = reg.read_text()
    last = f'    "{registry.LAWS[-1]}",\n'
    assert text.count(last) == 1
    reg.write_text(text.replace(last, last + '    "quadsmc.controllers.pd_demo",\n'))
    # nothing else differs from the installed package
    changed = subprocess.run(
        ["diff", "-rq", "-x", "__pycache__", str(SRC), str(src / "quadsmc")],
        capture_output=True,
        text=True,
    ).stdout.splitlines()
    assert sorted(changed) == sorted(
        [
            f"Only in {src / 'quadsmc' / 'controllers'}: pd_demo.py",
            f"Files {SRC / 'controllers' / 'registry.py'} and {reg} differ",
        ]
    ), changed
    env = dict(
        os.environ,
        PYTHONPATH=str(src),
        XDG_CACHE_HOME=str(tmp_path / "cache"),
        MPLBACKEND="Agg",
    )
    env.pop("NUMBA_CACHE_DIR", None)
    proc = subprocess.run(
        [sys.executable, "-c", DRIVE, str(tmp_path / "out")],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=1800,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert got["status"] == "ok" and abs(got["final_roll"]) < 0.02  # from 0.1 rad
    assert got["kinds"][-1] == "pd_demo"
    assert got["compare"] == [["pd_demo", "ok"], ["pid", "ok"]]
    assert got["cli"] == 0, proc.stderr[-3000:]
    meta = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert meta["scenario"]["controller"]["kind"] == "pd_demo"
