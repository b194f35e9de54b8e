"""One place that configures numba for the package.

numba's on-disk cache is invalidated only when the decorated function's own file changes,
not when a function it calls (in another module) changes. The cache directory is therefore
keyed by a hash of every compiled module's source, so a stale kernel can never be loaded.
A read-only install works too because the cache lives under the user's cache directory;
where ``NUMBA_CACHE_DIR`` is set (a cluster's writable scratch, say), the cache lives in
a folder of that hash inside it (``quadsmc-<hash>``): the same folder in every process of
one version, a new one after any change of a compiled source.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

_HERE = Path(__file__).resolve().parents[1]  # the quadsmc package
#: Modules whose functions are compiled (glob patterns, relative to the package); their
#: sources key the cache, so a new module in these subpackages (or in a package inside
#: one, as `quadsmc.sim.lanes`) is covered unlisted.
COMPILED_SOURCES = (
    "core/**/*.py",
    "vehicle/**/*.py",
    "inputs/**/*.py",
    "controllers/**/*.py",
    "sim/**/*.py",
    "metrics/**/*.py",  # formulas' constants are frozen into the compiled metrics
    "interop/python_control.py",
)


def _source_hash() -> str:
    h = hashlib.sha256()
    for pattern in COMPILED_SOURCES:
        for p in sorted(_HERE.glob(pattern)):
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def _cache_dir() -> str:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "quadsmc", "numba", _source_hash())


def _keyed_cache_dir() -> str:
    """Where the compiled kernels live: `_cache_dir`, or with ``NUMBA_CACHE_DIR`` set, its
    ``quadsmc-<hash>`` folder. Keyed either way: numba checks only a cached function's own
    file, so a kernel cached before a change of a function it inlines from another module
    (a stage of the lane kernel from `quadsmc.sim.lanes.steps`, say) would load stale."""
    user = os.environ.get("NUMBA_CACHE_DIR")
    if not user:
        return _cache_dir()
    key = _source_hash()
    # already keyed: set by this module in a parent process, whose children inherit it
    if os.path.basename(os.path.normpath(user)) in (key, "quadsmc-" + key):
        return user
    return os.path.join(user, "quadsmc-" + key)


os.environ["NUMBA_CACHE_DIR"] = _keyed_cache_dir()

import numba  # noqa: E402  (after the cache directory is chosen)

# numba may have been imported before us, having read its configuration already.
numba.config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]  # type: ignore[attr-defined]


def _numpy_support_without_blas_probe() -> None:
    """Import numba's NumPy support (`numba.np.arraymath`, which numba itself imports at
    the first compilation or cache load) with ``scipy.linalg.cython_blas`` hidden.

    Why: at import, that module probes for a BLAS by importing ``scipy.linalg``, whose
    package import took 0.26-0.41 s of the 0.77 s a warm first run spent loading
    (measured by ``make bench``'s warm-load row, profiled). No compiled function here
    calls a BLAS. What the probe decides (``_HAVE_BLAS``) only picks the inner loop of
    ``np.correlate`` and ``np.convolve`` in compiled code (a plain loop instead of a BLAS
    dot: the same sums); ``np.dot`` and ``np.linalg`` still import scipy when a function
    using them is compiled (``numba.np.linalg.ensure_blas``), after the name is shown
    again below. Nothing is hidden when numba's NumPy support or scipy.linalg is already
    imported (an interactive session that imported them first keeps numba's own probe)."""
    import sys

    hidden = "scipy.linalg.cython_blas"
    if "numba.np.arraymath" in sys.modules or hidden in sys.modules:
        return
    sys.modules[hidden] = None  # type: ignore[assignment]  # an import of it now fails at once
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        if sys.modules.get(hidden, 0) is None:
            del sys.modules[hidden]


_numpy_support_without_blas_probe()

#: Floating-point freedoms granted to LLVM: none, every operation rounded as written (IEEE).
#: Why: with any freedom, what LLVM makes of a function depends on where it is compiled.
#: numba keeps a function's code on its own and linked into each caller, re-optimised
#: there, and which copy a process runs depends on its history (compiled in it, or loaded
#: from numba's cache). With 'contract' (fused multiply-add), a Monte Carlo study's
#: kernel compiled in the process and the same kernel loaded from the cache differed in
#: one metric of 14 x 58 by 2.5e-16 relative (reproduced), and a study's parallel and
#: serial twins in 1 to 3 values by up to 6e-13 under pytest-xdist: a resumed study was
#: not bit-identical to an uninterrupted one. Without freedoms, every copy gives the same
#: bits (measured: 0 of 14 x 58 differ, cold or warm, either twin). The price, measured
#: with the paper batch of 64 runs on a 2-core AMD EPYC (AVX2), best of 3, twice each
#: side by side: the lane kernel 2.16-2.19 -> 1.98-1.99 x 10^6 steps/s (-9 %), the
#: scalar kernel 6.27-6.28 -> 5.85-6.15 x 10^5 (-2 to -7 %, within the machine's noise),
#: the single paper run unchanged (123-126 ms). Dropping 'contract' alone cost the same as
#: dropping all three ('nsz', 'arcp', 'contract'), so none is kept. ('reassoc' was never
#: granted: it would undo the Cody-Waite range reductions of `quadsmc.core.vmath`.)
#: What it moved, and the tests that had relied on two paths rounding alike:
#: docs/performance.md, "Found next".
FASTMATH = False

#: The hot path: compiled, cached, no Python objects, and no numba runtime (``_nrt=False``),
#: so passing an array to a helper costs no atomic reference count. Measured: those counts
#: took about 30 % of a closed-loop evaluation, and in a batch both cores counted on the same
#: parent arrays, so the cache line bounced between them. Functions compiled this way cannot
#: allocate; their callers pass work arrays in. ``error_model='numpy'`` keeps divisions
#: branch-free.
jit = numba.njit(cache=True, error_model="numpy", fastmath=FASTMATH, _nrt=False)

#: For the few compiled functions that allocate (outside the time loop).
alloc_jit = numba.njit(cache=True, error_model="numpy", fastmath=FASTMATH)


def function_copy(fn, qualname=None, **extra_globals):
    """``fn`` (a plain function) with ``extra_globals`` added to its globals and, if given,
    another ``__qualname__``: the same code and closure, to compile a second time.

    numba names a function's cache files after its qualified name and keys their entries
    on the signature, bytecode and closure variables, not on the compile options: a twin
    compiled with other options (without ``parallel``, say) needs its own name, or the two
    would load each other's machine code.
    """
    import types

    # without extras, the module's own (live) globals: names defined after fn still resolve
    g = {**fn.__globals__, **extra_globals} if extra_globals else fn.__globals__
    out = types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__)
    out.__qualname__ = qualname or fn.__qualname__
    out.__doc__ = fn.__doc__
    return out


#: ``QUADSMC_COMPILE_NOTICE``: ``1`` always announces a compile on stderr, ``0`` never; unset,
#: only when stderr is a terminal (a log or a test's captured stderr stays as it was).
COMPILE_NOTICE_ENV = "QUADSMC_COMPILE_NOTICE"


class _CompileNotice(numba.core.event.Listener):
    """Says on stderr, once per process, that quadsmc's kernels are being compiled (a cache
    miss: the first run of this version, or of a new option set), how long that takes and
    that it is cached; numba reports no event for a kernel loaded from its cache. Other
    packages' numba functions are not announced."""

    def __init__(self):
        self.said = False
        self.compiles = 0  # quadsmc compiles in this process (announced or not)
        self.loaded_said = False
        self.silenced = False  # a command's --quiet

    def wanted(self) -> bool:
        import sys

        if self.silenced:
            return False
        env = os.environ.get(COMPILE_NOTICE_ENV)
        if env in ("0", "1"):
            return env == "1"
        return bool(getattr(sys.stderr, "isatty", lambda: False)())

    def on_start(self, event):
        dispatcher = (event.data or {}).get("dispatcher")
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
        if not module.startswith("quadsmc."):
            return
        self.compiles += 1
        if self.said or not self.wanted():
            return
        import sys

        self.said = True
        print(
            "quadsmc: compiling the simulation kernels for this configuration (the first "
            "run of this version or option set: 10 s to a minute; cached for the next runs "
            f"in {numba.config.CACHE_DIR})",  # type: ignore[attr-defined]
            file=sys.stderr,
            flush=True,
        )

    def on_end(self, event):
        pass

    def warmed(self, seconds: float, compiles_before: int) -> None:
        """Called after the first batch of this process spent ``seconds`` beyond its
        integration: when no compile happened meanwhile, that was numba's cache loading;
        said where it is noticeable (over half a second), under the same rule as a
        compile. Only the first call counts."""
        if self.loaded_said:
            return
        self.loaded_said = True
        if self.compiles != compiles_before or seconds < 0.5 or not self.wanted():
            return
        import sys

        print(
            f"quadsmc: loaded the compiled simulation kernels from the cache ({seconds:.1f} s, "
            "once per process)",
            file=sys.stderr,
            flush=True,
        )


COMPILE_NOTICE = _CompileNotice()
numba.core.event.register("numba:compile", COMPILE_NOTICE)
