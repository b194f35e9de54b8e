"""A lane-vectorised RK4 integrator for batches of the ideal paper plant under ASOTBSMC.

The scalar kernel (`quadsmc.sim.scalar`) evaluates one run at a time and decides every
option of the controller at run time. This one advances ``LANES`` (16) runs at once: one
loop ``for b in range(LANES)`` per RK4 stage whose body is the whole closed loop of lane b,
straight-line code that LLVM vectorises (several runs per instruction). What makes that
possible (see docs/performance.md for the two attempts before it):

* the kernel is **specialised per option set**: the controller's switches (acceleration
  source, singularity remedy, regularisation, adaptation law, sgn() held or per stage),
  the channels that carry a ``rate_sine`` disturbance and whether the terminal exponent
  is 3/5 or 4/5 everywhere (`terminal_fifths`) are compile-time constants of a closure
  (`kernel_for`), so the body evaluates only what the runs use; numeric options (gains,
  use_norm_term's 0/1 weight, thrust bounds, ...) stay per-lane data;
* every per-lane quantity lives in one flat block array ``W`` indexed ``row * LANES + b``
  with ``LANES`` a compile-time constant: LLVM then proves the rows disjoint without a
  run-time check, and per-run scratch stays in local scalars;
* no diagnostics are computed (`quadsmc.sim.scalar.observe` re-evaluates them from the saved
  states), no inner loop and no libm call remain in the body: sin/cos and ``|s|^gamma``
  come from `quadsmc.core.vmath` (``|s|^gamma`` for gamma = 3/5 or 4/5 from a division-free
  fifth root, `_fifths`), square roots from ``sqrt(abs(.))``; the stage is inlined into
  the block's step loop (`_inline_into_callers`).

What depends on time only is evaluated by scalar code before each stage, so it is exactly
the scalar kernel's: the reference (`quadsmc.inputs.references.reference`, once per block and
passed to the lane loop as values when every run has the same table) and the time-only
disturbance terms. Runs differ
from the scalar kernel's only by the rounding of `quadsmc.core.vmath` (a few ulp; nothing
is contracted or reordered: `quadsmc.core.jit.FASTMATH`); see tests/sim/test_lanes.py for
the agreement measured.

Eligible (`option_key`, `batch_key`): the ideal plant (``dynamics.model = "paper"``,
ideal actuators and sensors, continuous control, no wind, no position loop), controller
``asotbsmc`` with the second layer, ``rotor_rate_model = "neglect"`` and an acceleration
source ``measured``, ``nominal`` or ``estimated``; disturbances of the four built-in
kinds. The baselines on the same ideal plant have a lane kernel of their own
(`quadsmc.sim.lanes.baselines`: the same plant, block loop and driver, each law's control
written for the lanes). Everything else runs the scalar kernel.
"""

from __future__ import annotations

from quadsmc.sim.lanes.baselines import (  # noqa: F401
    LANE_LAWS,
    BaselineLaneOptions,
    baseline_blocks,
    baseline_kernel_for,
    baseline_key,
)
from quadsmc.sim.lanes.blocks import (  # noqa: F401
    block_arrays,
    n_blocks,
    no_means,
    no_record,
    no_table,
    pack_blocks,
    time_table,
)
from quadsmc.sim.lanes.kernel import (  # noqa: F401
    _KERNELS,
    _KERNELS_LOCK,
    _build,
    kernel_for,
)
from quadsmc.sim.lanes.options import (  # noqa: F401
    _SHARED,
    LaneOptions,
    RunOptions,
    batch_key,
    chunk_key,
    option_key,
    same_residual,
    terminal_fifths,
)
from quadsmc.sim.lanes.rows import (  # noqa: F401
    _PLANT,
    C4,
    CHUNK,
    LANE_CONTROLLER,
    LANE_SOURCES,
    LANES,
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
    LS_INT,
    LS_K,
    LS_RED0,
    LS_RED1,
    LS_U,
    LS_ZETA,
    N_C,
    N_REC,
    N_ROWS,
    N_W,
    NY,
    Q_G,
    Q_GX,
    Q_GY,
    Q_IIX,
    Q_IIY,
    Q_IIZ,
    Q_IM,
    Q_INV_ARM,
    Q_INV_C,
    Q_INV_K,
    Q_RX,
    Q_RY,
    Q_RZ,
    R_A,
    R_C,
    R_DT,
    R_K,
    R_LIM,
    R_LIVE,
    R_M,
    R_P,
    R_REF,
    R_RS,
    R_SB,
    R_SIG,
    R_UB,
    R_UM,
    R_Y,
    REC_BUF,
    REC_SIGMA,
    REC_U,
    REC_Y,
    ROWS,
    ZO,
    L,
)
from quadsmc.sim.lanes.steps import (  # noqa: F401
    _diverged,
    _flush,
    _interval,
    _put,
    _record,
    _record_input,
    _ref16,
    _save,
    _save_means,
    _start,
    _table_inputs,
    _time_factor,
    _time_inputs,
    _time_table,
    _update,
    _weigh,
)
from quadsmc.sim.lanes.vector import (  # noqa: F401
    _adapt,
    _exp_mid,
    _fifths,
    _function_attribute,
    _ilog,
    _inline,
    _inline_into_callers,
    _irfifth,
    _pows,
    _residual,
    _second,
    _sign,
    _signed_speed,
    _surface,
    _wide_vectors,
)

# The package's modules, one concept each: rows (the layouts), options (which runs, the
# option sets), blocks (packing), vector (the lane loop's pieces), steps (the scalar code
# around it), plant (the ideal plant in one lane), kernel (the specialised integrator and
# its drivers), baselines (the baselines' stages). Every name stays reachable here.
from quadsmc.sim.status import STATUS_LIMIT, STATUS_NONFINITE, STATUS_OK  # noqa: F401
