"""The proposed controller as portable C flight code, built and loaded from Python.

``quadsmc/interop/c/quadsmc_asotbsmc.{h,c}`` is the law of
`quadsmc.controllers.asotbsmc_law` in C99 single precision (no dynamic memory, a plain
struct API: ``qsmc_init``, ``qsmc_reset``, ``qsmc_step``) at a fixed control period, with
the extended-state observer as its acceleration source. This module

- checks that a scenario's controller is one the C code implements (`c_params`: one
  `ConfigError` line naming the field otherwise) and turns its gains into the C struct;
- builds the sources into a shared library with the system's C compiler (`build_library`,
  cached by the sources' hash) and drives it through ctypes (`CController`);
- flies it in quadsmc's own sampled control loop (`fly_in_the_loop`): the vehicle, its
  sensors, delay and zero-order hold exactly as `quadsmc.simulate` runs them, with the C
  controller's output held at each sample, and the Python controller run beside it on the
  same measurements, so every sample compares the two;
- writes the sources with a scenario's gains for a flight stack (`export_c`,
  ``quadsmc export-c``).

tests/interop/test_flight_c.py holds the C code to the Python law (one step from the same
state agrees to float32 rounding; in the loop both fly paper-realistic and figure-eight).

Examples
--------
>>> import quadsmc
>>> from quadsmc.interop.flight_c import c_params
>>> p = c_params(quadsmc.load_scenario("paper-realistic"))
>>> p["period"], p["adaptation_freeze"], p["observer_bandwidth"]
(0.002, 1, (50.0, 50.0, 50.0, 50.0))
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import os
import shutil
import subprocess
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from quadsmc.controllers.asotbsmc_fields import (
    ADAPTATION_LAWS,
    N_CSTATE,
    NORM_REGULARISATIONS,
    Z_ESO0,
    Z_ESO1,
    Z_INT,
    Z_K,
    Z_U,
    Z_ZETA,
)
from quadsmc.core.schema import ConfigError
from quadsmc.vehicle import paper_model as P

#: The C files, in the package (``quadsmc/interop/c``).
C_FILES = ("quadsmc_asotbsmc.h", "quadsmc_asotbsmc.c")
#: The singularity remedies the C code has (erratum E13), by their codes there.
C_SINGULARITY = {"band": 0, "threshold": 1}
#: The C state's blocks in its struct order, and where each sits in the Python law's state.
C_STATE_BLOCKS = (
    ("zeta", Z_ZETA),
    ("int_z1", Z_INT),
    ("u", Z_U),
    ("k_hat", Z_K),
    ("eso_rate", Z_ESO0),
    ("eso_disturbance", Z_ESO1),
)


class FlightCodeError(RuntimeError):
    """The C flight code could not be built (no compiler, or it failed)."""


# ---- the C structs, as ctypes sees them (sizes checked against the library's) ----------
_F4 = ctypes.c_float * 4


class _Model(ctypes.Structure):
    _fields_ = [
        ("gravity", ctypes.c_float),
        ("inv_inertia", ctypes.c_float * 3),
        ("inv_mass", ctypes.c_float),
        ("ratio", ctypes.c_float * 3),
        ("gyro", ctypes.c_float * 2),
        ("inv_arm", ctypes.c_float),
        ("inv_moment", ctypes.c_float),
        ("inv_thrust", ctypes.c_float),
    ]


_PARAM_FIELDS: list = [
    *((f, _F4) for f in ("alpha", "eta", "beta", "gamma", "b1", "b2")),
    *((f, _F4) for f in ("adaptation_rate", "initial_gain", "observer_bandwidth", "zeta_gain")),
    ("norm_regularisation", ctypes.c_int),
    ("norm_epsilon", ctypes.c_float),
    ("singularity_remedy", ctypes.c_int),
    ("singularity_epsilon", ctypes.c_float),
    ("adaptation_law", ctypes.c_int),
    ("adaptation_threshold", ctypes.c_float),
    ("adaptation_floor", ctypes.c_float),
    ("adaptation_leakage", ctypes.c_float),
    ("adaptation_freeze", ctypes.c_int),
    ("use_norm_term", ctypes.c_int),
    ("use_adaptation", ctypes.c_int),
    ("thrust_min", ctypes.c_float),
    ("thrust_max", ctypes.c_float),
    ("period", ctypes.c_float),
    ("model", _Model),
]


class _Params(ctypes.Structure):
    _fields_ = _PARAM_FIELDS


class _State(ctypes.Structure):
    _fields_ = [(name, _F4) for name, _ in C_STATE_BLOCKS]


class _Measurement(ctypes.Structure):
    _fields_ = [("angle", _F4), ("rate", _F4)]


class _Reference(ctypes.Structure):
    _fields_ = [("r", _F4 * 4)]


class _Diagnostics(ctypes.Structure):
    _fields_ = [("sigma", _F4), ("accel", _F4)]


class _Controller(ctypes.Structure):
    _fields_ = [
        ("p", _Params),
        ("x", _State),
        ("d", _Diagnostics),
        ("band_r1", _F4),
        ("band_r2", _F4),
        ("threshold_slope", _F4),
    ]


# ---- what the C code implements --------------------------------------------------------
def c_params(scenario) -> dict:
    """The C struct ``qsmc_params`` for ``scenario``'s controller.

    The C code is the proposed controller (``controller.kind = "asotbsmc"``) with the
    observer as acceleration source, the corrected law, the second layer and the terminal
    exponent, ``rotor_rate_model = "neglect"``, at a fixed control rate (``control.rate`` >
    0 Hz, whose period is its step).

    Parameters
    ----------
    scenario : quadsmc.Scenario
        The scenario whose controller, design model and control rate are exported.

    Returns
    -------
    dict
        The struct's fields as plain values: per-channel fields as 4-tuples, the design
        model (``model``) as a dict; ``period`` in s.

    Raises
    ------
    ConfigError
        Naming the first field the C code does not implement, its value and what it has.

    Examples
    --------
    >>> import quadsmc
    >>> p = c_params(quadsmc.load_scenario("paper-realistic"))
    >>> p["period"], p["adaptation_freeze"], p["observer_bandwidth"]
    (0.002, 1, (50.0, 50.0, 50.0, 50.0))
    """
    c = scenario.controller
    if getattr(c, "name", None) != "asotbsmc":
        raise ConfigError(
            f"controller.kind = {getattr(c, 'name', c)!r}: the C flight code is the proposed "
            "controller's; allowed: 'asotbsmc'"
        )
    fixed = {
        "acceleration_source": ("observer",),
        "rotor_rate_model": ("neglect",),
        "singularity_remedy": tuple(C_SINGULARITY),
    }
    for field, allowed in fixed.items():
        if getattr(c, field) not in allowed:
            raise ConfigError(
                f"controller.{field} = {getattr(c, field)!r} is not in the C flight code; "
                f"allowed: {', '.join(repr(a) for a in allowed)}"
            )
    for field in ("second_layer", "terminal"):
        if not getattr(c, field):
            raise ConfigError(
                f"controller.{field} = false is an ablation the C flight code does not "
                "have; allowed: true"
            )
    if c.as_printed:
        raise ConfigError(
            f"controller.as_printed = {list(c.as_printed)!r}: the C flight code is the "
            "corrected law; allowed: []"
        )
    rate = float(scenario.control.rate)
    if not rate > 0.0:
        raise ConfigError(
            f"control.rate = {rate:g} Hz (continuous control): the C flight code steps at a "
            "fixed control rate; allowed: a rate > 0 Hz"
        )
    m = scenario.model.pack()

    def four(v):
        return tuple(float(x) for x in v)

    return {
        **{f: four(getattr(c, f)) for f in ("alpha", "eta", "beta", "gamma", "b1", "b2")},
        "adaptation_rate": four(c.adaptation_rate),
        "initial_gain": four(c.initial_gain),
        "observer_bandwidth": four(c.observer_bandwidth),
        "zeta_gain": four(c.zeta_gain),
        "norm_regularisation": NORM_REGULARISATIONS[c.norm_regularisation],
        "norm_epsilon": float(c.norm_epsilon),
        "singularity_remedy": C_SINGULARITY[c.singularity_remedy],
        "singularity_epsilon": float(c.singularity_epsilon),
        "adaptation_law": ADAPTATION_LAWS[c.adaptation_law],
        "adaptation_threshold": float(c.adaptation_threshold),
        "adaptation_floor": float(c.adaptation_floor),
        "adaptation_leakage": float(c.adaptation_leakage),
        "adaptation_freeze": int(c.adaptation_saturation == "freeze"),
        "use_norm_term": int(bool(c.use_norm_term)),
        "use_adaptation": int(bool(c.use_adaptation)),
        "thrust_min": float(c.thrust_min),
        "thrust_max": float(c.thrust_max),
        "period": 1.0 / rate,
        "model": {
            "gravity": float(m[P.P_G]),
            "inv_inertia": (float(m[P.P_INV_IX]), float(m[P.P_INV_IY]), float(m[P.P_INV_IZ])),
            "inv_mass": float(m[P.P_INV_MASS]),
            "ratio": (float(m[P.P_RATIO_X]), float(m[P.P_RATIO_Y]), float(m[P.P_RATIO_Z])),
            "gyro": (float(m[P.P_GYRO_X]), float(m[P.P_GYRO_Y])),
            "inv_arm": float(m[P.P_INV_ARM]),
            "inv_moment": float(m[P.P_INV_C]),
            "inv_thrust": float(m[P.P_INV_K]),
        },
    }


def _fill(struct, values: dict):
    for name, value in values.items():
        if isinstance(value, dict):
            _fill(getattr(struct, name), value)
        elif isinstance(value, tuple):
            getattr(struct, name)[:] = value
        else:
            setattr(struct, name, value)
    return struct


# ---- building ------------------------------------------------------------------------
def c_sources() -> dict[str, str]:
    """The C files' text, by name."""
    root = resources.files("quadsmc.interop") / "c"
    return {name: (root / name).read_text() for name in C_FILES}


