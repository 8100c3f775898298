/* Parameter sets of the trailing-arm corner (C port of plant/params.py, plant-spec §2, §4.2).
 *
 * Same fields, defaults and validation as the Python dataclasses; a refused value gives -1 and a message naming
 * Class.field, the value and what is expected (the Python text). SI units. */
#ifndef TP_PARAMS_H
#define TP_PARAMS_H

#include <stddef.h>

#define TP_MSG_LEN 512
#define TP_PI 3.141592653589793

typedef struct TpArm {
    double L_a, r_arm, m_arm, I_arm_cg, m_w, lever_l_d, lever_bend, a0, strut_beta0, strut_l0;
    double a_stop_lo, a_stop_hi, k_stop, c_stop;
    int custom_mount; /* 0: interpretation A (xi_D, eta_D None) */
    double xi_D, eta_D;
} TpArm;

typedef struct TpStrut {
    double A_p, n_poly, p_atm, k_w_target, c1, c2_bump, c2_reb;
    int design_mode; /* 1: p_s, V_s None */
    double p_s, V_s, V_min_frac;
} TpStrut;

typedef struct TpTyre {
    double R0, k_t, c_t;
} TpTyre;

typedef struct TpQuarterCarParams {
    double M_q;
    TpArm arm;
    TpStrut strut;
    TpTyre tyre;
    double tau_max, g;
} TpQuarterCarParams;

typedef struct TpStrutDesign {
    double A_p, n_poly, p_atm, p_s, V_s, l_s, c1, c2_bump, c2_reb, V_min_frac;
} TpStrutDesign;

/* shortest repr of a double as Python prints it (repr(float)), into buf (>= 32 chars) */
const char *tp_repr(double v, char *buf);

void tp_arm_default(TpArm *a);
void tp_strut_default(TpStrut *s);
void tp_tyre_default(TpTyre *t);
void tp_quarter_car_params_default(TpQuarterCarParams *p);

int tp_arm_validate(const TpArm *a, char *msg, size_t len);
int tp_strut_validate(const TpStrut *s, char *msg, size_t len);
int tp_tyre_validate(const TpTyre *t, char *msg, size_t len);
int tp_quarter_car_params_validate(const TpQuarterCarParams *p, char *msg, size_t len);
int tp_strut_design_validate(const TpStrutDesign *s, char *msg, size_t len);

void tp_arm_mount_D(const TpArm *a, double *xi, double *eta);
void tp_arm_mount_U(const TpArm *a, double *x, double *z);
double tp_arm_first_moment(const TpArm *a);
double tp_arm_inertia_pivot(const TpArm *a);
double tp_qc_total_mass(const TpQuarterCarParams *p);
double tp_qc_wheel_load(const TpQuarterCarParams *p);

#endif
