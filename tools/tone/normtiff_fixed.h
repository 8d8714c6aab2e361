/*
 * normtiff_fixed.h — normtiff's fixed-point arithmetic (devtone -compat), so that the
 * 8-bit pixels equal normtiff's (docs/DESIGN.md §C; what was measured is listed below).
 *
 *   - a pixel's brightness comes from its 8-bit luminance ls = (Σ clfb·m) >> 12 as
 *     round(256 ln((ls + .5)/256)) + round(256 ln2 (E − 128)) + round(256 ln(179/EXPOSURE))
 *     (round(256 ln(1/EXPOSURE)) for XYZE), and channel c's chroma index is clfb_c·m_c / ls;
 *   - the colour matrix is applied in 16.16 fixed point: entries rounded to multiples of
 *     2^-16, products summed exactly, the sum floored; its results are signed, truncated
 *     toward zero: an out-of-gamut colour's negative channels count in ls and in the
 *     mesopic grey and clip to 0 only for the chroma;
 *   - the mesopic blend weight of brightness code b in [meslow, mesup) (the range of
 *     MESLOWER…MESUPPER, 5.63e-3…5.64 cd/m²) is 256 (L(b) − 5.62e-3)/(5.62 − 5.62e-3),
 *     truncated, L(b) = exp(b/256) (the blend's own limits: Radiance 6.0.2's tone-mapping
 *     header names 5.62e-3 and 5.62, and 4e4 mesopic pixels of the wheel's normtiff
 *     agree); at b = 442 it is 256.06, whose conversion to normtiff's byte is undefined
 *     in C: the pinned wheel's normtiff behaves as 255, a gcc x86-64 build of 6.0.2 as 0
 *     (o->mes442 says which; default 255);
 *   - the input scale factor inpsf is 179/EXPOSURE (1/EXPOSURE for XYZE), except that
 *     for standard-primaries RGBE input without -p it stays exactly 179 when within 1e-5
 *     of it;
 *   - the mapping is a 12-bit luminance map (lumap), colours divide by integer divisors
 *     and go through an 8-bit gamma table. A linear mapping's entries follow normtiff's
 *     order of operations in double (its top entry's rounding depends on it): L = exp(
 *     Bmax/256), t = Ld_max/L (or the contrast-sensitivity scale), em = (inpsf·t)/Ld_max,
 *     then per brightness b d = (em/inpsf)·exp(b/256), the black crush with minD = 1/Ld
 *     (d − minD from 2·minD up, else d²/(4·minD)), d /= 1 − minD, entry =
 *     min(65535, (int)(4096·d^(1/γ))).
 *
 * Measured: equal to the normtiff of Radiance 6.0.2 built from source (make radiance)
 * on the compatibility suite and on 2100 random low-dynamic-range probe pictures. The
 * pinned wheel's normtiff (6.0a) was compiled with fast math: its exp and pow are glibc's
 * vector routines (libmvec), picked at run time by the CPU's instruction set, so its top
 * lumap entry lands one rounding either side of the exact one in about 1 % of linear
 * mappings (4095 or 4096): one level on the brightest pixels, which no fixed arithmetic
 * reproduces across machines (tests/test_devtone.py states it).
 *
 * Contract: compat_setup fills the tables (it cannot fail); compat_lumap allocates the
 * luminance map over brightnesses bmin…bmax and returns 0, or −1 when out of memory.
 * The per-pixel functions are inline (they are the -compat passes' inner loops) and
 * read only the tables. No state is kept.
 */
#ifndef RADPANO_NORMTIFF_FIXED_H
#define RADPANO_NORMTIFF_FIXED_H

#include "tone/colour.h"
#include "tone/tone.h"
#include "tone/histadj.h"

#include <stdint.h>

#define LUMAPRES   4096         /* compat: 12-bit luminance map */
#define GAMTSZ     4096         /* compat: gamma table size */

typedef struct {
    int clfb[3];          /* luminance weights × 4096 */
    int cdiv[3];          /* colour divisors */
    unsigned char gamb[GAMTSZ];
    int need;
    int64_t mi[3][3];     /* the colour matrix in 16.16 fixed point, entries rounded */
    int logi[256];        /* round(256 ln((i + .5)/256)) */
    int brte[256];        /* round(256 ln2 (E − 128)) */
    int photofact[2048];  /* mesopic blend weight (0…255) per brightness above meslow */
    double inpsf;         /* the input scale factor (cd/m² per unit) */
    int inpsfb;           /* brightness of the input scale factor */
    int mesup, meslow;    /* mesopic limits in brightness */
    uint64_t rls[256];    /* ceil(2^32 / ls): exact division of x < 2^24 by ls */
    uint64_t rcdiv[3];    /* ceil(2^40 / cdiv): exact division of x < 2^21 by cdiv */
} compat_tables;

/* std_input: RGBE input with standard primaries and no -p (see inpsf above). */
void compat_setup(compat_tables *t, const colour_space *cs, const dt_options *o,
                  double exposure, int std_input);

/* lumap[b − bmin] for integer brightnesses bmin…bmax, from the mapping. */
int compat_lumap(const compat_tables *t, const mapping *mp, const histogram *hg,
                 const dt_options *o, double bmin, double bmax, int **lumap);

/* The pixel's mantissas after the colour matrix in 16.16 fixed point, floored, and
 * halved with the exponent raised while one exceeds 255 (as normtiff; negative channels
 * halve rounding down). Returns the exponent. */
