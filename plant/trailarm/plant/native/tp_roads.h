/* Road profiles under the wheels (C port of plant/roads.py and of the road selection of fmus/plant_vars.py):
 * flat, the [JL] bump / ramp / sine (time and space mode, sides), ISO 8608 (sum of sinusoids with the phases of
 * numpy.random.default_rng(seed), tabulated over one envelope period and evaluated by the same cubic Hermite
 * interpolant), and the time shift road_t0 (ShiftedRoad). */
#ifndef TP_ROADS_H
#define TP_ROADS_H

#include <stddef.h>

enum { TP_ROAD_FLAT = 0, TP_ROAD_BUMP, TP_ROAD_RAMP, TP_ROAD_SINE, TP_ROAD_ISO8608 };

#define TP_V_REF (25.0 / 3.6)

typedef struct TpRoad {
    int kind;
    /* deterministic roads (BumpRoad, RampRoad, SineRoad) */
    double h, duration, t_start, t_rise, period;
    int space_mode;
    double speed, v_ref;
    int on[2];
    double scale, omega, rate, t_end, slope;
    /* ShiftedRoad: the feature reaches the front wheel at t0 (0 = not shifted) */
    double t0;
    /* ISO8608Road */
    int road_class; /* 0..7 = A..H */
    unsigned long long seed;
    int independent;
    double n1, n2, length, fade_in, table_dx;
    int n_waves, cells;
    double dx, iso_period, wrap;
    double *g[2], *dg[2]; /* (cells + 1) complex nodes each, interleaved re, im; right == left if identical */
    double *storage;      /* owns the tables */
} TpRoad;

/* Defaults of the Python dataclasses for a kind (h = 0.04, time mode, speed = v_ref, both sides, class C, ...). */
void tp_road_default(TpRoad *r, int kind);
/* Validate and derive (ISO 8608: draw the phases and build the tables; allocates); -1 with a message. */
int tp_road_init(TpRoad *r, char *msg, size_t len);
void tp_road_free(TpRoad *r);
/* z_zdot(t, delay, side) of the Python road (side 0 left, 1 right) */
void tp_road_z_zdot(const TpRoad *r, double t, double delay, int side, double *z, double *zd);

#endif
