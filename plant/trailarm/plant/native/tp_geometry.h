/* Trailing-arm kinematics and the strut design step (C port of plant/geometry.py, plant-spec §2.1, §2.4). */
#ifndef TP_GEOMETRY_H
#define TP_GEOMETRY_H

#include "tp_params.h"

typedef struct TpArmGeometry {
    double L_a, r_arm, xi_D, eta_D, x_U, z_U;
} TpArmGeometry;

void tp_arm_geometry(const TpArm *arm, TpArmGeometry *geo);
/* strut length and its a-derivatives (l, dl/da, d2l/da2; beta is not needed by the models) */
void tp_geometry_strut(const TpArmGeometry *geo, double a, double *ln, double *l1, double *l2);
/* static_strut_moment; -1 (msg) on a gas-volume violation */
int tp_static_strut_moment(const TpArmGeometry *geo, const TpStrutDesign *sd, double a, double wheel_load,
                           double first_moment, double g, double *out, char *msg, size_t len);
/* design_corner (first_moment < 0 or NaN: arm.first_moment) */
int tp_design_corner(const TpArm *arm, const TpStrut *strut, double wheel_load, double g, double first_moment,
                     double tau0, TpStrutDesign *out, char *msg, size_t len);

#endif
