/* Reference-trajectory calculator of [JL] eq (4): C counterpart of controller/reference.py. */
#ifndef ALQ_REFERENCE_H
#define ALQ_REFERENCE_H

typedef struct AlqReference {
    double r_init, r_min, r_max, k_ref, acc_scale, alpha, span, alpha_hf;
    double stages[2]; /* [guard section, main section] */
} AlqReference;

void alq_reference_init(AlqReference *r, double r_init, double r_min, double r_max, double k_ref, double acc_scale,
                        double lpf_cutoff, double dt, double hf_cutoff);
void alq_reference_reset(AlqReference *r, double acc_filtered);
/* Low-pass the measured vertical acceleration [m/s2] and return the reference [rad]. */
double alq_reference_update(AlqReference *r, double acc);

#endif
