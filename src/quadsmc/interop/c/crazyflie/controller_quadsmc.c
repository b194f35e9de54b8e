/*
 * controller_quadsmc.c - quadsmc's proposed controller as a Crazyflie 2.x out-of-tree
 * controller (the firmware's app layer: controllerOutOfTreeInit / Test / controllerOutOfTree,
 * selected with the parameter stabilizer.controller = 5, "OutOfTree").
 *
 * Written by `quadsmc export-c SCENARIO --out DIR`, with DIR/quadsmc_gains.h holding that
 * scenario's gains. Build and flash: see DIR/README.md. The adapter only converts units and
 * frames; the law is quadsmc_asotbsmc.c, held to quadsmc's Python implementation by its
 * software-in-the-loop tests. It has NOT flown on hardware from quadsmc's side: check the
 * signs below against your firmware version before the first flight, on a tether.
 *
 * Frames and units (firmware 2023+): state->attitude in degrees, with the legacy pitch sign
 * (QSMC_CF_PITCH_SIGN), sensors->gyro in deg/s, state->position/velocity in m and m/s
 * (z up); setpoint->attitude in degrees, setpoint->position.z, velocity.z, acceleration.z
 * in SI. The output is force and torque (controlModeForceTorque): thrustSi in N,
 * torqueX/Y/Z in N m about body x, y, z, as quadsmc's u = (tau_phi, tau_theta, tau_psi, T).
 */
#include <stdbool.h>
#include <stdint.h>

#include "app.h"
#include "controller.h"
#include "log.h"
#include "param.h"
#include "stabilizer_types.h"

#include "quadsmc_asotbsmc.h"
#include "quadsmc_gains.h"

/* The state estimate's pitch is the legacy "nose-down positive" one on the Crazyflie. */
#ifndef QSMC_CF_PITCH_SIGN
#define QSMC_CF_PITCH_SIGN (-1.0f)
#endif
/* The controller runs at the attitude loop's rate; it must match the exported period. */
#ifndef QSMC_CF_RATE
#define QSMC_CF_RATE ATTITUDE_RATE
#endif

#define QSMC_DEG (0.017453292519943295f)

static qsmc_controller qsmc;
static bool qsmc_started;
static float qsmc_log_u[4];

void appMain(void) {}

void controllerOutOfTreeInit(void)
{
    qsmc_started = false;
    (void)qsmc_init(&qsmc, &QSMC_GAINS);
}

bool controllerOutOfTreeTest(void)
{
    /* the exported period must be the loop's: 1 / QSMC_CF_RATE */
    const float period = 1.0f / (float)QSMC_CF_RATE;
    return qsmc_init(&qsmc, &QSMC_GAINS) == 0 && QSMC_GAINS.period > 0.999f * period &&
           QSMC_GAINS.period < 1.001f * period;
}

static void measure(const sensorData_t *sensors, const state_t *state, qsmc_measurement *m)
{
    m->angle[0] = state->attitude.roll * QSMC_DEG;
    m->angle[1] = QSMC_CF_PITCH_SIGN * state->attitude.pitch * QSMC_DEG;
    m->angle[2] = state->attitude.yaw * QSMC_DEG;
    m->angle[3] = state->position.z;
    /* body rates as the Euler rates: the small-angle reading of quadsmc's eq. (16) model */
    m->rate[0] = sensors->gyro.x * QSMC_DEG;
    m->rate[1] = sensors->gyro.y * QSMC_DEG;
    m->rate[2] = sensors->gyro.z * QSMC_DEG;
    m->rate[3] = state->velocity.z;
}

void controllerOutOfTree(control_t *control, const setpoint_t *setpoint,
                         const sensorData_t *sensors, const state_t *state,
                         const stabilizerStep_t stabilizerStep)
{
    control->controlMode = controlModeForceTorque;
    if (!RATE_DO_EXECUTE(QSMC_CF_RATE, stabilizerStep)) return; /* hold the last output */
    qsmc_measurement m;
    qsmc_reference r = {{{0.0f}}};
    measure(sensors, state, &m);
    if (setpoint->mode.z == modeDisable) {
        /* not flying: no output, and restart from the measured state when it does */
        qsmc_started = false;
        control->thrustSi = 0.0f;
        control->torqueX = control->torqueY = control->torqueZ = 0.0f;
        return;
    }
    if (!qsmc_started) {
        qsmc_reset(&qsmc, &m);
        qsmc_started = true;
    }
    /* references: attitude setpoints (their derivatives 0), altitude with velocity and
     * acceleration from the high-level commander (jerk 0) */
    r.r[0][0] = setpoint->attitude.roll * QSMC_DEG;
    r.r[1][0] = QSMC_CF_PITCH_SIGN * setpoint->attitude.pitch * QSMC_DEG;
    r.r[2][0] = setpoint->attitude.yaw * QSMC_DEG;
    r.r[3][0] = setpoint->position.z;
    r.r[3][1] = setpoint->velocity.z;
    r.r[3][2] = setpoint->acceleration.z;
    qsmc_step(&qsmc, &m, &r, qsmc_log_u);
    control->torqueX = qsmc_log_u[0];
    control->torqueY = qsmc_log_u[1];
    control->torqueZ = qsmc_log_u[2];
    control->thrustSi = qsmc_log_u[3];
}

LOG_GROUP_START(quadsmc)
LOG_ADD(LOG_FLOAT, tau_roll, &qsmc_log_u[0])
LOG_ADD(LOG_FLOAT, tau_pitch, &qsmc_log_u[1])
LOG_ADD(LOG_FLOAT, tau_yaw, &qsmc_log_u[2])
LOG_ADD(LOG_FLOAT, thrust, &qsmc_log_u[3])
LOG_ADD(LOG_FLOAT, k_hat_z, &qsmc.x.k_hat[3])
LOG_ADD(LOG_FLOAT, sigma_z, &qsmc.d.sigma[3])
LOG_GROUP_STOP(quadsmc)
