"""The result object: named signals, status, the scenario that made it and its provenance.

Signals are 1-D arrays over the saved times, indexable by name (``result["roll"]``,
``result["sigma_altitude"]``, ``result["thrust_1"]``); ``result.names`` lists them. What a
sample of each means (the value at the saved instant, or the input applied over the saved
interval after it) is said in `quadsmc.sim.signals`, which derives them; its files are
written by `quadsmc.sim.files`.
"""

from __future__ import annotations

import json
import os
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from quadsmc.core import notebook
from quadsmc.core.provenance import provenance
from quadsmc.core.schema import ConfigError
from quadsmc.inputs.disturbances import DIST_CHANNELS as DIST_CHANNELS
from quadsmc.inputs.references import N_REF as N_REF
from quadsmc.inputs.references import REF_CHANNELS as REF_CHANNELS
from quadsmc.scenario.model import Scenario, read_scenario_file
from quadsmc.scenario.specs import SAVED_PRECISIONS
from quadsmc.sim import scalar as kernel  # noqa: F401  (the name 0.x scripts read)
from quadsmc.sim.files import _save_csv, _save_npz, atomic_write, atomic_write_text
from quadsmc.sim.signals import derive_signals, signal_unit, signal_units
from quadsmc.sim.status import STATUS_NONFINITE, STATUS_OK, Status, status_of
from quadsmc.vehicle.assembly import E as E
from quadsmc.vehicle.paper_model import CHANNELS, STATE_NAMES
from quadsmc.vehicle.paper_model import INPUT_NAMES as INPUT_NAMES


