/*
 * mix64.h — a 64-bit finaliser (splitmix64's): a bijection that mixes every input bit.
 * Stateless hashing for eqrays' counter-based jitter and stage F's stratified first pass.
 */
#ifndef RADPANO_MIX64_H
#define RADPANO_MIX64_H

#include <stdint.h>

static inline uint64_t mix64(uint64_t z)
{
    z ^= z >> 30;
    z *= 0xbf58476d1ce4e5b9ULL;
    z ^= z >> 27;
    z *= 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return z;
}

#endif
