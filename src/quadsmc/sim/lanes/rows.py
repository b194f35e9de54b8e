"""The lane kernel's layouts, declared once: the block array W's rows (`ROWS`), the
controller's rows in it (`LANE_CONTROLLER`), the plant parameters a lane reads (`_PLANT`,
``Q_*``), the record's signals (``REC_*``) and the block and chunk sizes."""

from __future__ import annotations

from quadsmc.controllers import asotbsmc as A
from quadsmc.core.layout import Layout
from quadsmc.vehicle.paper_model import (
    P_G,
    P_GYRO_X,
    P_GYRO_Y,
    P_INV_ARM,
    P_INV_C,
    P_INV_IX,
    P_INV_IY,
    P_INV_IZ,
    P_INV_K,
    P_INV_MASS,
    P_RATIO_X,
    P_RATIO_Y,
    P_RATIO_Z,
)

#: Runs per block: the lane loop's trip count, a compile-time constant (four 4-wide AVX2
#: vectors; 16 rather than 8 halves the per-block scalar work per run, measured 5 % faster).
LANES = 16


L = LANES


# ---- the block array W, declared once -------------------------------------------------
NY = 12 + A.N_CSTATE  # closed-loop state


#: The plant parameters a lane reads (13), in this order, for the plant and for the
#: controller's design model; ``Q_*`` index them.
_PLANT = (
    P_INV_C,
    P_INV_ARM,
    P_INV_K,
    P_RATIO_X,
    P_RATIO_Y,
    P_RATIO_Z,
    P_GYRO_X,
    P_GYRO_Y,
    P_G,
    P_INV_IX,
    P_INV_IY,
    P_INV_IZ,
    P_INV_MASS,
)


(Q_INV_C, Q_INV_ARM, Q_INV_K, Q_RX, Q_RY, Q_RZ, Q_GX, Q_GY, Q_G, Q_IIX, Q_IIY, Q_IIZ, Q_IM) = range(
    len(_PLANT)
)


#: The controller's parameters in a lane (rows of `ROWS`'s ``controller``): the
#: proposed controller's per-channel parameters (`quadsmc.controllers.asotbsmc.PARAMS`:
#: v is adaptation_rate, lip the differentiator's Lipschitz constants), the singularity
#: band's coefficients r1c, r2c and threshold thr (precomputed per run, `block_arrays`),
#: then its scalars and the design model's inertias (not their inverses).
LANE_CONTROLLER = Layout(
    "LaneController",
    (
        *(
            (f, 4)
            for f in ("alpha", "eta", "beta", "gamma", "b1", "b2", "v", "lip", "r1c", "r2c", "thr")
        ),
        *(
            (f, 1)
            for f in (
                "norm_epsilon",
                "singularity_epsilon",
                "adaptation_threshold",
                "adaptation_floor",
                "adaptation_leakage",
                "lambda0",
                "lambda1",
                "use_norm_term",
                "thrust_min",
                "thrust_max",
                "ix",
                "iy",
                "iz",
            )
        ),
    ),
    module=__name__,
)


C4 = tuple(f for f, w in LANE_CONTROLLER.fields if w == 4)


(
    LP_ALPHA, LP_ETA, LP_BETA, LP_GAMMA, LP_B1, LP_B2, LP_V, LP_LIP, LP_R1C, LP_R2C, LP_THR,
    LP_NEPS, LP_SEPS, LP_ATHR, LP_AFLOOR, LP_ALEAK, LP_LAM0, LP_LAM1, LP_USE_UN, LP_TMIN,
    LP_TMAX, LP_IX, LP_IY, LP_IZ,
) = LANE_CONTROLLER.offsets  # fmt: skip


N_C = LANE_CONTROLLER.size


#: Rows of the block array W (each row holds LANES values, one per run of the block): the
#: state, the previous stage's derivative, k1 + 2 k2 + 2 k3 (+ k4), the held signs (sigma
#: 0..3, differentiator 4..7), the reference (roll, pitch, yaw, altitude, 4 orders each),
#: the time-only disturbance and the summed rate_sine amplitude per channel (6 each), the
#: plant's and the design model's parameters (`_PLANT`), the controller's
#: (`LANE_CONTROLLER`), each state's divergence limit, 1 while the lane's run is alive and
#: reported (else 0), the stage's sigma per channel (for the record), the step's
#: RK4-weighted sum of the stage inputs and the saved interval's sum of those.
ROWS = Layout(
    "LaneRows",
    (
        ("state", NY),
        ("stage_derivative", NY),
        ("rk4_sum", NY),
        ("held_signs", 8),
        ("reference", 16),
        ("time_disturbance", 6),
        ("rate_sine_amplitude", 6),
        ("plant", len(_PLANT)),
        ("design_model", len(_PLANT)),
        ("controller", N_C),
        ("limits", NY),
        ("live", 1),
        ("stage_sigma", 4),
        ("step_input_sum", 4),
        ("interval_input_sum", 4),
    ),
    module=__name__,
)


(
    R_Y, R_K, R_A, R_SB, R_REF, R_DT, R_RS, R_P, R_M, R_C, R_LIM, R_LIVE, R_SIG, R_UB, R_UM,
) = ROWS.offsets  # fmt: skip


N_ROWS = ROWS.size


N_W = N_ROWS * L


ZO = 12


LS_ZETA, LS_INT, LS_U, LS_K = ZO + A.Z_ZETA, ZO + A.Z_INT, ZO + A.Z_U, ZO + A.Z_K


LS_RED0, LS_RED1 = ZO + A.Z_RED0, ZO + A.Z_RED1


#: Acceleration sources this kernel has (the accelerometer's needs the general path).
LANE_SOURCES = (0, 1, 2)


#: Steps whose time inputs `_time_table` evaluates at once (3 x 20 doubles per step: 0.5 MB
#: for the paper's tables, in cache while the blocks use it).
CHUNK = 2048


#: Signals `_record` keeps per sample (rows of the record, N_REC x LANES, one per signal
#: and lane, each a time series): the four outputs (roll, pitch, yaw, altitude) and the
#: four sigma of eq. (35) at the sample, and the four inputs averaged over the saved
#: interval that starts there as the plant integrated them (`_record_input`; at the last
#: sample, which has no interval after it, the input applied at that instant).
REC_Y, REC_U, REC_SIGMA = 0, 4, 8


N_REC = 12


#: Samples `_record` gathers per block before writing them to the record (each signal's
#: row of the record is a time series: writing one sample at a time would touch N_REC x
#: LANES pages per sample).
REC_BUF = 64
