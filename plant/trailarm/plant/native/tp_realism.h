/* Realism of the plants (C port of plant/realism.py): Realism parameters and validation, the actuator (delay ->
 * rate-limited first-order lag) and the sensors (bias, grade term, arm-angle quantisation, Gaussian noise from
 * numpy's PCG64 / Generator.standard_normal stream, tp_rng.h). */
#ifndef TP_REALISM_H
#define TP_REALISM_H

#include "tp_params.h"
#include "tp_rng.h"

#define TP_ACT_MAX 6         /* channels */
#define TP_ACT_FIFO_MAX 1000 /* largest actuator delay in steps (1 s at 1 ms) */

typedef struct TpRealism {
    double acc_bias, acc_noise_rms;
    long long sensor_seed;
    double angle_resolution, actuator_lag, actuator_rate_max, actuator_delay, payload_mass, payload_x;
    double gas_precharge_scale, damping_scale, tyre_stiffness_scale, road_grade;
} TpRealism;

void tp_realism_default(TpRealism *r);
int tp_realism_validate(const TpRealism *r, char *msg, size_t len);
int tp_realism_ideal_sensors(const TpRealism *r);
int tp_realism_ideal_actuator(const TpRealism *r);
int tp_realism_nominal_plant(const TpRealism *r);

typedef struct TpActuator {
    int n;
    double lag, rate_max, delay;
    double dt; /* configured step (0: not yet) */
    int nd;
    double e, m, dmax;
    double x[TP_ACT_MAX];
    /* FIFO of delayed commands: ring buffer of fifo_len rows */
    int fifo_len, fifo_head;
    double fifo[TP_ACT_FIFO_MAX][TP_ACT_MAX];
} TpActuator;

void tp_actuator_init(TpActuator *a, int n, const TpRealism *r);
void tp_actuator_reset(TpActuator *a);
/* u[n] -> out[n]; -1 (msg) if the delay is not a whole number of steps of dt or too long */
int tp_actuator_apply(TpActuator *a, const double *u, double dt, double *out, char *msg, size_t len);

typedef struct TpSensors {
    double bias, noise, res;
    unsigned long long seed;
    double grade_const, grade_pitch;
    TpPcg64 rng;
} TpSensors;

void tp_sensors_init(TpSensors *s, const TpRealism *r, double g);
void tp_sensors_reset(TpSensors *s);
double tp_sensors_angle(const TpSensors *s, double a);
void tp_sensors_accelerations(TpSensors *s, double *values, int n, double pitch);

#endif
