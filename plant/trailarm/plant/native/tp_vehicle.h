/* 9-DOF full-vehicle plant (C port of plant/vehicle.py, plant-spec §3): hull heave/pitch/roll, four torqued
 * trailing arms with hydropneumatic struts and end stops, two passive rear corners, tyres that lift off, the road with
 * axle delays, the arrowhead Schur-complement solve, RK4 with n_sub sub-steps, realism (_vary, actuator, sensors,
 * grade) in the same operation order. The outputs are those of OUTPUT_NAMES, in that order. */
#ifndef TP_VEHICLE_H
#define TP_VEHICLE_H

#include "tp_realism.h"
#include "tp_roads.h"
#include "tp_vehicle_params.h"

#define TP_VEHICLE_NOUT 70

/* output indices, the order of plant/vehicle.py OUTPUT_NAMES */
enum {
    TV_a_FL = 0, TV_adot_FL = 4, TV_acc_driver = 8, TV_acc_driver_full, TV_acc_hull_mid, TV_acc_heave, TV_acc_crew,
    TV_acc_pitch, TV_acc_roll, TV_heave, TV_pitch, TV_roll, TV_defl_FL = 18, TV_tyre_FL = 24, TV_contact_FL = 30,
    TV_p_FL = 36, TV_stroke_FL = 40, TV_tau_app_FL = 44, TV_power_FL = 48, TV_road_FL = 52, TV_driver_z = 58,
    TV_crew_z, TV_vel_body_FL = 60, TV_a_meas_FL = 64, TV_acc_meas_driver = 68, TV_acc_meas_hull_mid
};

typedef struct TpArmConst {
    double xP, zP, y, m0, m1, m2, Icg, L, xiD, etD, xU, zU;
    double alo, ahi, kst, cst, delay;
    int side;
    double m0xP, m1xP, m1zP, Htt0, Hpp0, m0y, m0g, gm1, m2I;
    double V_s, A_p, l_s, V_min, p_s, n_poly, p_atm, c1, c2_bump, c2_reb;
    TpStrutDesign sd;
} TpArmConst;

typedef struct TpRearConst {
    double xW, y, zW0, m, Fr0, kr, crb, crr, slo, shi, krs, delay;
    int side;
} TpRearConst;

/* _partial result (torque-independent part of the right-hand side) */
typedef struct TpVehPartial {
    double arm[4][13]; /* Qz, Qt, Qp, Qa0, tst, Qa2, bz, bt, bp, inv, bzi, bti, bpi */
    double rear[2][7]; /* d0, d1, d2, bzi, bti, bpi, Qs*inv */
    double C00, C01, C02, C11, C12, C22, idet, r0, m_grade;
    double Ft[6], zr[6], p[4], len[4];
} TpVehPartial;

typedef struct TpVehicle {
    TpVehicleParams params, nominal;
    TpVehicleDesign design;
    TpRealism realism;
    const TpRoad *road; /* NULL: flat road */
    int n_sub;
    double speed;
    int has_actuator, has_sensors;
    TpActuator act;
    TpSensors sens;
    /* constants */
    double g, Ms, Iyy, Ixx, tau_max, hcg_R0, kt, ct, m_grade;
    double delays[3];
    TpArmConst arm_c[4];
    TpRearConst rear_c[2];
    double q0[9];
    double out_c[7];
    double l_s[4];
    double vel_c[4][2];
    /* road cache (one entry) */
    int road_cached;
    double road_t, road_vals[6][2];
    /* the last end-of-step evaluation, reused as the first RK4 stage */
    int part_valid;
    double part_rv[6][2];
    TpVehPartial part;
    /* state */
    double x[18], t, tau[4], acc[9];
    double out[TP_VEHICLE_NOUT];
} TpVehicle;

int tp_vehicle_init(TpVehicle *v, const TpVehicleParams *params, const TpRoad *road, int n_sub, double speed,
                    const TpRealism *realism, char *msg, size_t len);
int tp_vehicle_reset(TpVehicle *v, double t, char *msg, size_t len);
int tp_vehicle_step(TpVehicle *v, double t, double dt, const double tau_cmd[4], char *msg, size_t len);

#endif
