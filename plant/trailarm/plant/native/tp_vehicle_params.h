/* Parameters and static design of the 9-DOF vehicle (C port of plant/vehicle_params.py, plant-spec §3.1, §3.4). */
#ifndef TP_VEHICLE_PARAMS_H
#define TP_VEHICLE_PARAMS_H

#include "tp_geometry.h"
#include "tp_params.h"

typedef struct TpRearCorner {
    double m_r, k_r, c_r_bump, c_r_reb, s_lo, s_hi, k_rstop;
} TpRearCorner;

typedef struct TpVehicleParams {
    double m_total, I_yy, I_xx, h_cg;
    double x_axles[3];
    double half_track;
    double driver_seat[3], crew_seat[3];
    TpArm arm;
    TpStrut strut;
    TpTyre tyre;
    TpRearCorner rear;
    double tau_max, g;
} TpVehicleParams;

typedef struct TpVehicleDesign {
    double wheel_loads[3];
    TpStrutDesign strut_front, strut_mid;
    double rear_preload;
    double z_wheel0[3];
    double pivots[2][2];
    TpArmGeometry geometry;
} TpVehicleDesign;

void tp_rear_default(TpRearCorner *r);
void tp_vehicle_params_default(TpVehicleParams *p);
int tp_rear_validate(const TpRearCorner *r, char *msg, size_t len);
/* VehicleParams.__post_init__ (the corner sets are validated too, in the order the FMU face builds them) */
int tp_vehicle_params_validate(const TpVehicleParams *p, char *msg, size_t len);
double tp_vehicle_M_s(const TpVehicleParams *p);
void tp_static_wheel_loads(const TpVehicleParams *p, double loads[3]);
int tp_design_vehicle(const TpVehicleParams *p, TpVehicleDesign *d, char *msg, size_t len);

#endif
