"""Golden numbers: the paper run, a comparison table and a 512-run Monte Carlo store, pinned.

A behaviour-preserving change (a refactor, a move, a new layout) must leave these numbers
as they were. ``python tools/golden.py --write`` records them in ``tests/golden/``;
``python tools/golden.py`` (``make golden``) recomputes them and checks every float bit
for bit on this machine, printing the largest relative difference of each set when they
differ. ``tests/sim/test_golden.py`` recomputes the same sets and holds them to
``GOLDEN_RTOL`` (another CPU may round a few operations differently: AVX2 and AVX-512
machines vectorise the same loop in different orders).

The sets (`SETS`), each small enough for the test suite:

- ``paper``: ``quadsmc run paper``'s result (the built-in paper scenario, 40 s at the
  default 0.25 ms step): every saved signal, every 25th saved sample (50 ms), and the
  SHA-256 of each whole signal for the exact check;
- ``compare``: the ``compare paper`` table (every controller, every metric) over the
  first 21 s (one second of the d_z disturbance), every step saved as `compare` does;
- ``montecarlo``: a 512-run store of the proposed controller (the lane kernel's fast
  path) and a 32-run store of pid (the general path), plant mass +-20 % and the initial
  roll drawn, 3 s each: every numeric column of every run;
- ``realistic``: the realistic vehicle's sampled control (`REALISTIC`: paper-realistic's
  noise, motor lag, delay and observer, and crazyflie-gust's gust and turbulence), 8 s
  each: every saved signal, every 25th saved sample, and the digests.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "golden"
GOLDEN_RTOL = 1e-9
DECIMATE = 25
COMPARE_OVERRIDES = ("solver.t_final=21",)
MC_OVERRIDES = ("solver.t_final=3",)
MC_VARY = ("plant.mass=±20%", "initial.roll=-0.2..0.2")
MC_STUDIES = (("asotbsmc",), 512), (("pid",), 32)  # the fast (lane) path, the general path
MC_SEED = 2015
#: The realistic set's runs: scenario, overrides.
REALISTIC = (
    ("paper-realistic", ("solver.t_final=8",)),
    ("crazyflie-gust", ("solver.t_final=8", "report.metrics_window=[0.0, 8.0]")),
)


def _digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def paper_set() -> dict:
    """The paper run's signals: name -> (decimated array, digest of the whole array)."""
    import quadsmc

    res = quadsmc.simulate(quadsmc.load_scenario("paper"))
    assert res.ok, res.message
    out = {"t": res.t}
    out.update(res.signals)
    return {
        k: (np.asarray(v, dtype=float)[::DECIMATE], _digest(np.asarray(v, dtype=float)))
        for k, v in out.items()
    }


def compare_set() -> dict:
    """The comparison table: "controller|metric" -> (value, digest)."""
    import quadsmc
    from quadsmc.studies.comparison import compare

    comp = compare(quadsmc.load_scenario("paper", list(COMPARE_OVERRIDES)))
    out = {}
    for row in comp.rows:
        for k, v in row.items():
            if isinstance(v, (float, int)) and not isinstance(v, bool):
                a = np.array([v], dtype=float)
                out[f"{row['controller']}|{k}"] = (a, _digest(a))
    return out


def montecarlo_set() -> dict:
    """The store's numeric columns, sorted by (controller, run): column -> (array, digest)."""
    import quadsmc
    from quadsmc.studies.montecarlo import Study, load_study, parse_vary, run_study

    s = quadsmc.load_scenario("paper", list(MC_OVERRIDES))
    out = {}
    for controllers, runs in MC_STUDIES:
        study = Study(s, tuple(parse_vary(v) for v in MC_VARY), runs, controllers, seed=MC_SEED)
        with tempfile.TemporaryDirectory() as tmp:
            run_study(study, tmp, progress=False)
            df = load_study(tmp)
        df = df.sort_values("run", kind="stable").reset_index(drop=True)
        for col in df.columns:
            if df[col].dtype.kind in "fiub":
                a = df[col].to_numpy(dtype=float)
                out[f"{controllers[0]}|{col}"] = (a, _digest(a))
    return out


def realistic_set() -> dict:
    """The realistic runs' signals: "scenario|signal" -> (decimated array, digest)."""
    import quadsmc

    out = {}
    for name, overrides in REALISTIC:
        res = quadsmc.simulate(quadsmc.load_scenario(name, list(overrides)))
        assert res.ok, res.message
        for k, v in {"t": res.t, **res.signals}.items():
            a = np.asarray(v, dtype=float)
            out[f"{name}|{k}"] = (a[::DECIMATE], _digest(a))
    return out


SETS = {
    "paper": paper_set,
    "compare": compare_set,
    "montecarlo": montecarlo_set,
    "realistic": realistic_set,
}


def write(name: str, values: dict) -> None:
    GOLDEN.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(GOLDEN / f"{name}.npz", **{k: v[0] for k, v in values.items()})
    (GOLDEN / f"{name}.json").write_text(
        json.dumps({k: v[1] for k, v in values.items()}, indent=0, sort_keys=True) + "\n"
    )


def load(name: str) -> tuple[dict, dict]:
    """(arrays, digests) recorded for set ``name``."""
    with np.load(GOLDEN / f"{name}.npz") as data:
        arrays = {k: data[k] for k in data.files}
    return arrays, json.loads((GOLDEN / f"{name}.json").read_text())


def differences(name: str, values: dict, rtol: float = 0.0) -> list[str]:
    """One line per key whose values differ from the recorded ones (beyond ``rtol``;
    bit for bit, by digest, when ``rtol`` is 0), or is missing on either side."""
    arrays, digests = load(name)
    lines = []
    for k in sorted(set(arrays) | set(values)):
        if k not in values or k not in arrays:
            lines.append(f"{name}: {k} {'missing now' if k not in values else 'new'}")
            continue
        now, then = values[k][0], arrays[k]
        if rtol == 0.0:
            if values[k][1] != digests[k]:
                rel = _max_rel(now, then) if now.shape == then.shape else float("nan")
                lines.append(
                    f"{name}: {k} differs (largest relative difference of the "
                    f"recorded samples {rel:.3g})"
                )
        elif now.shape != then.shape or not np.allclose(
            now, then, rtol=rtol, atol=0.0, equal_nan=True
        ):
            rel = _max_rel(now, then) if now.shape == then.shape else float("nan")
            lines.append(f"{name}: {k} differs by {rel:.3g} relative (allowed {rtol:g})")
    return lines


def _max_rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    if same.all():
        return 0.0
    d = np.abs(a - b)[~same]
    s = np.maximum(np.abs(a), np.abs(b))[~same]
    return float(np.max(np.where(s > 0, d / np.where(s > 0, s, 1.0), np.inf)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="record the sets in tests/golden")
    ap.add_argument("--only", help="comma-separated sets (default: all)")
    args = ap.parse_args(argv)
    names = args.only.split(",") if args.only else list(SETS)
    bad = []
    for name in names:
        values = SETS[name]()
        if args.write:
            write(name, values)
            print(f"{name}: {len(values)} entries recorded")
        else:
            lines = differences(name, values)
            bad += lines
            print(
                f"{name}: {len(values)} entries, "
                f"{'bit-identical' if not lines else f'{len(lines)} differ'}"
            )
    for line in bad:
        print(line)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
