/* Parameters of one ALQ channel: C counterpart of controller/params.py (AlqParams).
 *
 * Model orders 1 <= n <= ALQ_N_MAX, 0 <= m <= n - 1 (theta = (b_m .. b_0, a_(n-1) .. a_0) of
 * (b_m s^m + .. + b_0) / (s^n + a_(n-1) s^(n-1) + .. + a_0); default n = 2, m = 0); the error system has
 * N = n + 1 <= ALQ_NMAX states (the Q1 integral state included). Every field has the meaning, unit and default of
 * AlqParams. */
#ifndef ALQ_PARAMS_H
#define ALQ_PARAMS_H

#include <stddef.h>

#define ALQ_N_MAX 4                     /* largest model order n (the hop-mode design model of issue 18) */
#define ALQ_NMAX (ALQ_N_MAX + 1)        /* largest error-system order N = n + 1 (linalg.NMAX) */
#define ALQ_THETA_MAX (2 * ALQ_N_MAX)   /* largest m + 1 + n */

enum { ALQ_MODE_ALQ = 0, ALQ_MODE_ORDINARY = 1, ALQ_MODE_PASSIVE = 2, ALQ_MODE_SKYHOOK = 3, ALQ_MODE_RIDE = 4 };
enum { ALQ_REF_EQ4 = 0, ALQ_REF_ANCHORED = 1 };
enum { ALQ_GAIN_ARE = 0, ALQ_GAIN_NEWTON = 1 };

typedef struct AlqParams {
    double dt;               /* sample time [s] */
    int mode;                /* ALQ_MODE_* */
    double r_min, r_max, r_init; /* reference range and initial reference [rad] */
    double k_ref;            /* gain k of eq (4) */
    double acc_scale;        /* tanh scale a_s [m/s2] */
    double lpf_cutoff;       /* acceleration low-pass [Hz] */
    double hf_cutoff;        /* high-frequency guard section [Hz] (inf disables) */
    double tau_max;          /* torque limit [N m] (inf = ideal actuator) */
    double theta0[ALQ_THETA_MAX]; /* initial model (b_m .. b_0, a_(n-1) .. a_0), SI; first m + 1 + n entries used */
    int n, m;                /* model orders (deg Rp = n, deg Zp = m) */
    double tau0;             /* static torque at the operating point [N m] */
    double lq_weight;        /* LQ weight lambda (normalised torque units) */
    double q1;               /* Q1(s) = s + q1 [1/s] */
    double observer_pole;    /* (s + observer_pole)^3 [rad/s] */
    double filter_pole;      /* (s + filter_pole)^2 [rad/s] */
    double gamma;            /* adaptation gain */
    double alpha_n;          /* static normalisation weight */
    double b0_min_frac;      /* projection: sgn(b0) b0_hat >= b0_min_frac |b0| */
    double box_frac;         /* projection box */
    double sigma0;           /* switching-sigma leakage rate [1/s] */
    double sigma_m0;         /* leakage threshold */
    double dead_zone;        /* dead zone on eps m [rad] */
    int gain_update_steps;   /* gain update period [samples] */
    int gain_update;         /* ALQ_GAIN_* */
    double gain_bound;       /* reject |Kc| above this (inf disables) */
    double stability_margin; /* [1/s] */
    int foh;                 /* first-order hold of y in the estimator filters */
    double torque_scale;     /* torque normalisation [N m]; 0 = |a0/b0| of theta0 (Python: None) */
    double ref_change_tol;   /* observer reset threshold [rad] */
    int reference_form;      /* ALQ_REF_* */
    double velocity_gain;    /* anchored reference: K_v [rad/(m/s)] */
    double velocity_cutoff;  /* anchored reference: high-pass corner of the velocity estimate [Hz] */
    double anchor_cutoff;    /* anchored reference: low-pass corner of the anchor [Hz] (inf = unfiltered) */
    double headroom;         /* reference governor: |unsaturated torque| <= headroom tau_max, in (0, 1] */
    double skyhook_c;        /* mode skyhook: sky-hook damping rate [N s/m] */
    double arm_length;       /* mode skyhook: L_a [m] */
    double strut_lever;      /* mode skyhook: strut lever dl/da [m/rad] (0 = no damping cancellation) */
    double strut_c1;         /* mode skyhook: strut bleed damping [N s/m] */
    double strut_c2_bump;    /* mode skyhook: strut orifice damping, compression [N s2/m2] */
    double strut_c2_reb;     /* mode skyhook: strut orifice damping, extension [N s2/m2] */
    /* issue 18 items 3-4 (controller/supervisor.py): rate-aware command and the fail-soft supervisor */
    double tau_rate_max;        /* torque-rate limit known to the law [N m/s] (inf = off) */
    int supervisor;             /* fail-soft supervisor on */
    double supervisor_power;    /* trip: mean 4-20 Hz arm-port power [W] (inf = off) */
    double supervisor_tracking; /* trip: RMS 5-50 Hz torque tracking error [N m] (inf = off) */
    double supervisor_duty;     /* trip: saturation / rate-limit duty [1] (inf = off) */
    double supervisor_window;   /* detector averaging time constant [s] */
    double supervisor_release;  /* re-engage below this fraction of every threshold, in (0, 1) */
    double supervisor_fade;     /* fade time [s] */
    double supervisor_hold;     /* minimum time at the fallback after the first trip [s] */
    double supervisor_backoff;  /* factor (>= 1) on the hold for every further trip */
    int supervisor_dissipative; /* fallback keeps the torque that opposes the arm rate */
    /* issue 18: the band-limited ride path (controller/ride.py, alq_ride.c) */
    double ride_gain;   /* sky-hook rate c on the channel's own body-velocity estimate [N s/m] (0 = off) */
    double ride_cutoff; /* corner of the ride path's 2nd-order roll-off and of its arm-rate filter [Hz] */
    double ride_cancel; /* fraction in [0, 1] of the strut's passive damping torque added back (0 = none) */
    /* issue 18: verify, then engage (supervisor.py) */
    double supervisor_verify;       /* read-back tolerance rho [1] (inf = off) */
    double supervisor_verify_floor; /* read-back floor [N m] */
    double supervisor_verify_time;  /* passing time before the first engagement [s] */
} AlqParams;

/* The defaults of AlqParams() (theta0 = DEFAULT_THETA0). */
void alq_params_default(AlqParams *p);

/* Validate like AlqParams.__post_init__: 0 if valid, else -1 with a message naming the field and the limit. */
int alq_params_check(const AlqParams *p, char *msg, size_t len);

/* The ride path runs (mode ride, or a non-zero ride_gain / ride_cancel): AlqParams.ride_active. */
int alq_params_ride_active(const AlqParams *p);

/* torque_scale, or |a0/b0| of theta0 (b0 = theta0[m], a0 = theta0[m + n]). */
double alq_params_torque_scale(const AlqParams *p);

#endif
