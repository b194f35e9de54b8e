"""Where the compiled kernels are cached (`quadsmc.core.jit`): a folder keyed by the
compiled sources' hash, under the user's cache or inside a ``NUMBA_CACHE_DIR`` the user
set, and the same folder in a child process that inherits the environment."""

from __future__ import annotations

import os
import subprocess
import sys

from quadsmc.core import jit


def test_a_user_cache_dir_gets_a_keyed_folder(monkeypatch, tmp_path):
    """numba checks only a cached function's own file: an unkeyed folder that holds
    kernels of an earlier version would serve a stage that inlined an older helper."""
    key = jit._source_hash()
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert jit._keyed_cache_dir() == os.path.join(str(tmp_path), "quadsmc-" + key)
    # already keyed (a parent process of this version set it): kept as it is
    for keyed in (tmp_path / ("quadsmc-" + key), tmp_path / "numba" / key):
        monkeypatch.setenv("NUMBA_CACHE_DIR", str(keyed))
        assert jit._keyed_cache_dir() == str(keyed)
    # another version's folder is not this one's
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "quadsmc-0123456789abcdef"))
    assert jit._keyed_cache_dir().endswith(
        os.path.join("quadsmc-0123456789abcdef", "quadsmc-" + key)
    )
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert jit._keyed_cache_dir() == os.path.join(str(tmp_path / "xdg"), "quadsmc", "numba", key)


def test_a_child_process_uses_its_parents_folder(tmp_path):
    """A worker started from a quadsmc process (Dask, `quadsmc compile`) inherits the
    keyed folder and caches there too, whether the user set NUMBA_CACHE_DIR or not."""
    code = "import quadsmc.core.jit, numba; print(numba.config.CACHE_DIR)"
    for user in (str(tmp_path / "mine"), None):
        env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path / "xdg"))
        env.pop("NUMBA_CACHE_DIR", None)
        if user:
            env["NUMBA_CACHE_DIR"] = user
        first = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        ).stdout.strip()
        env["NUMBA_CACHE_DIR"] = first  # what the child of that process inherits
        second = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        ).stdout.strip()
        assert first == second
        assert os.path.basename(first) in (jit._source_hash(), "quadsmc-" + jit._source_hash())
