"""3D animation of a saved run: the vehicle (body axes and rotors) along its path, with the
reference path. MP4 through ffmpeg when it is installed, GIF (Pillow) otherwise.

The vehicle is drawn from the run's Euler-form state (roll, pitch, yaw, x, y, altitude of
`quadsmc.vehicle.paper_model.STATE_NAMES`) with the rotor layout of `quadsmc.vehicle.rigid_body`, in
the paper's axes (x and y along -x_w and -y_w of the rigid body), enlarged by ``scale`` so
it stays visible along a path of metres.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from quadsmc.reports.figures import _FONT, _footer

#: Rotor positions in the body frame, in arm lengths (rotor 1 at -y, 2 at -x, 3 at +y,
#: 4 at +x; `quadsmc.vehicle.rigid_body`).
ROTORS = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
ROTOR_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd")


def _rotation(phi, theta, psi):
    """Body-to-world Z-Y-X rotation, expressed in the paper's axes (x, y mirrored)."""
    cf, sf, ct, st, cp, sp = (
        math.cos(phi),
        math.sin(phi),
        math.cos(theta),
        math.sin(theta),
        math.cos(psi),
        math.sin(psi),
    )
    r = np.array(
        [
            [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
            [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
            [-st, ct * sf, ct * cf],
        ]
    )
    mirror = np.diag([-1.0, -1.0, 1.0])
    return mirror @ r


def ffmpeg_available() -> bool:
    from matplotlib import animation

    return animation.writers.is_available("ffmpeg")


class _Scene:
    def __init__(self, result, scale=None, trail=True):
        self.r = result
        self.t = result.t
        self.p = np.column_stack([result["x"], result["y"], result["altitude"]])
        has_ref = "ref_x" in result.signals
        self.ref = (
            np.column_stack([result["ref_x"], result["ref_y"], result["ref_altitude"]])
            if has_ref
            else None
        )
        lo = self.p.min(axis=0)
        hi = self.p.max(axis=0)
        if self.ref is not None:
            lo = np.minimum(lo, self.ref.min(axis=0))
            hi = np.maximum(hi, self.ref.max(axis=0))
        span = max(float(np.max(hi - lo)), 1.0)
        centre = 0.5 * (lo + hi)
        self.lims = [(c - 0.6 * span, c + 0.6 * span) for c in centre]
        arm = result.scenario.plant.arm_length
        self.scale = scale if scale is not None else 0.1 * span / arm
        self.arm = arm * self.scale
        self.fig = Figure(figsize=(6.4, 5.6), layout="constrained")
        # the bottom strip is the footer's: the 3-D axes' tick labels stay above it
        self.fig.get_layout_engine().set(rect=(0.0, 0.045, 1.0, 0.955))  # type: ignore[union-attr,call-arg]
        self.ax = self.fig.add_subplot(projection="3d")
        ax = self.ax
        ax.set_xlim(*self.lims[0])
        ax.set_ylim(*self.lims[1])
        ax.set_zlim(*self.lims[2])
        ax.set_xlabel("x (m)", fontsize=_FONT)
        ax.set_ylabel("y (m)", fontsize=_FONT)
        ax.set_zlabel("altitude z (m)", fontsize=_FONT)
        if self.ref is not None:
            ax.plot(*self.ref.T, color="#000000", ls="--", lw=0.9, label="reference path")
        (self.trail,) = ax.plot([], [], [], color="#d62728", lw=1.2, label="path")
        self.arms = [ax.plot([], [], [], color="#333333", lw=2.0)[0] for _ in range(2)]
        self.rotors = [ax.plot([], [], [], color=c, lw=1.5)[0] for c in ROTOR_COLORS]
        self.axes = [
            ax.plot([], [], [], color=c, lw=1.0)[0] for c in ("#e41a1c", "#4daf4a", "#377eb8")
        ]
        self.title = ax.set_title("", fontsize=_FONT + 1)
        ax.legend(loc="upper left", fontsize=_FONT - 1)
        self.with_trail = trail
        _footer(self.fig, result, extra=f"vehicle drawn x{self.scale:.0f}")

    def draw(self, k):
        r = self.r
        rot = _rotation(r["roll"][k], r["pitch"][k], r["yaw"][k])
        c = self.p[k]
        pts = c + (rot @ (ROTORS.T * self.arm)).T
        for line, (a, b) in zip(self.arms, ((0, 2), (1, 3))):
            seg = np.array([pts[a], pts[b]])
            line.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
        ring = np.linspace(0.0, 2.0 * math.pi, 24)
        disc = np.column_stack([np.cos(ring), np.sin(ring), np.zeros_like(ring)]) * 0.35 * self.arm
        for line, p in zip(self.rotors, pts):
            circle = p + (rot @ disc.T).T
            line.set_data_3d(circle[:, 0], circle[:, 1], circle[:, 2])
        for line, col in zip(self.axes, rot.T):
            seg = np.array([c, c + 1.3 * self.arm * col])
            line.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
        if self.with_trail:
            self.trail.set_data_3d(self.p[: k + 1, 0], self.p[: k + 1, 1], self.p[: k + 1, 2])
        self.title.set_text(f"{r.scenario.name}: t = {self.t[k]:5.2f} s")
        return [*self.arms, *self.rotors, *self.axes, self.trail, self.title]


def frame_indices(t, fps, speed, max_frames):
    """Indices of the saved samples shown, one per 1/fps s of video at ``speed`` times real
    time, at most ``max_frames`` (the speed goes up to fit)."""
    duration = float(t[-1] - t[0])
    n = int(duration / speed * fps) + 1
    if n > max_frames:
        n = max_frames
    times = np.linspace(t[0], t[-1], max(n, 2))
    return np.unique(np.searchsorted(t, times).clip(0, t.size - 1))


def render_frame(result, time_s, path, *, scale=None):
    """One frame at ``time_s`` as a PNG (e.g. for the README).

    Parameters
    ----------
    result : Result
        A run (its roll, pitch, yaw, x, y and altitude; the reference path when it has x
        and y references).
    time_s : float
        Time of the frame, s: the first saved sample at or after it (the last one beyond
        the run).
    path : str or Path
        Image file to write (``.png``, ``.svg`` or ``.pdf``), atomically.
    scale : float, optional
        Enlargement of the drawn vehicle, dimensionless (default: its arm is a tenth of
        the path's extent).

    Returns
    -------
    pathlib.Path
        ``path``.

    Examples
    --------
    >>> import pathlib, tempfile, quadsmc
    >>> from quadsmc.reports.animate import render_frame
    >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=1"]))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     png = render_frame(r, 0.5, pathlib.Path(d) / "frame.png")
    ...     png.name, png.read_bytes()[1:4]
    ('frame.png', b'PNG')
    """
    from quadsmc.reports.figures import save_figure

    scene = _Scene(result, scale)
    k = int(np.searchsorted(result.t, time_s).clip(0, result.t.size - 1))
    scene.draw(k)
    return save_figure(scene.fig, path)


def animate(
    result, path, *, fps=15, speed=2.0, max_frames=400, scale=None, fmt=None, progress=False
):
    """Write the animation of ``result`` to ``path`` (``.mp4`` or ``.gif``; without ffmpeg an
    ``.mp4`` request falls back to ``.gif``, and the path written is returned). Written to a
    temporary file first, then moved into place.

    Parameters
    ----------
    result : Result
        A run with at least two saved samples.
    path : str or Path
        The video file; its suffix picks the format unless ``fmt`` is given.
    fps : int
        Frames per second of video, Hz.
    speed : float
        Simulated seconds per second of video, dimensionless (2: twice real time).
    max_frames : int
        Most frames written, frames; a long run is shown faster to fit.
    scale : float, optional
        Enlargement of the drawn vehicle, dimensionless (see `render_frame`).
    fmt : str, optional
        ``gif`` or ``mp4`` (default: from the suffix, ``gif`` without one).
    progress : bool
        A tqdm bar of the frames written, on stderr when it is a terminal.

    Returns
    -------
    pathlib.Path
        The file written (``.gif`` where an ``.mp4`` was asked for without ffmpeg).

    Raises
    ------
    ValueError
        Another format, or a result with fewer than two samples.

    Examples
    --------
    >>> import pathlib, tempfile, quadsmc
    >>> from PIL import Image
    >>> from quadsmc.reports.animate import animate
    >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=1"]))
    >>> with tempfile.TemporaryDirectory() as d:
    ...     gif = animate(r, pathlib.Path(d) / "run.gif", fps=5, max_frames=4)
    ...     with Image.open(gif) as im:
    ...         gif.name, im.n_frames              # 1 s at twice real time, 5 frames/s
    ('run.gif', 3)
    """
    from matplotlib import animation

    path = Path(path)
    fmt = fmt or path.suffix.lstrip(".").lower() or "gif"
    if fmt not in ("gif", "mp4"):
        raise ValueError(f"animation format {fmt!r}: use gif or mp4")
    if fmt == "mp4" and not ffmpeg_available():
        fmt = "gif"
        path = path.with_suffix(".gif")
    if result.t.size < 2:
        raise ValueError("the result holds fewer than two samples: nothing to animate")
    scene = _Scene(result, scale)
    idx = frame_indices(result.t, fps, speed, max_frames)
    anim = animation.FuncAnimation(
        scene.fig, lambda i: scene.draw(idx[i]), frames=len(idx), blit=False
    )
    writer = (
        animation.FFMpegWriter(fps=fps, bitrate=1800)
        if fmt == "mp4"
        else animation.PillowWriter(fps=fps)
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".{fmt}", dir=path.parent)
    os.close(fd)
    bar = None
    if progress:
        import sys

        from tqdm import tqdm

        bar = tqdm(total=len(idx), unit="frame", desc=path.name, file=sys.stderr, disable=None)
    try:
        anim.save(
            tmp,
            writer=writer,
            dpi=90,
            progress_callback=(lambda i, n: bar.update(1)) if bar is not None else None,
        )
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    finally:
        if bar is not None:
            bar.close()
    return path


__all__ = ["animate", "ffmpeg_available", "frame_indices", "render_frame"]