@dataclass
class Result:
    """Outcome of one simulation.

    Attributes
    ----------
    t : ndarray
        Saved times, s.
    signals : dict of str -> ndarray
        Every named signal at the saved times (see `names`).
    status : str
        The value of a `quadsmc.sim.status.Status`: ``ok`` or ``diverged``.
    message : str
        What diverged and when, or ``''``.
    scenario : Scenario
        The validated scenario that produced the result.
    provenance : dict
        Package version, git commit, versions, wall time, steps, seed, method.

    Examples
    --------
    `quadsmc.simulate` makes one:

    >>> import quadsmc
    >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=0.5"]))
    >>> r.status, r.t.size, float(r.t[-1])
    ('ok', 251, 0.5)
    >>> r["roll"].shape, round(float(r["roll"][0]), 3), r.provenance["method"]
    ((251,), 0.1, 'rk4')
    """

    t: np.ndarray
    signals: dict
    status: str
    message: str
    scenario: Scenario
    provenance: dict = field(default_factory=dict)

    # -------------------------------------------------------------- construction
    @classmethod
    def from_run(cls, scenario, packed, t, saved, info, wall, method, extra=None, means=None):
        status_code, bad, t_fail, steps = info
        n_ok = saved.shape[0]
        status, message = failure_message(info, packed.labels, packed.limits)
        if status != "ok":
            finite = np.all(np.isfinite(saved), axis=1)
            n_ok = int(np.argmin(finite)) if not finite.all() else saved.shape[0]
            # Keep only the saved rows before the failure: no NaN reaches a figure.
            n_ok = min(n_ok, int(np.searchsorted(t, t_fail, side="left")))
        t = t[:n_ok]
        ys = np.ascontiguousarray(saved[:n_ok])
        # scipy's adaptive steps give no averages: its inputs are those at the instant
        signals = derive_signals(scenario, packed, t, ys, None if means is None else means[:n_ok])
        if status == "ok" and scenario.dynamics.model != "paper":
            t, signals, status, message = _tumbled(t, signals, scenario.solver.attitude_limit)
        t, signals, status, message = _finite_only(t, signals, status, message)
        prov = provenance(scenario) | {
            "method": method,
            "dt": scenario.solver.dt,
            "steps": int(steps),
            "wall_time_s": float(wall),
            "status": status,
            "message": message,
        }
        if extra:
            prov |= extra
        return cls(t, signals, status, message, scenario, prov)

    # -------------------------------------------------------------- access
    @property
    def names(self) -> list:
        """Every signal's name (states, inputs, references, disturbances, rotor thrusts,
        the controller's internals), in the order of `signals`."""
        return list(self.signals)

    def __getitem__(self, name: str) -> np.ndarray:
        if name in ("t", "time"):
            return self.t
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal {name!r}; signals are: {', '.join(self.signals)}") from None

    @property
    def ok(self) -> bool:
        """Whether the run finished (``status == "ok"``) rather than diverged."""
        return self.status == "ok"

    def channel(self, field: str) -> np.ndarray:
        """(n, 4) array of ``field`` over the controlled channels, e.g. ``'sigma'``.

        Parameters
        ----------
        field : str
            Signal prefix: the columns are ``{field}_roll``, ``{field}_pitch``,
            ``{field}_yaw`` and ``{field}_altitude`` (e.g. ``sigma``, ``k_hat``, ``ref``).

        Returns
        -------
        ndarray
            Shape (samples, 4), in the channels' order and the signals' units.

        Examples
        --------
        >>> import quadsmc
        >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=0.5"]))
        >>> r.channel("k_hat").shape
        (251, 4)
        >>> r.channel("k_hat")[0].tolist()              # k_hat(0), the initial gains
        [1.0, 1.0, 1.0, 1.0]
        """
        return np.column_stack([self.signals[f"{field}_{c}"] for c in CHANNELS])

    @property
    def units(self) -> dict:
        """``{signal: unit}`` (SI, e.g. ``"rad/s"``, ``"N m"``) of every signal whose unit
        quadsmc declares (`quadsmc.sim.signals.signal_unit`: states, inputs, references,
        disturbances, rotors, errors, s, sigma, k_hat; not the controllers' internals of
        mixed units such as ``V2``), and ``t``, s."""
        return {"t": "s"} | signal_units(self.signals)

    def to_pandas(self):
        """Every signal as a column of a DataFrame indexed by time ``t`` (s); the units
        are in ``df.attrs["units"]``.

        Returns
        -------
        pandas.DataFrame
            One row per saved time, one column per signal (`names`); ``attrs["units"]``
            maps a column (and ``t``) to its unit, as `units`.

        Examples
        --------
        >>> import quadsmc
        >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=0.5"]))
        >>> df = r.to_pandas()
        >>> df.shape == (r.t.size, len(r.names)), df.index.name, list(df.columns[:3])
        (True, 't', ['roll', 'pitch', 'yaw'])
        >>> df.attrs["units"]["roll_rate"], df.attrs["units"]["thrust"], df.attrs["units"]["t"]
        ('rad/s', 'N', 's')
        """
        import pandas as pd  # optional and heavy: imported when asked for, as scipy below

        df = pd.DataFrame(self.signals, index=pd.Index(self.t, name="t"))
        df.attrs["units"] = self.units
        return df

    # -------------------------------------------------------------- notebooks
    def summary(self) -> list:
        """The rows a notebook shows for this result (``_repr_html_``,
        ``_repr_markdown_``): scenario, controller, status, message, time span, samples,
        the integration's cost, and each tracked channel's RMS and largest error over the
        run (as ``quadsmc metrics`` without ``--window`` measures them).

        Returns
        -------
        list of (str, str)
            Label and text of each row.

        Examples
        --------
        >>> import quadsmc
        >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=0.5"]))
        >>> dict(r.summary())["status"], dict(r.summary())["samples"]
        ('ok', '251 (every 8 steps of 0.25 ms)')
        >>> dict(r.summary())["RMS error"]
        'roll 0.0879 rad, pitch 0.093 rad, yaw 0.0931 rad, altitude 2.36e-09 m'
        """
        sc = self.scenario
        rows = [
            ("scenario", f"{sc.name}: {sc.description}" if sc.description else sc.name),
            ("controller", f"{sc.controller.name} ({type(sc.controller).title})"),
            ("status", self.status),
        ]
        if self.message:
            rows.append(("message", self.message))
        span = f"{self.t[0]:g} to {self.t[-1]:g} s" if self.t.size else "no samples"
        if self.t.size and not self.ok:
            span += f" (of {sc.solver.t_start:g} to {sc.solver.t_final:g} s)"
        rows.append(("time", span))
        every = sc.solver.save_every
        rows.append(
            (
                "samples",
                f"{self.t.size} (every {every} step{'s' if every > 1 else ''} of "
                f"{sc.solver.dt * 1e3:g} ms)",
            )
        )
        prov = self.provenance
        if "wall_time_s" in prov and "steps" in prov:
            rows.append(
                (
                    "computed",
                    f"{prov['steps']} steps in {prov['wall_time_s']:.3g} s "
                    f"({prov.get('method', sc.solver.method)})",
                )
            )
        rms, worst = [], []
        # the whole run as a metrics window: [t0, t_end), the last sample the next window's
        # (quadsmc.metrics.windows), trapezoids over the samples
        t = self.t[:-1]
        for c in self._tracked() if t.size > 1 else ():
            e = (self.signals[c] - self.signals[f"ref_{c}"])[:-1]
            e2, unit = e * e, signal_unit(c)
            ise = float(np.sum(0.5 * (e2[1:] + e2[:-1]) * np.diff(t)))
            rms.append(f"{c} {np.sqrt(ise / (t[-1] - t[0])):.3g} {unit}")
            worst.append(f"{c} {float(np.max(np.abs(e))):.3g} {unit}")
        if rms:
            rows.append(("RMS error", ", ".join(rms)))
        if worst:
            rows.append(("max |error|", ", ".join(worst)))
        return rows

    def _tracked(self) -> list:
        """The channels with a reference among the signals (the four controlled ones, and
        x and y under the position loop)."""
        return [c for c in REF_CHANNELS if c in self.signals and f"ref_{c}" in self.signals]

    def _title(self) -> str:
        return f"quadsmc Result: {self.scenario.name}, {self.scenario.controller.name}, " + (
            self.status
        )

    def _repr_markdown_(self) -> str:
        return notebook.markdown(self._title(), self.summary())

    def _repr_html_(self) -> str:
        return notebook.html(self._title(), self.summary())

    def plot(self, channels=None, *, inputs=True):
        """The main channels against their references, and the inputs, as a figure.

        Parameters
        ----------
        channels : sequence of str, optional
            Signals to draw, one row each, each with its reference ``ref_NAME`` (dashed)
            where the result has one; default the controlled channels (roll, pitch, yaw,
            altitude), and x and y when they have references.
        inputs : bool
            Add a column with each controlled channel's generalised input
            (``roll_torque``, ..., ``thrust``).

        Returns
        -------
        matplotlib.figure.Figure
            Not attached to pyplot (a notebook shows it once; ``fig.savefig`` writes it).

        Examples
        --------
        >>> import quadsmc
        >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=0.5"]))
        >>> fig = r.plot()
        >>> len(fig.axes), fig.axes[0].get_ylabel(), fig.axes[1].get_ylabel()
        (8, 'roll (rad)', 'roll_torque (N m)')
        >>> len(r.plot(["altitude", "k_hat_altitude"], inputs=False).axes)
        2
        """
        from matplotlib.figure import Figure  # imported when asked for: matplotlib is heavy

        names = list(channels) if channels is not None else self._tracked()
        for name in names:
            self[name]  # an unknown name: the KeyError that lists the signals
        input_of = dict(zip(CHANNELS, INPUT_NAMES))
        cols = 2 if inputs and any(n in input_of for n in names) else 1
        fig = Figure(figsize=(5.0 * cols, 1.9 * len(names) + 0.8), layout="constrained")
        axes = fig.subplots(len(names), cols, sharex=True, squeeze=False)
        for row, name in zip(axes, names):
            ax = row[0]
            ax.plot(self.t, self.signals[name], lw=1.2, label=name)
            if f"ref_{name}" in self.signals:
                ax.plot(self.t, self.signals[f"ref_{name}"], "k--", lw=1.0, label="reference")
            ax.set_ylabel(_label(name))
            if cols == 2:
                if name in input_of:
                    u = input_of[name]
                    row[1].plot(self.t, self.signals[u], lw=1.0, color="#d62728")
                    row[1].set_ylabel(_label(u))
                else:
                    row[1].set_visible(False)
        axes[0][0].legend(fontsize=8, loc="best")
        for ax in axes[-1]:
            ax.set_xlabel("time (s)")
        fig.suptitle(self._title() + (f": {self.message}" if self.message else ""), fontsize=9)
        return fig

    # -------------------------------------------------------------- persistence
    def save(
        self, out_dir, formats=("npz", "csv", "mat"), precision="float64", signals=None
    ) -> list:
        """Write the result (each file atomically) into ``out_dir``; returns the paths.

        Parameters
        ----------
        out_dir : str or Path
            Folder to write into (created if missing; files of an earlier result there are
            replaced).
        formats : iterable of str
            Any of ``npz`` (what `load` reads), ``csv`` and ``mat`` (MATLAB). The scenario
            (``scenario.toml``) and the provenance (``provenance.json``) are always written.
        precision : {"float64", "float32"}
            How the signals are stored (time is always float64). ``float64`` keeps every
            bit the integrator produced; ``float32`` (7 significant digits, a third of the
            compressed size) is for runs kept for comparison. Recorded as
            ``saved_precision`` in the provenance; `load` returns float64 either way.
        signals : collection of str, optional
            Store only these signals (those the result has; time always): a run kept for
            what a report compares. Every signal when not given. The provenance's
            ``saved_signals`` says ``all`` or lists them.

        Returns
        -------
        list of Path
            The files written.

        Examples
        --------
        >>> import tempfile, quadsmc
        >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=0.5"]))
        >>> with tempfile.TemporaryDirectory() as d:
        ...     [p.name for p in r.save(d, formats=("npz", "csv"))]
        ['result.npz', 'result.csv', 'scenario.toml', 'provenance.json']
        """
        if precision not in SAVED_PRECISIONS:
            raise ConfigError(
                f"precision = {precision!r}: allowed are {', '.join(SAVED_PRECISIONS)}"
            )
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        written = []
        kept = {k: v for k, v in self.signals.items() if signals is None or k in signals}
        if precision != "float64":
            kept = {
                k: np.asarray(v, dtype=precision) if np.asarray(v).dtype.kind == "f" else v
                for k, v in kept.items()
            }
        data = replace(self, signals=kept)
        saved = "all" if signals is None else sorted(kept)
        meta = json.dumps(
            {**self.provenance, "saved_precision": precision, "saved_signals": saved},
            indent=2,
            default=str,
        )
        if "npz" in formats:
            atomic_write(out / "result.npz", lambda p: _save_npz(p, data, meta))
            written.append(out / "result.npz")
        if "csv" in formats:
            atomic_write(out / "result.csv", lambda p: _save_csv(p, data))
            written.append(out / "result.csv")
        if "mat" in formats:
            from scipy.io import savemat

            def _mat(p):
                with open(p, "wb") as fh:
                    savemat(
                        fh,
                        {
                            "t": data.t,
                            **data.signals,
                            "status": data.status,
                            "message": data.message,
                            "provenance": meta,
                        },
                        do_compression=True,
                    )

            atomic_write(out / "result.mat", _mat)
            written.append(out / "result.mat")
        atomic_write_text(out / "scenario.toml", self.scenario.to_toml())
        atomic_write_text(out / "provenance.json", meta + "\n")
        return written + [out / "scenario.toml", out / "provenance.json"]

    @classmethod
    def load(cls, out_dir: str | os.PathLike[str]) -> Result:
        """Read a result written by `save` (its NPZ and scenario).

        Parameters
        ----------
        out_dir : str or Path
            The folder `save` wrote (``result.npz`` and ``scenario.toml``).

        Returns
        -------
        Result

        Raises
        ------
        FileNotFoundError
            ``out_dir`` holds no ``result.npz``.
        ConfigError
            ``result.npz`` is truncated, corrupt or not one `save` wrote (the message names
            the file).

        Examples
        --------
        >>> import tempfile, numpy as np, quadsmc
        >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=0.5"]))
        >>> with tempfile.TemporaryDirectory() as d:
        ...     _ = r.save(d, formats=("npz",))
        ...     back = quadsmc.Result.load(d)
        >>> back.status, np.array_equal(back["roll"], r["roll"]), back.scenario == r.scenario
        ('ok', True, True)
        """
        out = Path(out_dir)
        npz = out / "result.npz"
        if not npz.is_file():
            raise FileNotFoundError(f"{out} holds no result.npz (run 'quadsmc run' first)")
        try:
            with np.load(npz, allow_pickle=False) as data:
                t = data["t"]
                meta = json.loads(str(data["__provenance__"]))
                # float64 in memory whatever was stored (`save`'s precision)
                signals = {
                    k: np.asarray(data[k], dtype=np.float64)
                    if data[k].dtype.kind == "f"
                    else data[k]
                    for k in data.files
                    if not k.startswith("__") and k != "t"
                }
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
            # a truncated or bit-flipped archive fails in zipfile, zlib or the npy header
            raise ConfigError(
                f"{npz} is truncated or corrupt ({type(exc).__name__}: {exc}): run "
                "'quadsmc run' into its folder again"
            ) from None
        scenario = Scenario.from_dict(read_scenario_file(str(out / "scenario.toml")))
        return cls(t, signals, meta.get("status", "ok"), meta.get("message", ""), scenario, meta)


