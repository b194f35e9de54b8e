/* Stand-ins for the Crazyflie firmware's types, with only what controller_quadsmc.c reads
 * and writes (field names as in the firmware's stabilizer_types.h): the adapter is compiled
 * against them by tests/interop/test_flight_c.py. The real build uses the firmware's. */
#pragma once
#include <stdint.h>
typedef uint32_t stabilizerStep_t;
typedef struct { float x, y, z; } vec3_stub;
typedef struct { float roll, pitch, yaw; } attitude_stub;
typedef enum { modeDisable = 0, modeAbs, modeVelocity } stab_mode_t;
typedef struct { stab_mode_t x, y, z, roll, pitch, yaw, quat; } setpoint_mode_stub;
typedef struct {
    attitude_stub attitude;
    vec3_stub position, velocity, acceleration;
    setpoint_mode_stub mode;
} setpoint_t;
typedef struct { attitude_stub attitude; vec3_stub position, velocity, acc; } state_t;
typedef struct { vec3_stub acc, gyro; } sensorData_t;
typedef enum { controlModeLegacy = 0, controlModeForceTorque, controlModeForce } control_mode_t;
typedef struct {
    float thrustSi;
    union { float torque[3]; struct { float torqueX, torqueY, torqueZ; }; };
    control_mode_t controlMode;
} control_t;
#define RATE_500_HZ 500
#define RATE_MAIN_LOOP 1000
#define ATTITUDE_RATE RATE_500_HZ
#define RATE_DO_EXECUTE(RATE_HZ, TICK) ((TICK) % (RATE_MAIN_LOOP / (RATE_HZ)) == 0)
