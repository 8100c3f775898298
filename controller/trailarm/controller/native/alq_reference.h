/* Reference-trajectory calculators: C counterparts of controller/reference.py (ReferenceCalculator, [JL] eq (4);
 * AnchoredReference, the issue-10 form anchored to the torque-free arm angle). */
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

/* AnchoredReference: anchor a_bar = LP(y - u b0/a0) at anchor_cutoff, band-limited velocity increment. */
typedef struct AlqAnchoredReference {
    double r_min, r_max, span, k_v, w, e, e_anchor, alpha_hf;
    double stages[4]; /* [guard LP of acc, leaky integral, its LP, anchor] */
    int started;      /* the filters have taken the first reading as the offset */
    double velocity;  /* last band-limited velocity estimate v_hat [m/s] */
} AlqAnchoredReference;

/* anchor_cutoff = inf: the anchor is its input itself; hf_cutoff = inf: no guard section. */
void alq_anchored_init(AlqAnchoredReference *a, double r_min, double r_max, double r_init, double velocity_gain,
                       double velocity_cutoff, double anchor_cutoff, double dt, double hf_cutoff);
void alq_anchored_reset(AlqAnchoredReference *a, double y0);
/* Filter one sample (y: the torque-free arm angle y - u b0/a0 [rad], acc [m/s2]); returns the unclipped reference
 * a_bar + increment and stores the anchor a_bar in *anchor (if not NULL). */
double alq_anchored_update(AlqAnchoredReference *a, double y, double acc, double *anchor);

#endif
