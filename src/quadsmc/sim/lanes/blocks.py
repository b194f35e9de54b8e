"""Packed runs into the lane kernel's block arrays (`block_arrays`, `pack_blocks`) and the
placeholders of the arguments a call does not use (`no_table`, `no_record`, `no_means`)."""

from __future__ import annotations

import numpy as np

from quadsmc.controllers import asotbsmc as A
from quadsmc.inputs.references import N_REF
from quadsmc.sim.lanes.rows import (
    _PLANT,
    LP_AFLOOR,
    LP_ALEAK,
    LP_ALPHA,
    LP_ATHR,
    LP_B1,
    LP_B2,
    LP_BETA,
    LP_ETA,
    LP_GAMMA,
    LP_IX,
    LP_IY,
    LP_IZ,
    LP_LAM0,
    LP_LAM1,
    LP_LIP,
    LP_NEPS,
    LP_R1C,
    LP_R2C,
    LP_SEPS,
    LP_THR,
    LP_TMAX,
    LP_TMIN,
    LP_USE_UN,
    LP_V,
    N_C,
    N_ROWS,
    N_W,
    NY,
    R_C,
    R_LIM,
    R_LIVE,
    R_M,
    R_P,
    R_Y,
    L,
)
from quadsmc.sim.lanes.steps import _time_table
from quadsmc.vehicle.paper_model import P_INV_IX, P_INV_IY, P_INV_IZ


def pack_blocks(packs):
    """Block arrays W (blocks, N_W) for packed runs; the last block is padded with copies
    of the last run (never reported)."""
    return block_arrays(
        np.stack([p.y0 for p in packs]),
        np.stack([p.pp for p in packs]),
        np.stack([p.cp for p in packs]),
        packs[0].limits,
    )


def n_blocks(n_runs: int) -> int:
    """Blocks of `LANES` runs that ``n_runs`` runs take (the last one padded)."""
    return -(-n_runs // L)


def block_arrays(y0, pp, cp, limits):
    """`pack_blocks` from the runs' stacked initial states (runs, NY), plant (runs, ...)
    and controller (runs, N_CPARAM) parameters and the batch's divergence limits (NY,)."""
    n = y0.shape[0]
    nblk = n_blocks(n)
    pad = np.minimum(np.arange(nblk * L), n - 1)
    y0, pp, cp = y0[pad], pp[pad], cp[pad]
    W = np.zeros((nblk * L, N_ROWS))  # (run, row), transposed to (block, row, lane) below
    W[:, R_Y : R_Y + NY] = y0
    W[:, R_P : R_P + 13] = pp[:, list(_PLANT)]
    W[:, R_M : R_M + 13] = cp[:, [A.C_MODEL + k for k in _PLANT]]
    c = W[:, R_C : R_C + N_C]
    for g, off in (
        (LP_ALPHA, A.C_ALPHA),
        (LP_ETA, A.C_ETA),
        (LP_BETA, A.C_BETA),
        (LP_GAMMA, A.C_GAMMA),
        (LP_B1, A.C_B1),
        (LP_B2, A.C_B2),
        (LP_V, A.C_V),
        (LP_LIP, A.C_LIP),
    ):
        c[:, g : g + 4] = cp[:, off : off + 4]
    eps = cp[:, A.C_SEPS]
    for i in range(4):
        gam = cp[:, A.C_GAMMA + i]
        # the scalar kernel's own expressions (libm pow), evaluated once per run
        c[:, LP_R1C + i] = (2.0 - gam) * eps ** (gam - 1.0)
        c[:, LP_R2C + i] = (gam - 1.0) * eps ** (gam - 2.0)
        c[:, LP_THR + i] = gam * eps ** (gam - 1.0)
    for g, off in (
        (LP_NEPS, A.C_NEPS),
        (LP_SEPS, A.C_SEPS),
        (LP_ATHR, A.C_ATHR),
        (LP_AFLOOR, A.C_AFLOOR),
        (LP_ALEAK, A.C_ALEAK),
        (LP_LAM0, A.C_RED0),
        (LP_LAM1, A.C_RED1),
        (LP_USE_UN, A.C_USE_UN),
        (LP_TMIN, A.C_TMIN),
        (LP_TMAX, A.C_TMAX),
    ):
        c[:, g] = cp[:, off]
    c[:, LP_IX] = 1.0 / cp[:, A.C_MODEL + P_INV_IX]
    c[:, LP_IY] = 1.0 / cp[:, A.C_MODEL + P_INV_IY]
    c[:, LP_IZ] = 1.0 / cp[:, A.C_MODEL + P_INV_IZ]
    W[:, R_LIM : R_LIM + NY] = limits  # the scalar kernel's limits of the batch
    W[:n, R_LIVE] = 1.0
    return np.ascontiguousarray(W.reshape(nblk, L, N_ROWS).transpose(0, 2, 1)).reshape(nblk, N_W)


def no_table():
    """The ``ttab`` argument of a kernel call that evaluates its own time inputs."""
    return np.zeros((0, 3, 1))


def time_table(rtab, dtab, t0, dt, n_steps):
    """The time inputs of every step (`_time_table`) for runs with the reference table
    ``rtab`` and disturbance table ``dtab`` but for the amplitudes: a kernel call's
    ``ttab``, to compute once for many calls (3 x (16 + rows) doubles per step)."""
    tab = np.zeros((n_steps, 3, 16 + dtab.shape[0]))
    _time_table(tab, rtab, dtab, t0, dt, 0, n_steps, np.zeros(N_REF))
    return tab


def no_record():
    """The ``rec`` argument of a kernel call that saves states instead of recording."""
    return np.zeros((1, 0, 0))


def no_means():
    """The ``means`` argument of a recording kernel call (the record holds the inputs)."""
    return np.zeros((1, 0, 4))
