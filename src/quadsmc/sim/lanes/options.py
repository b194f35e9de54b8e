"""Which runs the lane kernel takes, and its compile-time option sets: `option_key` of one
packed run (`RunOptions`), `batch_key` of a batch and `chunk_key` of a Monte Carlo chunk
(`LaneOptions`, one compiled kernel each)."""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from quadsmc.controllers import asotbsmc as A
from quadsmc.inputs.disturbances import DIST_PULSE, DIST_RATE_SINE, DR
from quadsmc.sim.lanes.rows import LANE_SOURCES, NY
from quadsmc.vehicle.assembly import E
from quadsmc.vehicle.paper_model import P_INV_ARM, P_INV_C, P_INV_K


# ---- eligibility and option set -------------------------------------------------------
class RunOptions(NamedTuple):
    """The compile-time options of one packed run (`option_key`)."""

    source: int  #: acceleration source (`quadsmc.controllers.asotbsmc.ACC_SOURCES`)
    remedy: int  #: singularity remedy (``SINGULARITY_REMEDIES``)
    regularisation: int  #: norm regularisation (``NORM_REGULARISATIONS``)
    law: int  #: adaptation law (``ADAPTATION_LAWS``)
    adapt: int  #: 1 when the gain adapts
    held: bool  #: sgn() held over each RK4 step
    rate_sine_mask: int  #: bit per disturbance channel with a rate_sine term
    same_residual: bool  #: the design model's residual rotor speed is the plant's
    terminal_fifths: int  #: gamma = p/5 on every channel (p = 3 or 4), else 0


class LaneOptions(NamedTuple):
    """The compile-time options of a batch (`batch_key`, `chunk_key`): one lane kernel is
    compiled per value (`kernel_for`; `_build` takes them in this order)."""

    source: int
    remedy: int
    regularisation: int
    law: int
    adapt: int
    held: bool
    rate_sine_mask: int  #: the runs' masks merged
    same_residual: bool  #: every run's
    shared_reference: bool  #: every run has the same reference table (once per block)
    terminal_fifths: int  #: every run's, else 0


#: The options every run of a batch must share (the others are merged).
_SHARED = RunOptions._fields[:6]
assert _SHARED == LaneOptions._fields[:6]  # the two share their leading fields


def _shared_of(key: tuple) -> dict[str, Any]:
    """The options of ``key`` that every run of a batch must share, by name."""
    return dict(zip(_SHARED, key[: len(_SHARED)]))


def option_key(pack, held):
    """The compile-time option set of one packed run (`RunOptions`), or None when the lane
    kernel cannot run it."""
    pp, cp = pack.pp, pack.cp
    if pack.cid != A.ASOTBSMC.kernel_id or pp[E.ideal] != 1.0 or pack.y0.size != NY:
        return None
    if cp.size != A.N_CPARAM or cp[A.C_SECOND_LAYER] != 1.0 or cp[A.C_ORATE] != 0.0:
        return None
    if np.any(cp[A.C_PR_ZETA : A.C_PR_OUTSIDE + 1] != 0.0):
        return None  # the printed forms of the law (docs/errata.md) run on the scalar kernel
    if np.any(cp[A.C_ZG : A.C_ZG + 4] != 1.0):
        return None  # eq. (28) with zeta_gain (the lane kernel has the paper's weight 1)
    if cp[A.C_ASAT] != 0.0 and (math.isfinite(cp[A.C_TMIN]) or math.isfinite(cp[A.C_TMAX])):
        return None  # conditional adaptation at a finite thrust bound: the scalar kernel's
    src = int(cp[A.C_ACC])
    if src not in LANE_SOURCES:
        return None
    kinds = pack.dtab[:, DR.kind].astype(int)
    if np.any((kinds < 0) | (kinds > DIST_PULSE)):
        return None
    chans = pack.dtab[:, DR.channel].astype(int)
    mask = 0
    for ch, kind in zip(chans, kinds):
        if kind == DIST_RATE_SINE:
            mask |= 1 << ch
    # The design model's residual rotor speed equals the plant's when both have the same
    # mixer and rotors and the thrust is unbounded (then the plant gets u itself).
    same = same_residual(pp[None], cp[None])
    return RunOptions(
        source=src,
        remedy=int(cp[A.C_SING]),
        regularisation=int(cp[A.C_NREG]),
        law=int(cp[A.C_ALAW]),
        adapt=int(cp[A.C_USE_ADAPT] != 0.0),
        held=bool(held),
        rate_sine_mask=int(mask),
        same_residual=bool(same),
        terminal_fifths=terminal_fifths(cp[None]),
    )


def terminal_fifths(cp):
    """p when every run of stacked controller parameters (runs, N_CPARAM) has the terminal
    exponent gamma = p / 5 on all four channels with p = 3 or 4 (the paper's 0.6, or 0.8),
    else 0: the stage then takes |s|^gamma from a fifth root (`_fifths`) rather than from
    log and exp."""
    g = cp[:, A.C_GAMMA : A.C_GAMMA + 4]
    for p in (3, 4):
        if np.all(g == p / 5.0):
            return p
    return 0


def same_residual(pp, cp):
    """Whether the design model's residual rotor speed equals the plant's for every run of
    stacked plant (runs, ...) and controller (runs, N_CPARAM) parameters: the same mixer
    and rotors, and an unbounded thrust (then the plant gets u itself)."""
    return bool(
        all(np.all(cp[:, A.C_MODEL + k] == pp[:, k]) for k in (P_INV_C, P_INV_ARM, P_INV_K))
        and np.all(cp[:, A.C_TMIN] == -math.inf)
        and np.all(cp[:, A.C_TMAX] == math.inf)
    )


def batch_key(packs, held):
    """The option set shared by every run (`LaneOptions`), or None: `option_key` with the
    rate_sine masks merged, the residual rotor speed and the terminal exponent in fifths
    kept only where every run has them, and whether every run has the same reference
    table. `kernel_for` takes it."""
    keys = [option_key(p, held) for p in packs]
    if any(k is None for k in keys):
        return None
    first = keys[0]
    if any(k[: len(_SHARED)] != first[: len(_SHARED)] for k in keys):
        return None
    mask = 0
    for k in keys:
        mask |= k.rate_sine_mask
    rshared = all(
        p.rtab.shape == packs[0].rtab.shape and np.array_equal(p.rtab, packs[0].rtab) for p in packs
    )
    fifths = first.terminal_fifths
    return LaneOptions(
        **_shared_of(first),
        rate_sine_mask=mask,
        same_residual=all(k.same_residual for k in keys),
        shared_reference=rshared,
        terminal_fifths=fifths if all(k.terminal_fifths == fifths for k in keys) else 0,
    )


def chunk_key(key, pp, cp):
    """The option set (`LaneOptions`) of a batch whose runs share the reference table and
    the option set ``key`` (`option_key`) but for the values in their stacked plant
    (runs, ...) and controller (runs, N_CPARAM) parameters: what `batch_key` gives them,
    from the arrays."""
    key = RunOptions(*key)
    return LaneOptions(
        **_shared_of(key),
        rate_sine_mask=key.rate_sine_mask,
        same_residual=same_residual(pp, cp),
        shared_reference=True,
        terminal_fifths=terminal_fifths(cp),
    )