def compiler() -> str | None:
    """The C compiler to build with: ``$CC``, else ``cc``, ``gcc`` or ``clang`` on the PATH."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return name
    return None


#: Flags of the library build: C99, warnings as errors (the code must stay clean), the
#: precision of the code as written (no contraction of a * b + c into fused operations,
#: which would round differently from the struct-by-struct float code the tests check).
C_FLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-ffp-contract=off")


def build_library(cache: Path | None = None) -> Path:
    """Compile the C sources into a shared library, once per source hash.

    Parameters
    ----------
    cache : pathlib.Path, optional
        Folder of the built libraries (default ``$XDG_CACHE_HOME/quadsmc``, else
        ``~/.cache/quadsmc``); each build goes to ``c/<hash>/`` under it.

    Returns
    -------
    pathlib.Path
        The shared library (``libquadsmc_asotbsmc.so``).

    Raises
    ------
    FlightCodeError
        No C compiler found, or the build failed (with the compiler's message).

    Examples
    --------
    >>> build_library().name
    'libquadsmc_asotbsmc.so'
    """
    cc = compiler()
    if cc is None:
        raise FlightCodeError("no C compiler found (set CC, or install cc, gcc or clang)")
    sources = c_sources()
    key = hashlib.sha256(
        ("\0".join(sources[n] for n in C_FILES) + " ".join(C_FLAGS) + cc).encode()
    ).hexdigest()[:16]
    base = cache or Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "quadsmc"
    out = base / "c" / key
    lib = out / "libquadsmc_asotbsmc.so"
    if lib.exists():
        return lib
    out.mkdir(parents=True, exist_ok=True)
    for name, text in sources.items():
        (out / name).write_text(text)
    tmp = out / f".lib.{os.getpid()}.so"
    cmd = [cc, *C_FLAGS, "-shared", "-fPIC", "-o", str(tmp), str(out / C_FILES[1]), "-lm"]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise FlightCodeError(f"{' '.join(cmd)} failed: {done.stderr.strip()}")
    os.replace(tmp, lib)  # atomic: a concurrent build finds a whole library or none
    return lib


_LIBS: dict[Path, ctypes.CDLL] = {}


def load_library(path: Path | None = None) -> ctypes.CDLL:
    """The built library with its functions' signatures declared and the struct sizes
    checked against this module's copies."""
    path = path or build_library()
    if path in _LIBS:
        return _LIBS[path]
    lib = ctypes.CDLL(str(path))
    ptr = ctypes.POINTER
    lib.qsmc_init.argtypes = [ptr(_Controller), ptr(_Params)]
    lib.qsmc_init.restype = ctypes.c_int
    lib.qsmc_reset.argtypes = [ptr(_Controller), ptr(_Measurement)]
    lib.qsmc_reset.restype = None
    lib.qsmc_step.argtypes = [ptr(_Controller), ptr(_Measurement), ptr(_Reference), _F4]
    lib.qsmc_step.restype = None
    for fn, struct in (
        ("qsmc_sizeof_params", _Params),
        ("qsmc_sizeof_state", _State),
        ("qsmc_sizeof_controller", _Controller),
    ):
        getattr(lib, fn).restype = ctypes.c_uint
        if getattr(lib, fn)() != ctypes.sizeof(struct):
            raise FlightCodeError(
                f"{fn}() = {getattr(lib, fn)()} bytes, ctypes' copy {ctypes.sizeof(struct)}: "
                "quadsmc_asotbsmc.h and quadsmc.interop.flight_c disagree"
            )
    _LIBS[path] = lib
    return lib


# ---- the controller ------------------------------------------------------------------
class CController:
    """The C controller with ``scenario``'s gains (`c_params`), stepped from Python.

    ``reset(angles, rates)`` starts it at a measured attitude; ``step(angles, rates, ref)``
    (4 angles, 4 rates, the 16 reference values r, r', r'', r''' per channel) returns the
    input to hold (float64 copies of its float32 output); ``state`` reads and writes the
    states in the Python law's order (`C_STATE_BLOCKS`), ``sigma`` and ``accel`` are the
    last step's diagnostics.

    Parameters
    ----------
    scenario : quadsmc.Scenario
        Whose controller the C code runs (checked by `c_params`).
    library : pathlib.Path, optional
        A built library (default: `build_library`'s).

    Examples
    --------
    >>> import numpy as np, quadsmc
    >>> c = CController(quadsmc.load_scenario("paper-realistic"))
    >>> c.reset([0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0])
    >>> u = c.step([0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], np.zeros(16))
    >>> round(float(u[3]), 3)      # hover thrust m g, N
    6.377
    """

    def __init__(self, scenario, library: Path | None = None):
        self.params = c_params(scenario)
        self._lib = load_library(library)
        self._c = _Controller()
        self._p = _fill(_Params(), self.params)
        code = self._lib.qsmc_init(ctypes.byref(self._c), ctypes.byref(self._p))
        if code != 0:
            raise ConfigError(f"qsmc_init refused the parameters (field group {code})")
        self._m = _Measurement()
        self._r = _Reference()
        self._u = _F4()

    def _measure(self, angles, rates):
        self._m.angle[:] = [float(v) for v in angles[:4]]
        self._m.rate[:] = [float(v) for v in rates[:4]]

    def reset(self, angles, rates) -> None:
        self._measure(angles, rates)
        self._lib.qsmc_reset(ctypes.byref(self._c), ctypes.byref(self._m))

    def step(self, angles, rates, ref) -> np.ndarray:
        self._measure(angles, rates)
        for i in range(4):
            self._r.r[i][:] = [float(v) for v in ref[4 * i : 4 * i + 4]]
        self._lib.qsmc_step(
            ctypes.byref(self._c), ctypes.byref(self._m), ctypes.byref(self._r), self._u
        )
        return np.array(self._u[:], dtype=np.float64)

    @property
    def state(self) -> np.ndarray:
        """The states as one float64 vector of the Python law's state layout (the 24 the C
        code has; the differentiator's and eq. 43's printed-form states stay 0)."""
        z = np.zeros(N_CSTATE)
        for name, at in C_STATE_BLOCKS:
            z[at : at + 4] = getattr(self._c.x, name)[:]
        return z

    @state.setter
    def state(self, z) -> None:
        for name, at in C_STATE_BLOCKS:
            getattr(self._c.x, name)[:] = [float(v) for v in z[at : at + 4]]

    @property
    def sigma(self) -> np.ndarray:
        return np.array(self._c.d.sigma[:], dtype=np.float64)

    @property
    def accel(self) -> np.ndarray:
        return np.array(self._c.d.accel[:], dtype=np.float64)


# ---- in the loop -----------------------------------------------------------------------
@dataclass(frozen=True)
class LoopRun:
    """A flight of `fly_in_the_loop`, one row per control sample.

    Examples
    --------
    >>> import quadsmc
    >>> s = quadsmc.load_scenario("paper-realistic", ["solver.t_final=0.1"])
    >>> run = fly_in_the_loop(s)
    >>> run.t.size, run.c_input.shape, run.applied
    (51, (51, 4), 'c')

    Attributes
    ----------
    t : ndarray (n,)
        Sample instants, s.
    view : ndarray (n, 12)
        The vehicle's true state at each sample (roll, pitch, yaw, altitude, x, y and their
        rates: rad, m, rad/s, m/s), before the sample's input takes effect.
    reference : ndarray (n, 16)
        The reference the controllers were given (after the position loop, where on).
    c_input, python_input : ndarray (n, 4)
        What each controller commanded at the sample (N m, N m, N m, N).
    c_state, python_state : ndarray (n, 33)
        Each controller's state after the sample's update, in the Python law's state layout
        (the C code's 24 states; its others 0). With ``sync`` both started the sample from
        the Python controller's state.
    applied : str
        Whose input the vehicle flew: ``"c"`` or ``"python"``.
    status : str
        ``"ok"``, or ``"diverged"`` when a state left the scenario's divergence limits.
    """

    t: np.ndarray
    view: np.ndarray
    reference: np.ndarray
    c_input: np.ndarray
    python_input: np.ndarray
    c_state: np.ndarray
    python_state: np.ndarray
    applied: str
    status: str

    def error(self, channel: int) -> np.ndarray:
        """Tracking error of channel 0..3 (roll, pitch, yaw, altitude) at each sample."""
        return self.view[:, channel] - self.reference[:, 4 * channel]


def fly_in_the_loop(
    scenario, applied: str = "c", sync: bool = False, library: Path | None = None
) -> LoopRun:
    """Fly ``scenario`` in quadsmc's sampled control loop with the C controller's input held
    (``applied = "c"``) or the Python controller's (``"python"``: the loop is then
    `quadsmc.simulate`'s, step for step), both controllers run at every sample on the same
    measurements. The vehicle, sensors, disturbances, delay and RK4 steps are the scalar
    kernel's (`quadsmc.sim.scalar.closed_loop_rhs`, `quadsmc.sim.scalar.integrate._sample`).

    The C controller starts with ``qsmc_reset`` at the first measurement, as on a vehicle;
    with ``sync`` it is given the Python controller's state before every sample instead,
    so that each sample compares one step of the two (`LoopRun.c_state`).

    Parameters
    ----------
    scenario : quadsmc.Scenario
        A sampled scenario (``control.rate`` > 0 Hz) whose controller `c_params` accepts.
    applied : {"c", "python"}
        Whose input the vehicle flies.
    sync : bool
        Start each sample's C step from the Python controller's state.
    library : pathlib.Path, optional
        A built library (default: `build_library`'s).

    Returns
    -------
    LoopRun

    Examples
    --------
    >>> import quadsmc
    >>> s = quadsmc.load_scenario("paper-realistic", ["solver.t_final=0.2"])
    >>> run = fly_in_the_loop(s, "python", sync=True)
    >>> run.status, bool(abs(run.c_input - run.python_input).max() < 1e-5)
    ('ok', True)
    """
    from quadsmc.controllers._dispatch import MAX_DIAG
    from quadsmc.controllers.base import HOLD_FRESH
    from quadsmc.controllers.position import N_POSITION_STATE, PQ
    from quadsmc.inputs.references import N_REF
    from quadsmc.sim.engine import pack
    from quadsmc.sim.scalar.closed_loop import N_GENERAL, W, closed_loop_rhs
    from quadsmc.sim.scalar.stepping import euler_update, rk4_update, stage_state
    from quadsmc.vehicle.assembly import E
    from quadsmc.vehicle.sensors import N_ACCEL

    if applied not in ("c", "python"):
        raise ConfigError(f"applied = {applied!r}; allowed: 'c', 'python'")
    ctrl = CController(scenario, library)
    p = pack(scenario)
    sv = scenario.solver
    pp, cp, rtab, dtab, cid = p.pp, p.cp, p.rtab, p.dtab, p.cid
    every = int(pp[E.ctrl_every])
    delay = int(pp[E.delay])
    held = int(pp[E.held])
    n_plant = int(pp[E.nplant])
    n_pos = N_POSITION_STATE if pp[PQ.enabled] != 0.0 else 0
    n_ctrl = p.y0.size - n_plant - n_pos
    dt, t0, n_steps = float(sv.dt), float(sv.t_start), int(sv.n_steps)
    period = every * dt
    y = p.y0.copy()
    ref, trig, u = np.zeros(N_REF), np.zeros(4), np.zeros(4)
    dist, accel, cw = np.zeros(6), np.zeros(N_ACCEL), np.zeros(16)
    sbuf, diag, gw = np.zeros(8), np.zeros(MAX_DIAG), np.zeros(N_GENERAL)
    k = [np.zeros(y.size) for _ in range(4)]
    stage = np.zeros(y.size)
    cv, tv = W.controller_view, W.true_view
    rows_t, rows_view, rows_ref, rows_c, rows_py, rows_cs, rows_ps = [], [], [], [], [], [], []
    pending = None  # (input, due step)
    status = "ok"

    def rhs(t, ts, state, out):
        closed_loop_rhs(
            t, ts, state, cid, pp, cp, rtab, dtab, HOLD_FRESH, ref, trig, u, dist, accel, cw,
            sbuf, diag, gw, out,
        )  # fmt: skip

    for n in range(n_steps + 1):
        t = t0 + n * dt
        if pending is not None and n >= pending[1]:
            y[held : held + 4] = pending[0]
            pending = None
        if n % every == 0:
            rhs(t, t, y, k[0])
            measured = gw[cv : cv + 12]
            if sync:
                ctrl.state = y[n_plant : n_plant + n_ctrl]
            elif n == 0:
                ctrl.reset(measured[0:4], measured[6:10])
            uc = ctrl.step(measured[0:4], measured[6:10], ref)
            up = u.copy()
            rows_t.append(t)
            rows_view.append(gw[tv : tv + 12].copy())
            rows_ref.append(ref.copy())
            rows_c.append(uc)
            rows_py.append(up)
            # the Python controller's own discrete update (as _sample), on the same sample
            euler_update(y, n_plant, n_ctrl, period, gw, W.controller_view_dot + 12)
            if n_pos:
                euler_update(y, n_plant + n_ctrl, n_pos, period, gw, W.position_filter_dot)
            rows_cs.append(ctrl.state)
            rows_ps.append(y[n_plant : n_plant + n_ctrl].copy())
            chosen = uc if applied == "c" else up
            if delay == 0 or n == 0:
                y[held : held + 4] = chosen
            else:
                pending = (chosen, n + delay)
        if n == n_steps:
            break
        half = 0.5 * dt
        rhs(t, t, y, k[0])
        stage_state(stage, y, half, k[0])
        rhs(t + half, t, stage, k[1])
        stage_state(stage, y, half, k[1])
        rhs(t + half, t, stage, k[2])
        stage_state(stage, y, dt, k[2])
        rhs(t + dt, t, stage, k[3])
        rk4_update(y, dt, k[0], k[1], k[2], k[3])
        if not np.all(np.isfinite(y)) or np.any(np.abs(y) > p.limits):
            status = "diverged"
            break
    return LoopRun(
        np.array(rows_t),
        np.array(rows_view),
        np.array(rows_ref),
        np.array(rows_c),
        np.array(rows_py),
        np.array(rows_cs),
        np.array(rows_ps),
        applied,
        status,
    )


# ---- export --------------------------------------------------------------------------
def _c_float(v: float) -> str:
    if math.isinf(v):
        return "INFINITY" if v > 0 else "-INFINITY"
    text = str(np.float32(v))  # the shortest decimal that rounds to this float32
    return text + ("f" if any(ch in text for ch in ".e") else ".0f")


def _c_value(v) -> str:
    if isinstance(v, dict):
        return "{" + ", ".join(f".{k} = {_c_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, tuple):
        return "{" + ", ".join(_c_value(x) for x in v) + "}"
    if isinstance(v, int):
        return str(v)
    return _c_float(v)


def gains_header(scenario, provenance: str = "") -> str:
    """``quadsmc_gains.h``: ``QSMC_GAINS``, the ``qsmc_params`` of ``scenario``
    (`c_params`), as a C99 designated initializer (each float the shortest decimal that
    rounds to it in single precision).

    Parameters
    ----------
    scenario : quadsmc.Scenario
        Whose gains are written.
    provenance : str
        Lines for the header's comment (what made it).

    Returns
    -------
    str
        The header's text.

    Examples
    --------
    >>> import quadsmc
    >>> text = gains_header(quadsmc.load_scenario("paper-realistic"))
    >>> [line for line in text.splitlines() if ".alpha" in line]
    ['    .alpha = {10.0f, 2.0f, 2.0f, 3.0f},']
    """
    params = c_params(scenario)
    body = ",\n".join(f"    .{k} = {_c_value(v)}" for k, v in params.items())
    return (
        "/* quadsmc_gains.h - written by `quadsmc export-c`: the gains of scenario "
        f"'{scenario.name}' for quadsmc_asotbsmc.c. */\n"
        + "".join(f"/* {line} */\n" for line in provenance.splitlines() if line)
        + "#ifndef QUADSMC_GAINS_H\n#define QUADSMC_GAINS_H\n"
        '#include <math.h>\n#include "quadsmc_asotbsmc.h"\n\n'
        "static const qsmc_params QSMC_GAINS = {\n" + body + "\n};\n\n#endif\n"
    )


#: The Crazyflie app's build files (`export_c` writes them beside the adapter): an app-layer
#: out-of-tree build of the firmware with its out-of-tree controller hook on.
CRAZYFLIE_MAKEFILE = """\
# Build: make CRAZYFLIE_BASE=/path/to/crazyflie-firmware  (then: make cload)
CRAZYFLIE_BASE ?= ../../crazyflie-firmware
OOT_CONFIG := $(PWD)/app-config
EXTRA_CFLAGS += -I$(PWD)/src
include $(CRAZYFLIE_BASE)/tools/make/oot.mk
"""
CRAZYFLIE_CONFIG = """\
CONFIG_APP_ENABLE=y
CONFIG_APP_PRIORITY=1
CONFIG_APP_STACKSIZE=350
CONFIG_CONTROLLER_OOT=y
"""
CRAZYFLIE_KBUILD = "obj-y += controller_quadsmc.o quadsmc_asotbsmc.o\n"


def _readme(scenario, prov: dict) -> str:
    p = c_params(scenario)
    return f"""# quadsmc flight code: scenario `{scenario.name}`

Written by `quadsmc export-c` (quadsmc {prov.get("version")}, commit {prov.get("git_commit")}).
The proposed controller of quadsmc (the paper's adaptive second-order terminal
backstepping sliding-mode law with quadsmc's corrections, docs/errata.md) in C99, single
precision, no dynamic memory, at a fixed control period of {p["period"]:g} s
({1 / p["period"]:g} Hz), with an extended-state observer for the channel accelerations
(bandwidth {p["observer_bandwidth"]} rad/s).

| file | what |
|---|---|
| `quadsmc_asotbsmc.h`, `quadsmc_asotbsmc.c` | the law: `qsmc_init`, `qsmc_reset`, `qsmc_step` |
| `quadsmc_gains.h` | `QSMC_GAINS`, this scenario's gains and design model |
| `crazyflie/` | a Crazyflie 2.x app-layer out-of-tree controller around it |
| `provenance.json` | the scenario, its parameters, quadsmc's version and commit |

## Use

```c
#include "quadsmc_gains.h"
static qsmc_controller c;
qsmc_init(&c, &QSMC_GAINS);          /* 0: the gains are valid */
qsmc_reset(&c, &measurement);        /* at the first measurement */
/* every {p["period"]:g} s: */
qsmc_step(&c, &measurement, &reference, u);   /* u: roll, pitch, yaw torque (N m), thrust (N) */
```

`qsmc_measurement` holds the measured roll, pitch, yaw (rad) and altitude (m) and their
rates; `qsmc_reference` the reference and its first three derivatives per channel. Build
anywhere with a C99 compiler: `cc -std=c99 -O2 -c quadsmc_asotbsmc.c`.

## Crazyflie

```sh
cd crazyflie
make CRAZYFLIE_BASE=/path/to/crazyflie-firmware   # arm-none-eabi-gcc, the firmware's own build
make cload                                        # flash over the radio (bootloader mode)
```

`CONFIG_CONTROLLER_OOT=y` makes the out-of-tree controller the firmware's default (the
`stabilizer.controller` parameter's "OutOfTree" entry). The controller runs at the
attitude loop's 500 Hz (`QSMC_CF_RATE`); export a scenario with `control.rate = 500`. The
gains are the scenario's, for its vehicle: a Crazyflie needs gains and a design model for
a Crazyflie (quadsmc's `--set plant.* / model.*`). Check the frame conventions in
`crazyflie/src/controller_quadsmc.c` against your firmware version, and fly first on a
tether.
"""


def export_c(scenario, out: Path) -> list[Path]:
    """Write the C flight code with ``scenario``'s gains into ``out`` (``quadsmc
    export-c``): the sources, ``quadsmc_gains.h``, the Crazyflie app, a README and the
    provenance. `c_params` checks first: nothing is written when it refuses.

    Parameters
    ----------
    scenario : quadsmc.Scenario
        Whose controller is exported.
    out : pathlib.Path
        The folder (made if absent; its files of the same names are replaced whole).

    Returns
    -------
    list of pathlib.Path
        The files written.

    Examples
    --------
    >>> import tempfile, pathlib, quadsmc
    >>> with tempfile.TemporaryDirectory() as d:
    ...     files = export_c(quadsmc.load_scenario("paper-realistic"), pathlib.Path(d))
    ...     sorted(f.name for f in files)[:4]
    ['Kbuild', 'Makefile', 'README.md', 'app-config']
    """
    import json

    from quadsmc.core.provenance import provenance

    c_params(scenario)  # refuses before anything is written
    prov = provenance(scenario) | {
        "controller": scenario.controller.to_dict(),
        "c_params": c_params(scenario),
        "control_rate_hz": float(scenario.control.rate),
    }
    gains_text = gains_header(
        scenario,
        f"quadsmc {prov.get('version')} commit {prov.get('git_commit')}\nscenario {scenario.name}",
    )
    sources = c_sources()
    adapter = (
        resources.files("quadsmc.interop") / "c" / "crazyflie" / "controller_quadsmc.c"
    ).read_text()
    files = {
        **sources,
        "quadsmc_gains.h": gains_text,
        "provenance.json": json.dumps(prov, indent=2, default=str) + "\n",
        "README.md": _readme(scenario, prov),
        "crazyflie/Makefile": CRAZYFLIE_MAKEFILE,
        "crazyflie/app-config": CRAZYFLIE_CONFIG,
        "crazyflie/src/Kbuild": CRAZYFLIE_KBUILD,
        "crazyflie/src/controller_quadsmc.c": adapter,
        **{f"crazyflie/src/{n}": t for n, t in sources.items()},
        "crazyflie/src/quadsmc_gains.h": gains_text,
    }
    written = []
    for rel, text in files.items():
        path = out / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".part")
        tmp.write_text(text)
        os.replace(tmp, path)  # whole files only
        written.append(path)
    return written
