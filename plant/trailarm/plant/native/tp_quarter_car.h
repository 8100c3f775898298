/* Nonlinear trailing-arm quarter car, 2 DOF (C port of plant/quarter_car.py, plant-spec §2.3-§2.5, §5):
 * same right-hand side, RK4 with n_sub sub-steps and inputs held, the same output-cache shortcut, realism
 * (vary_quarter_car, actuator, sensors) and static equilibrium (bisection), in the same operation order. */
#ifndef TP_QUARTER_CAR_H
#define TP_QUARTER_CAR_H

#include "tp_geometry.h"
#include "tp_params.h"
#include "tp_realism.h"
#include "tp_roads.h"

typedef struct TpQcAccel {
    double m_T, S, I_P, g, L_a, k_t, c_t, a_lo, a_hi, k_stop, c_stop, z_c, m_T_g, S_g, mI;
    double xi_D, eta_D, x_U, z_U, V_s, A_p, l_s, p_s, n_poly, p_atm, V_min, c1, c2_bump, c2_reb;
    TpStrutDesign sd;
} TpQcAccel;

typedef struct TpQuarterCar {
    TpQuarterCarParams params, nominal;
    TpRealism realism;
    TpArmGeometry geo;
    TpStrutDesign sd;
    TpQcAccel k;
    const TpRoad *road; /* NULL: flat road (or external input) */
    int n_sub;
    double L_a, sin_a0, tau_max, static_a, static_y;
    int has_actuator, has_sensors;
    TpActuator act;
    TpSensors sens;
    /* state */
    double y, a, yd, ad;
    int cache_valid;
    double cache_tau, cache_zr, cache_zd, cache_ydd, cache_add;
    /* outputs */
    double arm_angle, arm_rate, arm_acc, acc_body, body_z, body_zdot, tyre_force, strut_pressure, strut_length;
    double strut_force, tau_applied, road_z_used, road_zdot_used, wheel_z, suspension_deflection;
    int contact;
    double arm_angle_meas, acc_body_meas;
} TpQuarterCar;

/* QuarterCar(params, road, n_sub, start_angle, realism); has_start = 0: start_angle None. -1 with a message. */
int tp_qc_init(TpQuarterCar *qc, const TpQuarterCarParams *params, const TpRoad *road, int n_sub, int has_start,
               double start_angle, const TpRealism *realism, char *msg, size_t len);
int tp_qc_reset(TpQuarterCar *qc, int has_start, double start_angle, double t, char *msg, size_t len);
/* step(t, dt, tau_cmd[, road_z, road_zdot]); external = 0: the road object. -1 with a message (state kept). */
int tp_qc_step(TpQuarterCar *qc, double t, double dt, double tau_cmd, int external, double road_z, double road_zdot,
               char *msg, size_t len);
/* resolve_corner + static equilibrium helpers (analysis, §2.4) */
int tp_qc_resolve_corner(const TpQuarterCarParams *p, TpArmGeometry *geo, TpStrutDesign *sd, char *msg, size_t len);
int tp_qc_static_equilibrium(const TpQuarterCarParams *p, double tau0, double *a, double *y, char *msg, size_t len);
int tp_qc_vary(const TpQuarterCarParams *p, const TpRealism *r, TpQuarterCarParams *out, char *msg, size_t len);

#endif
