/*
 * quadsmc_asotbsmc.h - the proposed controller of quadsmc (the paper's adaptive
 * second-order terminal backstepping sliding-mode law, eqs. 25-45, with the corrections
 * of quadsmc's docs/errata.md) as portable flight code.
 *
 * C99, single precision, no dynamic memory, no globals: one qsmc_controller per vehicle.
 * It runs at a fixed control period: each qsmc_step reads the measured attitude, altitude
 * and their rates and the reference with three derivatives, returns the input to hold
 * until the next step, and advances the controller's states by one forward-Euler step
 * over the period, exactly as quadsmc's sampled control does (quadsmc.sim.scalar
 * .integrate._sample). The channel accelerations come from a linear extended-state
 * observer on the measured rates and the commanded input (quadsmc's
 * acceleration_source = "observer"); nothing else is measured.
 *
 * Held to quadsmc's Python implementation (quadsmc.controllers.asotbsmc_law) by
 * tests/interop/test_flight_c.py: from the same state and measurement one step agrees to
 * float32 rounding, and in quadsmc's sampled loop it flies paper-realistic and
 * figure-eight. `quadsmc export-c SCENARIO` writes these files and the scenario's gains.
 *
 * Channels: 0 roll, 1 pitch, 2 yaw, 3 altitude. Units SI: rad, m, s, N, N m.
 * Output u: roll, pitch, yaw torques (N m) and collective thrust (N).
 */
#ifndef QUADSMC_ASOTBSMC_H
#define QUADSMC_ASOTBSMC_H

#ifdef __cplusplus
extern "C" {
#endif

#define QSMC_VERSION 1

/* Design model (quadsmc.vehicle.params.PlantParams.pack order, the entries the law reads). */
typedef struct {
    float gravity;        /* g, m/s^2 */
    float inv_inertia[3]; /* 1/Ix, 1/Iy, 1/Iz, 1/(kg m^2) */
    float inv_mass;       /* 1/m, 1/kg */
    float ratio[3];       /* (Iy-Iz)/Ix, (Iz-Ix)/Iy, (Ix-Iy)/Iz, eq. (18) */
    float gyro[2];        /* Jp/Ix, Jp/Iy: rotor gyroscopic terms of eq. (18) */
    float inv_arm;        /* 1/l, 1/m */
    float inv_moment;     /* 1/c, moment factor's reciprocal */
    float inv_thrust;     /* 1/k, thrust factor's reciprocal, rad^2 s^-2 N^-1 */
} qsmc_model;

enum { QSMC_NORM_ADDITIVE = 0, QSMC_NORM_FLOOR = 1 };
enum { QSMC_SINGULARITY_BAND = 0, QSMC_SINGULARITY_THRESHOLD = 1 };
enum { QSMC_ADAPT_PAPER = 0, QSMC_ADAPT_PLESTAN = 1, QSMC_ADAPT_DEADZONE = 2, QSMC_ADAPT_LEAKAGE = 3 };

/* Gains and options (quadsmc.controllers.asotbsmc.ASOTBSMC's fields of the same names). */
typedef struct {
    float alpha[4], eta[4], beta[4], gamma[4]; /* eqs. (28), (32), (35) */
    float b1[4], b2[4];                        /* eq. (45) */
    float adaptation_rate[4];                  /* v_i of eq. (42) */
    float initial_gain[4];                     /* k_hat_i(0) */
    float observer_bandwidth[4];               /* omega_o, rad/s */
    float zeta_gain[4];                        /* kappa of eq. (28); the paper's is 1 */
    int norm_regularisation;                   /* QSMC_NORM_* (eq. 43) */
    float norm_epsilon;
    int singularity_remedy;                    /* QSMC_SINGULARITY_* (eq. 37) */
    float singularity_epsilon;
    int adaptation_law;                        /* QSMC_ADAPT_* (eq. 42) */
    float adaptation_threshold, adaptation_floor, adaptation_leakage;
    int adaptation_freeze;                     /* 1: eq. (42) stops at a thrust bound */
    int use_norm_term, use_adaptation;         /* 1: as the paper */
    float thrust_min, thrust_max;              /* N; anti-windup of the integrated thrust */
    float period;                              /* control period, s */
    qsmc_model model;
} qsmc_params;

/* The controller's states (quadsmc.controllers.asotbsmc.STATE's of the same names). */
typedef struct {
    float zeta[4];            /* eq. (25): zeta' = e */
    float int_z1[4];          /* integral of z1, eq. (32) */
    float u[4];               /* the integrated control, eq. (39) */
    float k_hat[4];           /* eq. (42) */
    float eso_rate[4];        /* observer's rate estimate */
    float eso_disturbance[4]; /* observer's lumped disturbance estimate */
} qsmc_state;

typedef struct {
    float angle[4]; /* measured roll, pitch, yaw (rad), altitude (m) */
    float rate[4];  /* their measured rates */
} qsmc_measurement;

typedef struct {
    float r[4][4]; /* per channel: r, r', r'', r''' */
} qsmc_reference;

/* Diagnostics of the last step (what quadsmc records as sigma_*, accel_used_*). */
typedef struct {
    float sigma[4];
    float accel[4];
} qsmc_diagnostics;

typedef struct {
    qsmc_params p;
    qsmc_state x;
    qsmc_diagnostics d;
    /* singularity band's coefficients, from the gains (qsmc_init) */
    float band_r1[4], band_r2[4], threshold_slope[4];
} qsmc_controller;

/* Copy and check the parameters; 0 on success, else the 1-based index of the first bad
 * field group (see quadsmc_asotbsmc.c). Leaves the state zero: call qsmc_reset. */
int qsmc_init(qsmc_controller *c, const qsmc_params *p);

/* Initial state at the measured attitude: u = (0, 0, 0, m g / (cos phi cos theta)),
 * k_hat = initial_gain, the observer at the measured rates with no disturbance. */
void qsmc_reset(qsmc_controller *c, const qsmc_measurement *m);

/* One control period: writes the input to hold (thrust within its bounds) to u_out and
 * advances the state. */
void qsmc_step(qsmc_controller *c, const qsmc_measurement *m, const qsmc_reference *r,
               float u_out[4]);

/* Sizes, for bindings that check their copy of the structs. */
unsigned qsmc_sizeof_params(void);
unsigned qsmc_sizeof_state(void);
unsigned qsmc_sizeof_controller(void);

#ifdef __cplusplus
}
#endif
#endif
