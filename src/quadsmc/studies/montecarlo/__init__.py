"""Monte Carlo robustness studies: many runs of one scenario with sampled parameters.

``--vary FIELD=SPEC`` samples a scenario field per run: ``A..B`` uniform on [A, B],
``±P%`` (or ``+-P%``) uniform within P % of the scenario's value, ``N(MU,SIGMA)`` normal.
Run i of a study with seed S draws its values from ``SeedSequence(S, spawn_key=(i,))``: any
single run is regenerated from the study seed and its index alone
(`regenerate`), and several controllers see identical samples.

Runs are simulated in chunks (one compiled batch call each, memory bounded by the chunk),
their samples, status and metrics written to one Parquet file per chunk and controller,
each atomically, so a killed study resumes where it stopped and never duplicates or loses a
run; the study's configuration is stored beside them and a rerun with another
configuration is refused. Sampled plant fields leave the controllers' design model at the
scenario's nominal plant (robustness to model error). Metrics use the saved samples at
``save_every`` (by default every `SAVE_INTERVAL_S`, 100 Hz), so chattering metrics differ
from a full-rate run. No trajectory is kept: the proposed controller on the
ideal plant takes the fast path (`quadsmc.studies.mc_fast`); when every controller of a
study takes it, chunks run in one thread per core, else one chunk at a time on all cores.

A store is reproducible bit for bit: every column of every run is the same whatever the
chunk size, the number of threads, Dask or a resume after a kill (tests/studies/test_montecarlo.py
compares them with the bits of the floats, NaN in the same places). On the fast path a
run's row depends on the run alone (`quadsmc.studies.mc_fast`: independent lanes, the
run's own kernel options, metrics compiled without reassociation, so whichever compiled copy a
process runs gives the same bits); on the general path each run is simulated and measured
on its own. One exception, across chunk sizes only: with ``solver.kernel = "auto"`` the
general path gives a chunk of at least 16 runs the lane kernel can run (the proposed
controller on the ideal plant, in a study whose varied fields the fast path cannot set) to
the lane kernel, with the options its runs share (`quadsmc.sim.lanes.batch_key`), and a
smaller chunk to the scalar kernel; such a study stored with another ``--chunk`` has the
same statuses, messages and samples, and metrics that agree to the two kernels' rounding:
1e-9 relative asserted (as between the kernels in tests/sim/test_lanes.py), 6e-14 measured
over 3 s; its resumes and Dask runs (the same chunks) are still bit for bit.

The package, one way down: `spec` (``--vary`` parsed), `sampling` (a run's values),
`study` (`Study`), `chunks` (a chunk's columns, by the fast path `quadsmc.studies.mc_fast`
or the general path), `threads` and `dask_workers` (where chunks run), `store`
(study.json, the Parquet files, `load_study`, `regenerate`) and `run` (`run_study`). The
fast path imports nothing of the package. Every name the former module defined or used is
here.
"""

from __future__ import annotations

import importlib

# Every name of the former module: the public ones (__all__) and, marked noqa, the
# private ones the code and tests use.
from quadsmc.core.schema import ConfigError  # noqa: F401
from quadsmc.studies import _seams
from quadsmc.studies.montecarlo import sampling, store, threads
from quadsmc.studies.montecarlo.chunks import _PARALLEL_REGION, _columns, chunk_rows  # noqa: F401
from quadsmc.studies.montecarlo.run import run_study
from quadsmc.studies.montecarlo.sampling import samples
from quadsmc.studies.montecarlo.spec import _NUM, Vary, _nominal, parse_vary  # noqa: F401
from quadsmc.studies.montecarlo.store import _fingerprint, _write_parquet, load_study, regenerate  # noqa: F401
from quadsmc.studies.montecarlo.study import (
    FAILURE,
    FAST_CHUNK,
    GENERAL_CHUNK,
    SAVE_INTERVAL_S,
    Study,
    _all_fast,  # noqa: F401
)
from quadsmc.studies.montecarlo.threads import (  # noqa: F401
    _chunk_threads,
    _chunks_in_threads,
    _release_records,
    _serial_chunk,
)

__all__ = [
    "SAVE_INTERVAL_S",
    "FAILURE",
    "FAST_CHUNK",
    "GENERAL_CHUNK",
    "Study",
    "Vary",
    "load_study",
    "parse_vary",
    "regenerate",
    "run_study",
    "samples",
]

# Patching one of these on the package patches the code's own (tests and scripts of the
# former module patch them): quadsmc.studies._seams.
_seams.forward(
    __name__,
    {"samples": sampling, "_chunk_threads": threads, "_write_parquet": store},
)


def __getattr__(name: str):
    # `report` moved to quadsmc.reports.montecarlo (reports sit above studies); the 0.x
    # name keeps working, found when asked for (no import of the layer above at load)
    if name in ("report", "_worst_runs_figure"):
        return getattr(importlib.import_module("quadsmc.reports.montecarlo"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
