/*
 * fasttab.h — tabled ln and gamma for devtone's double-precision path (-b, -16, and
 * settings outside the single-precision kernel's range).
 *
 *   fast_ln     ln x: exponent bits + a 1024-entry table of the mantissa's logarithm,
 *               linearly interpolated (error < 1.3e-7, < 4e-5 brightness units);
 *   fast_gamma  v^(1/γ) for v < 1: a table per octave and mantissa, linearly interpolated
 *               (relative error < 6e-7, 0.04 of a 16-bit level);
 *   gamma8      round(255 v^(1/γ)): one table cell of (octave, 9 mantissa bits) and one
 *               comparison with the v where the code steps up inside it (exact; γ ≥ 0.75
 *               puts at most one step in a cell). The kernel reads the same cells.
 *
 * Contract: fasttab_setup fills the tables for gamma γ (it cannot fail); the inline
 * functions only read them. No state is kept.
 */
#ifndef RADPANO_FASTTAB_H
#define RADPANO_FASTTAB_H

#include "histadj.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

#define LNT_BITS 10
#define GAM_OCT  40  /* the gamma table covers 2^-40 … 1; below, pow() */
#define GAM_BITS 8   /* entries per octave: 2^8 (relative error < 6e-7) */

typedef struct {
    double lnt[(1 << LNT_BITS) + 1];  /* ln(1 + i/1024) */
    float gam[(GAM_OCT << GAM_BITS) + 1];  /* (2^e (1 + i/256))^(1/γ), e = −40 … −1, then 1 */
    double pow2[256];                 /* 2^(E − 136): RGBE exponent → scale of m + .5 */
    /* 8-bit output: per cell of (octave, 9 mantissa bits) of v, the code of the cell's
     * lower end and the v at which round(255 v^(1/γ)) steps up inside it (2 if never) */
    unsigned char c8[(GAM_OCT << 9) + 4];  /* + 3: the kernel reads 4 bytes at a time */
    float t8[(GAM_OCT << 9) + 1];
    int fast8;  /* round(255 v^(1/γ)) = 0 for every v ≤ 2^-40 */
    double ig;
} fast_tables;

void fasttab_setup(fast_tables *ft, double gamma);

/* round(255 v^(1/γ)) for v ≥ 0 (255 from v = 1 on). */
static inline unsigned char gamma8(const fast_tables *ft, double v)
{
    if (ft->fast8) {  /* everything below 2^-40 rounds to 0: clamp instead of branching */
        v = v > 0x1p-40 ? v : 0x1p-40;  /* also NaN */
        v = v < 1 ? v : 0x1.fffffffffffffp-1;
    } else {
        if (!(v > 0)) return 0;
        if (v >= 1) return 255;
        if (v < 0x1p-40) return (unsigned char)(255 * pow(v, ft->ig) + 0.5);
    }
    uint64_t u;
    memcpy(&u, &v, sizeof u);
    int e = (int)((u >> 52) & 0x7ff) - 1023;
    unsigned j = ((unsigned)(e + GAM_OCT) << 9) + (unsigned)((u >> 43) & 511);
    return (unsigned char)(ft->c8[j] + (v >= ft->t8[j]));
}

/* ln x for a normal, finite x > 0. */
static inline double fast_ln(const fast_tables *ft, double x)
{
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    int e = (int)((u >> 52) & 0x7ff) - 1023;
    uint64_t m = u & ((1ULL << 52) - 1);
    unsigned i = (unsigned)(m >> (52 - LNT_BITS));
    double f = (double)(m & ((1ULL << (52 - LNT_BITS)) - 1)) * 0x1p-42;
    return e * LN2 + ft->lnt[i] + f * (ft->lnt[i + 1] - ft->lnt[i]);
}

/* v^(1/γ) for v < 1 (1 above). */
static inline double fast_gamma(const fast_tables *ft, double v)
{
    if (!(v > 0)) return 0;
    if (v >= 1) return 1;
    if (v < 0x1p-40) return pow(v, ft->ig);
    uint64_t u;
    memcpy(&u, &v, sizeof u);
    int e = (int)((u >> 52) & 0x7ff) - 1023;
    uint64_t m = u & ((1ULL << 52) - 1);
    unsigned j = ((unsigned)(e + GAM_OCT) << GAM_BITS) + (unsigned)(m >> (52 - GAM_BITS));
    double f = (double)(m & ((1ULL << (52 - GAM_BITS)) - 1)) * 0x1p-44;
    return ft->gam[j] + f * ((double)ft->gam[j + 1] - ft->gam[j]);
}

#endif
