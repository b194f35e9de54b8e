"""A study's store on disk: ``study.json`` (its configuration, fingerprinted, and
provenance) and one Parquet file per chunk and controller, each written atomically, so a
killed study resumes where it stopped and never duplicates or loses a run; read back whole
(`load_study`), or one run's scenario rebuilt from the configuration alone (`regenerate`).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import TYPE_CHECKING

from quadsmc.core.provenance import provenance
from quadsmc.core.schema import ConfigError
from quadsmc.scenario.model import Scenario
from quadsmc.sim.files import atomic_write
from quadsmc.sim.result import atomic_write_text
from quadsmc.studies.montecarlo.spec import Vary
from quadsmc.studies.montecarlo.study import Study

if TYPE_CHECKING:
    import pandas as pd


def _fingerprint(cfg: dict) -> str:
    return hashlib.sha256(json.dumps(cfg, sort_keys=True, default=str).encode()).hexdigest()


def open_store(out: Path, study: Study) -> None:
    """Write ``study``'s configuration and provenance to ``out/study.json``, or check that
    the one there is the same (a resume).

    Raises
    ------
    ConfigError
        ``out`` holds a study with another configuration.
    """
    cfg = study.config()
    fp = _fingerprint(cfg)
    meta = out / "study.json"
    if meta.exists():
        old = _study_json(meta)
        if old.get("fingerprint") != fp:
            raise ConfigError(
                f"{out} holds a study with another configuration; use another "
                "--out or the same settings to resume it"
            )
    else:
        atomic_write_text(
            meta,
            json.dumps(
                {"fingerprint": fp, "config": cfg, "provenance": provenance(study.scenario)},
                indent=1,
                default=str,
            ),
        )


def _write_parquet(path: Path, columns: dict):
    """A chunk's ``columns`` (name -> values, one per run) to the Parquet file ``path``,
    atomically (a temporary file, then a rename), with its size and SHA-256 in
    ``<path>.sha256``, written before the chunk is moved into place (so a chunk file
    always has its checksum; `chunk_fault` checks it)."""
    # heavy: imported with the first chunk written
    import pyarrow as pa
    import pyarrow.parquet as pq

    def write(tmp):
        pq.write_table(pa.Table.from_pydict(columns), tmp)
        atomic_write_text(_checksum_path(path), _checksum(Path(tmp)) + "\n")

    # the project's atomic write: the usual permissions (0644 under the common umask)
    atomic_write(path, write)


def chunk_path(out: Path, controller: str, k: int) -> Path:
    """The file of chunk ``k`` of ``controller`` in the store ``out``."""
    return out / "runs" / controller / f"chunk-{k:05d}.parquet"


def _checksum_path(chunk: Path) -> Path:
    return chunk.with_name(chunk.name + ".sha256")


def _checksum(path: Path) -> str:
    """``<sha256 hex> <size in bytes>`` of the file ``path``."""
    data = path.read_bytes()
    return f"{hashlib.sha256(data).hexdigest()} {len(data)}"


def chunk_fault(chunk: Path) -> str | None:
    """Why the stored chunk file ``chunk`` cannot be trusted (truncated, altered, not
    Parquet), or None when it is whole: its size and SHA-256 are those recorded beside it
    when it was written. A chunk from a store written before checksums were recorded is
    whole when its Parquet footer reads."""
    try:
        recorded = _checksum_path(chunk).read_text().split()
    except FileNotFoundError:
        recorded = None
    except (OSError, UnicodeDecodeError) as exc:
        return f"its checksum file is unreadable ({exc})"
    if recorded is None:
        import pyarrow.parquet as pq

        try:
            pq.read_metadata(chunk)
        except Exception as exc:  # pyarrow raises several types for a damaged file
            return f"it is not a readable Parquet file ({type(exc).__name__})"
        return None
    try:
        actual = _checksum(chunk).split()
    except OSError as exc:
        return f"it is unreadable ({exc})"
    if len(recorded) != 2:
        return "its checksum file is malformed"
    if actual[1] != recorded[1]:
        return f"it has {actual[1]} bytes, not the {recorded[1]} written"
    if actual[0] != recorded[0]:
        return "its SHA-256 differs from the one recorded when it was written"
    return None


def load_study(out: str | Path) -> pd.DataFrame:
    """Every finished run of the study in ``out`` as a pandas DataFrame.

    Parameters
    ----------
    out : str or Path
        The study's folder (`run_study`).

    Returns
    -------
    pandas.DataFrame
        One row per run: ``controller``, ``run``, ``status``, ``message``, the drawn
        ``vary.<field>`` values and the `quadsmc.metrics.flat_metrics` of finished runs.

    Raises
    ------
    ConfigError
        No finished run in ``out``.

    Examples
    --------
    >>> import tempfile, quadsmc
    >>> from quadsmc.studies.montecarlo import Study, parse_vary, run_study
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"])
    >>> study = Study(s, (parse_vary("plant.mass=±10%"),), runs=4, controllers=("pid",),
    ...               seed=1, chunk=4)
    >>> tmp = tempfile.TemporaryDirectory()
    >>> out = tmp.name
    >>> run_study(study, out, progress=False)
    {'chunks_run': 1, 'chunks_total': 1}
    >>> from quadsmc.studies.montecarlo import load_study
    >>> df = load_study(out)
    >>> len(df), list(df.columns[:5]), set(df["status"])
    (4, ['controller', 'run', 'status', 'message', 'vary.plant.mass'], {'ok'})
    >>> tmp.cleanup()
    """
    import pandas as pd  # heavy: imported when a store is read

    files = sorted(Path(out).glob("runs/*/chunk-*.parquet"))
    if not files:
        raise ConfigError(f"{out} holds no finished runs of a study")
    for f in files:
        fault = chunk_fault(f)
        if fault:
            raise ConfigError(
                f"{f} is corrupt: {fault}; rerun the study with the same settings to recompute it"
            )
    return pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)


def regenerate(out: str | Path, controller: str, index: int) -> Scenario:
    """The scenario of run ``index`` of ``controller`` in the study in ``out``, rebuilt from
    the study's configuration and seed alone (to re-simulate a worst run, for example).

    Parameters
    ----------
    out : str or Path
        The study's folder (its ``study.json``).
    controller : str
        One of the study's controllers.
    index : int
        The run's index (column ``run`` of `load_study`), no unit.

    Returns
    -------
    Scenario
        With the run's sampled values and the controller's table, as the study ran it.

    Examples
    --------
    >>> import tempfile, quadsmc
    >>> from quadsmc.studies.montecarlo import Study, parse_vary, run_study
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"])
    >>> study = Study(s, (parse_vary("plant.mass=±10%"),), runs=4, controllers=("pid",),
    ...               seed=1, chunk=4)
    >>> tmp = tempfile.TemporaryDirectory()
    >>> out = tmp.name
    >>> run_study(study, out, progress=False)
    {'chunks_run': 1, 'chunks_total': 1}
    >>> from quadsmc.studies.montecarlo import load_study, regenerate
    >>> again = regenerate(out, "pid", 3)
    >>> df = load_study(out)
    >>> again.plant.mass == df.loc[df["run"] == 3, "vary.plant.mass"].item()
    True
    >>> again.model.mass, again.controller.name       # the design model stays nominal
    (0.65, 'pid')
    >>> tmp.cleanup()
    """
    cfg = _study_json(Path(out) / "study.json").get("config")
    if not isinstance(cfg, dict):
        raise ConfigError(f"{Path(out) / 'study.json'} holds no study configuration")
    study = Study(
        Scenario.from_dict(cfg["scenario"]),
        tuple(Vary(**v) for v in cfg["vary"]),
        cfg["runs"],
        tuple(cfg["controllers"]),
        cfg["seed"],
        cfg["chunk"],
        tuple(cfg["window"]) if cfg["window"] else None,
        cfg["save_every"],
    )
    return study.run_scenario(controller, index)[0]


def _study_json(path: Path) -> dict:
    """A store's ``study.json``, or a ConfigError naming it when it is not readable JSON."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ConfigError(
            f"{path} is corrupt or unreadable ({type(exc).__name__}: {exc}): move it away "
            "to start the study afresh"
        ) from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path} is not a study's configuration (a JSON object)")
    return data
