/* av_rng: a small seeded random number generator.
 *
 * Training (k-means++ seeding, EM restarts) and the synthetic test corpora
 * need randomness that is the same on every machine and every run, so that a
 * model trained twice from the same files is the same model. The C library's
 * rand() is neither portable nor reentrant; this is SplitMix64 (Steele, Lea,
 * Flood 2014), one 64-bit word of state, good enough for sampling and fast.
 * The motion generators (av_gen_*) use it too, so a generated library is
 * byte-identical for the same seed on every machine.
 */
#ifndef AV_RNG_H
#define AV_RNG_H

#include <math.h>
#include <stdint.h>

typedef struct av_rng {
    uint64_t s;
} av_rng;

static inline void av_rng_seed(av_rng *r, uint64_t seed) { r->s = seed; }

static inline uint64_t av_rng_next(av_rng *r)
{
    uint64_t z = (r->s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* Uniform in [0, 1), 53 bits. */
static inline double av_rng_uniform(av_rng *r)
{
    return (double)(av_rng_next(r) >> 11) * (1.0 / 9007199254740992.0);
}

/* Uniform integer in [0, n), n > 0. */
static inline int av_rng_int(av_rng *r, int n)
{
    return (int)(av_rng_uniform(r) * n);
}

/* Uniform in [lo, hi). */
static inline double av_rng_range(av_rng *r, double lo, double hi)
{
    return lo + (hi - lo) * av_rng_uniform(r);
}

/* 1 with probability p. */
static inline int av_rng_chance(av_rng *r, double p)
{
    return av_rng_uniform(r) < p;
}

/* Standard normal (Box-Muller; one of the pair is dropped for simplicity). */
static inline double av_rng_normal(av_rng *r)
{
    double u = 1.0 - av_rng_uniform(r); /* (0, 1] so the log is finite */
    double v = av_rng_uniform(r);
    return sqrt(-2.0 * log(u)) * cos(6.283185307179586 * v);
}

#endif
