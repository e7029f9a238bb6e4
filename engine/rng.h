/*
 * rng.h — the engine's one pseudo-random helper: splitmix64 (seeding, and a
 * small stream of its own) and xoshiro256** (Blackman & Vigna), with the
 * range of a uniform variate explicit at the call.
 *
 * Header-only (static inline): each caller owns its state (no global state,
 * thread-safe). The arithmetic is the one the estimators and the swarm have
 * always used, so their sequences (and the tests' figures) are unchanged:
 * a 53-bit unit variate u = (x >> 11) 2^-53 in [0, 1), scaled as lo + (hi - lo) u
 * (exact for [0, 1) and [-1, 1): both only multiply by a power of two).
 */
#ifndef FRAME_ENGINE_RNG_H
#define FRAME_ENGINE_RNG_H

#include <stdint.h>

/* splitmix64: advances *s and returns the next output. */
static inline uint64_t rng_splitmix64(uint64_t *s)
{
    uint64_t z = (*s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

static inline uint64_t rng_rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

/* xoshiro256**: advances s[4] (seed it with rng_splitmix64) and returns the next output. */
static inline uint64_t rng_xoshiro256ss(uint64_t s[4])
{
    uint64_t r = rng_rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rng_rotl(s[3], 45);
    return r;
}

/* A uniform variate in [lo, hi) from 64 random bits (53 of them used). */
static inline double rng_uniform(uint64_t bits, double lo, double hi)
{
    return lo + (hi - lo) * ((double)(bits >> 11) * 0x1.0p-53);
}

#endif
