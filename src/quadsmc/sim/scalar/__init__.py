"""The compiled closed loop and its fixed-step RK4 integrator over a batch of runs.

Closed-loop state y = [plant x (12), controller z (n_z)]. A single run is a batch of one:
every entry point takes arrays with a leading run axis. Parameters arrive packed into flat
float arrays (one row per run) so no Python object enters the hot loop.
"""

from __future__ import annotations

# The package's modules: closed_loop (the right-hand side and its stage values), integrate
# (RK4 and sampled control), observe (what a saved sample shows). Every name stays
# reachable here, as are the names the former module imported that scripts used.
from quadsmc.controllers._dispatch import MAX_CSTATE, MAX_DIAG  # noqa: F401
from quadsmc.inputs.references import N_REF  # noqa: F401
from quadsmc.sim.scalar.closed_loop import (  # noqa: F401
    N_GENERAL,
    N_VIEW,
    N_X,
    STAGE,
    WK_CDV,
    WK_CTRIG,
    WK_CV,
    WK_DPOS,
    WK_F,
    WK_TDV,
    WK_TV,
    WK_W,
    W,
    _general_rhs,
    closed_loop_rhs,
    rhs_single,
)
from quadsmc.sim.scalar.integrate import (  # noqa: F401
    N_KERNEL_MEANS,
    N_SAMPLED,
    N_SCRATCH,
    SAMPLED,
    SD,
    _accumulate,
    _check,
    _sample,
    _write_means,
    integrate_batch,
    integrate_one,
)
from quadsmc.sim.scalar.observe import (  # noqa: F401
    M_INPUT,
    M_SPEED,
    M_THRUST,
    N_MEANS,
    _stage_signals,
    observe,
    rotor_signals,
)
