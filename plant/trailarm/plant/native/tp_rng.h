/* Random streams of numpy that the plant models use, in portable C99 (no 128-bit compiler type):
 *   numpy.random.SeedSequence(seed) -> PCG64 -> Generator: next_double (uniform) and standard_normal (ziggurat),
 * the same numbers as numpy for the same seed (held to numpy by tests/test_native_plant.py): PCG64 and
 * next_double bit for bit; standard_normal within 4e-15 absolute per sample (numpy computes its ziggurat tables
 * by a double-precision recurrence; ours are computed in long double, docs/plants.md "Native plants").
 * Used by plant/roads.py ISO8608Road (default_rng(seed).uniform) and plant/realism.py Sensors (PCG64(seed)). */
#ifndef TP_RNG_H
#define TP_RNG_H

#include <stdint.h>

typedef struct TpPcg64 {
    uint64_t state_hi, state_lo, inc_hi, inc_lo;
} TpPcg64;

/* PCG64(SeedSequence(seed)) as numpy.random.PCG64(seed) / default_rng(seed) */
void tp_pcg64_seed(TpPcg64 *g, unsigned long long seed);
uint64_t tp_pcg64_next64(TpPcg64 *g);
/* (next64 >> 11) * 2^-53 */
double tp_next_double(TpPcg64 *g);
/* Generator.standard_normal() */
double tp_standard_normal(TpPcg64 *g);

#endif
