/* av_rng: xoshiro256** with splitmix64 seeding (see av_rng.h). */
#include "av_rng.h"

#include <math.h>

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

void av_rng_seed(av_rng *r, uint64_t seed)
{
    uint64_t x = seed;
    for (int i = 0; i < 4; i++)
        r->s[i] = splitmix64(&x);
}

static uint64_t rotl(uint64_t x, int k)
{
    return (x << k) | (x >> (64 - k));
}

uint64_t av_rng_u64(av_rng *r)
{
    uint64_t *s = r->s;
    uint64_t result = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
}

double av_rng_unit(av_rng *r)
{
    return (double)(av_rng_u64(r) >> 11) * (1.0 / 9007199254740992.0);
}

double av_rng_range(av_rng *r, double lo, double hi)
{
    return lo + (hi - lo) * av_rng_unit(r);
}

int av_rng_int(av_rng *r, int n)
{
    uint64_t bound = (uint64_t)n, limit = UINT64_MAX - UINT64_MAX % bound;
    uint64_t x;
    do
        x = av_rng_u64(r);
    while (x >= limit);
    return (int)(x % bound);
}

double av_rng_normal(av_rng *r)
{
    double u = 1.0 - av_rng_unit(r), v = av_rng_unit(r);
    return sqrt(-2.0 * log(u)) * cos(2.0 * M_PI * v);
}

int av_rng_chance(av_rng *r, double p)
{
    return av_rng_unit(r) < p;
}
