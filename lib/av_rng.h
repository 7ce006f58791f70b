/* av_rng: a small seeded pseudo-random generator of our own.
 *
 * Generated content (the default motion libraries) must be byte-identical for
 * the same seed on every machine and C library, so it cannot use rand(): this
 * is xoshiro256** seeded through splitmix64, with the few draws the
 * generators need (uniform, integer, normal, pick-one-of-n).
 */
#ifndef AV_RNG_H
#define AV_RNG_H

#include <stdint.h>

typedef struct av_rng {
    uint64_t s[4];
} av_rng;

void av_rng_seed(av_rng *r, uint64_t seed);
uint64_t av_rng_u64(av_rng *r);
/* Uniform in [0, 1) with 53 random bits. */
double av_rng_unit(av_rng *r);
/* Uniform in [lo, hi). */
double av_rng_range(av_rng *r, double lo, double hi);
/* Uniform integer in [0, n) (n > 0), without modulo bias. */
int av_rng_int(av_rng *r, int n);
/* Standard normal (Box-Muller on two uniforms). */
double av_rng_normal(av_rng *r);
/* 1 with probability p. */
int av_rng_chance(av_rng *r, double p);

#endif
