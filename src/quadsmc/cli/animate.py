"""The ``animate`` command: a saved run as a 3D animation or one frame."""

from __future__ import annotations

import argparse
from pathlib import Path

from quadsmc.cli.common import say
from quadsmc.sim.result import Result

# The reports and studies are imported in the commands that use them (matplotlib, plotly,
# pandas, pyarrow, dask): ``quadsmc --version`` and a mistyped option answer at once.


def _animate(args: argparse.Namespace) -> int:
    """``quadsmc animate``: the saved run as MP4 or GIF, or one frame as PNG."""
    from quadsmc.reports.animate import animate, ffmpeg_available, render_frame

    for name, value, low in (("--fps", args.fps, 1), ("--max-frames", args.max_frames, 2)):
        if value < low:
            raise ValueError(f"{name} = {value} must be >= {low}")
    if not args.speed > 0:
        raise ValueError(f"--speed = {args.speed} must be > 0")
    if not Path(args.result).is_dir():
        raise ValueError(f"result {args.result!r} is not a directory written by 'quadsmc run'")
    result = Result.load(args.result)
    if args.frame is not None and not (result.t[0] <= args.frame <= result.t[-1]):
        raise ValueError(
            f"--frame {args.frame:g}: the run saved in {args.result!r} spans "
            f"{result.t[0]:g} to {result.t[-1]:g} s"
        )
    if args.frame is not None:
        out = Path(args.out or Path(args.result) / f"frame_{args.frame:g}s.png")
        if out.suffix.lower() != ".png":
            raise ValueError(f"--out {str(out)!r}: a single frame is written as .png")
        say(args)(f"wrote {render_frame(result, args.frame, out)}")
        return 0
    default = "animation.mp4" if ffmpeg_available() else "animation.gif"
    out = Path(args.out or Path(args.result) / default)
    if out.suffix.lower() not in (".mp4", ".gif"):
        raise ValueError(f"--out {str(out)!r} must end in .mp4 or .gif")
    written = animate(
        result,
        out,
        fps=args.fps,
        speed=args.speed,
        max_frames=args.max_frames,
        progress=not args.quiet,
    )
    note = "" if written == out else " (no ffmpeg here: GIF instead of MP4)"
    say(args)(f"wrote {written}{note}")
    return 0
