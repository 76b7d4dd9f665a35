/* A stand-in for the Crazyflie firmware's stabilizer types, for compiling an exported controller
 * on a host without the firmware: only the types and fields the controller reads and writes, with
 * the firmware's names, units and meaning (src/modules/interface/stabilizer_types.h of
 * bitcraze/crazyflie-firmware, 2026-08). Not the firmware's file. */
#ifndef AQ_STUB_STABILIZER_TYPES_H
#define AQ_STUB_STABILIZER_TYPES_H
#include <stdbool.h>
#include <stdint.h>

#define STABILIZER_NR_OF_MOTORS 4
typedef uint32_t stabilizerStep_t;

typedef struct { uint32_t timestamp; float roll, pitch, yaw; } attitude_t;          /* deg */
typedef struct { uint32_t timestamp; float x, y, z; } point_t;                      /* m */
typedef point_t velocity_t;                                                          /* m/s */
typedef point_t acc_t;
typedef struct { uint32_t timestamp; float x, y, z, w; } quaternion_t;
typedef struct { float x, y, z; } Axis3f;

typedef struct {
    Axis3f acc;   /* Gs */
    Axis3f gyro;  /* deg/s, body frame */
    Axis3f mag;
} sensorData_t;

typedef struct {
    attitude_t attitude;  /* deg, the legacy frame (pitch inverted) */
    quaternion_t attitudeQuaternion;
    point_t position;     /* m, world frame */
    velocity_t velocity;  /* m/s, world frame */
    acc_t acc;
} state_t;

typedef enum { controlModeLegacy = 0, controlModeForceTorque = 1, controlModeForce = 2 } control_mode_t;

typedef struct {
    union {
        struct { int16_t roll, pitch, yaw; float thrust; };
        struct { float thrustSi; float torque[3]; };
        float normalizedForces[STABILIZER_NR_OF_MOTORS];  /* 0 ... 1, the PWM ratio of M1..M4 */
    };
    control_mode_t controlMode;
} control_t;

typedef struct {
    uint32_t timestamp;
    attitude_t attitude;
    attitude_t attitudeRate;
    quaternion_t attitudeQuaternion;
    float thrust;
    point_t position;     /* m */
    velocity_t velocity;
} setpoint_t;
#endif
