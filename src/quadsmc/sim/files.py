"""Writing files: atomically (`atomic_write`, `atomic_write_text`), so that an interrupted
run never leaves a half-written file, and a `quadsmc.sim.result.Result`'s NPZ and CSV
formats (`_save_npz`, `_save_csv`).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np


def atomic_write(path: str | os.PathLike[str], write: Callable[[str], object]) -> None:
    """Write a file through ``write(tmp_path)`` then move it into place, so an interrupted
    run never leaves a half-written file under the final name."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the usual permissions
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    atomic_write(path, lambda tmp: Path(tmp).write_text(text))


def _save_csv(path, result):
    """``t`` then every signal, one row per saved time, each float in its shortest exact
    decimal form (pyarrow's C++ writer: pandas' formatting took minutes for the paper's
    runs)."""
    import pyarrow as pa
    import pyarrow.csv as pcsv

    def column(v):  # float32 when saved so (`Result.save`'s precision), else float64
        v = np.asarray(v)
        return v if v.dtype == np.float32 else np.asarray(v, dtype=np.float64)

    table = pa.table({"t": result.t, **{k: column(v) for k, v in result.signals.items()}})
    pcsv.write_csv(table, path, pcsv.WriteOptions(quoting_style="none"))


def _save_npz(path, result, meta):
    with open(path, "wb") as fh:
        np.savez_compressed(fh, t=result.t, __provenance__=np.array(meta), **result.signals)
