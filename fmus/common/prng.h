/*
 * prng.h - deterministic sensor-noise generator (fmus/MODEL.md sections 1.8, 5.20: identical seeds
 * give bit-identical outputs). xoshiro256** seeded through splitmix64 (Blackman & Vigna),
 * normal deviates by the Box-Muller transform, both written from the published algorithms.
 */
#ifndef ENGINEBENCH_PRNG_H
#define ENGINEBENCH_PRNG_H

#include <stdint.h>
#include <math.h>

typedef struct {
    uint64_t s[4];
    double spare;     /* second Box-Muller deviate */
    int has_spare;
} Prng;

static uint64_t prng_splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static void prng_seed(Prng *p, uint64_t seed)
{
    uint64_t x = seed;
    int i;
    for (i = 0; i < 4; i++) p->s[i] = prng_splitmix64(&x);
    p->has_spare = 0;
    p->spare = 0.0;
}

static uint64_t prng_rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

static uint64_t prng_next(Prng *p)
{
    uint64_t *s = p->s;
    uint64_t result = prng_rotl(s[1] * 5, 7) * 9;
    uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = prng_rotl(s[3], 45);
    return result;
}

/* Uniform on the open interval (0, 1): 53 random bits, offset by half an ulp. */
static double prng_uniform(Prng *p)
{
    return ((double)(prng_next(p) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

static double prng_normal(Prng *p)
{
    double u1, u2, r, th;
    if (p->has_spare) {
        p->has_spare = 0;
        return p->spare;
    }
    u1 = prng_uniform(p);
    u2 = prng_uniform(p);
    r = sqrt(-2.0 * log(u1));
    th = 6.283185307179586 * u2;
    p->spare = r * sin(th);
    p->has_spare = 1;
    return r * cos(th);
}

#endif