static inline int compat_matrix(const compat_tables *t, const unsigned char *p, int cm[3])
{
    int ex = p[3];
    for (int c = 0; c < 3; c++) {
        int64_t v = t->mi[c][0] * p[0] + t->mi[c][1] * p[1] + t->mi[c][2] * p[2];
        int64_t a = v < 0 ? -v : v;
        int m = a < ((int64_t)4095 << 16) ? (int)(a >> 16) : 4095;
        cm[c] = v < 0 ? -m : m;
    }
    while ((cm[0] > 255 || cm[1] > 255 || cm[2] > 255) && ex < 255) {
        for (int c = 0; c < 3; c++) cm[c] = cm[c] >= 0 ? cm[c] >> 1 : -((1 - cm[c]) >> 1);
        ex++;
    }
    return ex;
}

/* One pixel's brightness in normtiff's fixed point (NOBRT: black or below the floor),
 * its mantissas cm and its 8-bit luminance *lsp. */
static inline int32_t compat_brt(const compat_tables *t, const unsigned char *p, int cm[3],
                                 int *lsp)
{
    if (p[3] == 0) return NOBRT;
    int ex = p[3];
    if (t->need) {
        ex = compat_matrix(t, p, cm);
    } else {
        cm[0] = p[0];
        cm[1] = p[1];
        cm[2] = p[2];
    }
    int li = t->clfb[0] * cm[0] + t->clfb[1] * cm[1] + t->clfb[2] * cm[2];
    int ls = li > 0 ? li >> 12 : 0;
    if (ls > 255) ls = 255;
    *lsp = ls;
    int32_t b = t->logi[ls] + t->brte[ex] + t->inpsfb;
    return b < MINBRT ? NOBRT : b;
}

/* Mesopic blend of cm toward the scotopic grey (16R + 156G + 84B)/256, signed as
 * normtiff (the grey rounded down); 1 when the grey is negative below the mesopic
 * range: then every channel has full chroma. */
static inline int compat_mesopic(const compat_tables *t, const dt_options *o, int32_t b,
                                 int cm[3], int ls)
{
    int sv = 16 * cm[0] + 156 * cm[1] + 84 * cm[2];
    int sl = sv >= 0 ? sv >> 8 : -((255 - sv) >> 8);  /* floor(sv / 256) */
    if (b < t->meslow) {
        if (sl < 0) return 1;
        cm[0] = cm[1] = cm[2] = sl;
        return 0;
    }
    if (o->bw) cm[0] = cm[1] = cm[2] = ls;
    int pf = t->photofact[b - t->meslow];
    for (int c = 0; c < 3; c++) {
        int v = sl * (256 - pf) + pf * cm[c];
        cm[c] = v <= 0 ? 0 : v >> 8;
    }
    return 0;
}

/* The gamma-encoded chroma of a pixel whose brightness b is not NOBRT: the mesopic
 * blend, then the share of channel c in the luminance, clfb_c·m_c / ls, indexes a
 * 4096-entry gamma table. A channel still negative after the blend, or one not blended,
 * gives 0. */
static inline void compat_chroma(const compat_tables *t, const dt_options *o, int32_t b,
                                 int cm[3], int ls, unsigned char cs[3])
{
    if (ls == 0) ls = 1;
    if (o->mesopic && b < t->mesup) {
        if (compat_mesopic(t, o, b, cm, ls)) {
            cs[0] = cs[1] = cs[2] = 255;
            return;
        }
    } else if (o->bw) {
        cm[0] = cm[1] = cm[2] = ls;
    }
    for (int c = 0; c < 3; c++) {
        if (cm[c] < 0) cm[c] = 0;
        uint64_t x = (uint64_t)t->clfb[c] * (uint64_t)cm[c];  /* < 4096·4095 */
        if (x >= (uint64_t)ls << 12) {
            cs[c] = 255;
        } else {
            uint64_t k = (x * t->rls[ls]) >> 32;  /* = x / ls, exactly */
            cs[c] = t->gamb[k];
        }
    }
}

/* One output pixel (1 or 3 samples) of pass 2, from the luminance map over
 * lbmin…lbmax. */
static inline void compat_pixel(const compat_tables *t, const dt_options *o,
                                const int *lumap, int32_t lbmin, int32_t lbmax,
                                const unsigned char *q, unsigned char *out)
{
    int cm[3], ls;
    unsigned char cs[3];
    int32_t b = compat_brt(t, q, cm, &ls);
    if (b == NOBRT) {
        if (o->bw) out[0] = 0;
        else out[0] = out[1] = out[2] = 0;
        return;
    }
    if (b < lbmin) b = lbmin;  /* cannot happen: pass 1 saw every pixel */
    int lv = lumap[(b > lbmax ? lbmax : b) - lbmin];
    if (o->bw) {
        int v = lv >> 4;
        out[0] = (unsigned char)(v > 255 ? 255 : v);
        return;
    }
    compat_chroma(t, o, b, cm, ls, cs);
    for (int k = 0; k < 3; k++) {
        uint64_t v = (uint64_t)cs[k] * (uint64_t)lv;
        if (v >= 256 * (uint64_t)t->cdiv[k]) out[k] = 255;
        else {
            v = (v * t->rcdiv[k]) >> 40;  /* = cs·lv / cdiv, exactly */
            out[k] = (unsigned char)(v > 255 ? 255 : v);
        }
    }
}

#endif
