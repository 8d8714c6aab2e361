/*
 * tonekernel.h — devtone's single-precision kernel: the default mode's 8-bit RGB pixels,
 * in portable C and in AVX2 + FMA (the same bits), and its pass-1 binning.
 *
 * The default mode's 8-bit RGB path (the common case: -b and -16 take the double path below)
 * computes every pixel in single precision with two polynomials and two tables, written
 * twice, operation for operation: portable C (fmaf) and AVX2 + FMA, eight pixels at a time,
 * chosen at run time.  IEEE arithmetic makes the two give the same bits, so the output does
 * not depend on the machine's vector unit (tests check it with -portable).
 *
 * Per pixel, with mantissas m (the RGBE bytes) and exponent E:
 *   c = M m + M·½          display RGB up to the factor 2^(E−136) (M: input → display)
 *   y = w·m + w·½          its luminance, w = clf·M (same factor)
 *   t = log2 y + E − 136   log2 of the luminance in radiance units: exponent bits + a
 *                          degree-8 polynomial of the mantissa in [√½, √2) (error < 5e-8)
 * Pass 1 bins x = t·256 ln2/16 + (256 ln(179/EXPOSURE) − MINBRT)/16; pass 2 looks t up in a
 * table of the mapping over [tmin, tmax] (linear interpolation), and
 *   histogram adjustment: the table holds d = (Ld^P − 1)/(Ld − 1) at nodes on the stretched
 *     histogram's bin edges (S = 16 nodes a bin), where the cumulative fraction P has its
 *     kinks; between them P is linear and d a convex exponential of it, so interpolation
 *     errs by ≤ (ln Ld·ΔP)²/8 relative, ΔP being a node's rise, and near P = 0 (d ∝ P) by
 *     ≤ ln Ld·ΔP/2 relative, falling as 1/k at the k-th node;
 *   linear mapping: the table holds d itself, 4 nodes a brightness unit; d is a smooth
 *     exponential (the toe is C¹), whose interpolation error is (Δb/256)²/8·4 < 5e-7.
 * Mesopic colour blends toward the scotopic grey with weight pf(lw), lw = 2^(t + log2
 * inpsf) (polynomial 2^x; both limits are exact kinks, evaluated per pixel); each channel is
 * v = d·c'/y, and its code round(255 v^(1/γ)) comes from fast_tables' c8/t8: the cell of
 * v's exponent and top 9 mantissa bits holds the code at its lower end and the v where the
 * code steps up inside it, so the rounding is exact but for t8's single precision (3e-8).
 *
 * Error, relative, in v (a code moves by 255/γ·v^(1/γ) times it: ≤ 340× for γ ≥ .75):
 *   decoding, matrix, division, pf and products < 5e-7 together; the logarithm: polynomial
 *   5e-8 plus the rounding of t, 6e-8·|t| (|t| < 40): < 3e-6 in log2 Y, which moves the
 *   mapping position by as much (d's slope in log Y is about 1); the node coordinate x is
 *   rounded to its float spacing, ≤ 2^-24·x: 4e-3 of a node at 64k nodes (2e-4 at the
 *   benchmark's 3k), moving P by that fraction of one node's rise, ΔP = Δcumf/16 (after
 *   clipping a bin holds ≤ 1/(16 ln Ld) + 1/40 of the total, 0.04 for Ld = 100; a contrast-
 *   sensitivity ceiling is of the same order, so ΔP ≤ 0.0025): ≤ 1e-5 in P, ≤ ln Ld·1e-5
 *   ≈ 5e-5 in d (where d ∝ P, at the dark end, x is small and so is its rounding); the
 *   interpolation ≤ (4.6·0.0025)²/8 = 2e-5.  In all < 1e-4: ≤ 0.03 of an 8-bit level.  The
 *   exception is the first nodes above the darkest pixel, where d ∝ P is interpolated with
 *   up to ln Ld·ΔP/2 = 6e-3 relative error, but on outputs of a few codes (d ≈ 1e-4):
 *   ≤ 0.05 of a level.  So the codes equal the exact ones except where an exact value lies
 *   within 0.05 of a rounding step; test_kernel_equals_exact counts those against -exact
 *   (0–1e-4 of the samples, one level each).  Settings outside the kernel's range (γ above
 *   4.4, where values below 2^-40 would not all map to 0; Ld ≥ 1e30) and tables above
 *   K_MAXNODES take the double path.
 *
 * The double path's tables (fast_tables: -b, -16, and settings outside the kernel's
 * range), whose gamma cells the kernel reads too:
 *   fast_ln     ln x: exponent bits + a 1024-entry table of the mantissa's logarithm,
 *               linearly interpolated (error < 1.3e-7, < 4e-5 brightness units);
 *   fast_gamma  v^(1/γ) for v < 1: a table per octave and mantissa, linearly interpolated
 *               (relative error < 6e-7, 0.04 of a 16-bit level);
 *   gamma8      round(255 v^(1/γ)): one table cell of (octave, 9 mantissa bits) and one
 *               comparison with the v where the code steps up inside it (exact; γ ≥ 0.75
 *               puts at most one step in a cell). The kernel reads the same cells.
 *
 * Contract: fasttab_setup fills the tables for gamma γ (it cannot fail) and the inline
 * functions only read them; kernel_decode_setup fills the decoding and binning
 * parameters (pass 1); kernel_table builds the mapping table pass 2 reads and returns 1
 * when pass 2 takes the kernel, 0 when the settings are outside its range (the double
 * path then), −1 when out of memory. The row functions only read kp; simd selects AVX2
 * (kernel_have_avx2 says whether the CPU has it). No state is kept.
 */