def _label(name: str) -> str:
    unit = signal_unit(name)
    return f"{name} ({unit})" if unit else name


def _tumbled(t, signals, limit):
    """A rigid body has no attitude singularity, so the kernel integrates through any
    attitude; but the controllers' design model loses its thrust gain cos(phi)cos(theta)
    at pi/2, so a run whose roll or pitch (of the Euler view) leaves ``solver.attitude_limit``
    has lost control, as on the paper's model. Checked at the saved samples: the time is the
    first saved one outside the limit. Returns (t, signals, status, message), truncated to
    the samples before it."""
    hits = [
        (int(out[0]), name)
        for name in ("roll", "pitch")
        if (out := np.flatnonzero(np.abs(signals[name]) > limit)).size
    ]
    if not hits:
        return t, signals, "ok", ""
    first, name = min(hits)
    message = (
        f"diverged: |{name}| exceeded solver.attitude_limit {limit:g} rad at "
        f"t = {t[first]:.4f} s (rigid body, first saved sample outside: the vehicle "
        "tumbled)"
    )
    return t[:first], {k: v[:first] for k, v in signals.items()}, Status.DIVERGED.value, message


def _finite_only(t, signals, status, message):
    """A result holds only finite numbers: where a derived signal (a Lyapunov function,
    ||sigma||^2, ...) overflows although the states stayed within their limits, the result
    stops before the first such sample, and a run reported ok becomes diverged, naming the
    signal and the time. Returns (t, signals, status, message)."""
    first, culprit = t.size, ""
    for name, v in signals.items():
        a = np.asarray(v)
        if a.dtype.kind != "f" or a.shape[:1] != t.shape or a.size == 0:
            continue
        bad = ~np.isfinite(a.reshape(t.size, -1)).all(axis=1)
        if bad.any() and int(np.argmax(bad)) < first:
            first, culprit = int(np.argmax(bad)), name
    if not culprit:
        return t, signals, status, message
    what = f"{culprit} is not finite at t = {t[first]:.4f} s; the result stops before it"
    signals = {k: (v[:first] if np.shape(v)[:1] == t.shape else v) for k, v in signals.items()}
    if status == Status.OK.value:
        return t[:first], signals, Status.DIVERGED.value, f"diverged: {what}"
    return t[:first], signals, status, f"{message} ({what})"


def failure_message(info: np.ndarray, labels: Sequence[str], limits: np.ndarray) -> tuple[str, str]:
    """(status, message) of a run from the kernel's ``info`` row (status code, failing
    state, time, steps), its state ``labels`` and divergence ``limits``."""
    status_code, bad, t_fail, _ = info
    status = status_of(status_code).value
    if int(status_code) == STATUS_OK:
        return status, ""
    name = labels[int(bad)] if bad >= 0 else "state"
    if int(status_code) == STATUS_NONFINITE:
        return status, f"diverged: {name} became non-finite at t = {t_fail:.4f} s"
    return status, (
        f"diverged: |{name}| exceeded its limit {limits[int(bad)]:g} at t = {t_fail:.4f} s"
    )


__all__ = ["Result", "atomic_write", "atomic_write_text", "STATE_NAMES"]