#ifndef RADPANO_TONEKERNEL_H
#define RADPANO_TONEKERNEL_H

#include "tone/colour.h"
#include "tone/tone.h"
#include "tone/histadj.h"

#include <math.h>
#include <stddef.h>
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

typedef struct {
    float m[3][3], o[3];  /* c = M m + o */
    float w[3], wo;       /* y = w·m + wo */
    float a1, b1, nb1;    /* histogram bin x = t a1 + b1, below 0 skipped, above nb1 clamped */
    /* pass 2 */
    const float *tab;     /* nodes 0…nd (the last repeated) */
    float sd, so, xmax;   /* node coordinate t·sd + so, clamped to [0, xmax] */
    int mesopic;
    float tl_off, tl_lo, tl_hi, pfa, pfb;
    const unsigned char *c8;  /* fast_tables' 8-bit gamma cells */
    const float *t8;
} kparams;

static inline float k_min(float a, float b) { return a < b ? a : b; }  /* = minps(a, b) */
static inline float k_max(float a, float b) { return a > b ? a : b; }  /* = maxps(a, b) */
static inline float k_bin(const kparams *kp, float t) { return fmaf(t, kp->a1, kp->b1); }

/* Decoding (input → display matrix m, luminance weights clf) and the histogram's bins
 * (nbins of HISTEP brightness units from MINBRT; lninpsf = ln of the input scale). */
void kernel_decode_setup(kparams *kp, const colour_space *cs, double lninpsf, size_t nbins);

/* The mapping table over t in [tmin, tmax] into *tabp (the caller frees it). */
int kernel_table(kparams *kp, const mapping *mp, const histogram *hg, const dt_options *o,
                 const fast_tables *ft, double inpsf, float tmin, float tmax, float **tabp);

int kernel_have_avx2(void);

/* Pass 1: each pixel's bin (−1: not counted); widens [*tmin, *tmax] to the pixels' t. */
void kernel_row1(const kparams *kp, int simd, const unsigned char *q, int n, int32_t *bins,
                 float *tmin, float *tmax);
/* Pass 2: n pixels' 8-bit RGB codes. */
void kernel_row2(const kparams *kp, int simd, const unsigned char *q, int n,
                 unsigned char *out);

#endif
