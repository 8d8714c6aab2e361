/* tonekernel.c — the single-precision kernel, portable and AVX2, and the double path's
 * tables (tonekernel.h). */
#include "tone/tonekernel.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define K_LOG2_N 9
static const float K_LOG2[K_LOG2_N] = {
    1.442695004e+00f, -7.213473334e-01f, 4.809106099e-01f, -3.607048281e-01f,
    2.879183245e-01f, -2.389203398e-01f, 2.156698590e-01f, -2.074210350e-01f,
    1.261484662e-01f};
#define K_EXP2_N 7
static const float K_EXP2[K_EXP2_N] = {1.0f, 6.931472067e-01f, 2.402265121e-01f,
                                       5.550327214e-02f, 9.618025603e-03f, 1.340043217e-03f,
                                       1.546973198e-04f};
#define K_SUB 16          /* table nodes per stretched histogram bin */
#define K_LINSTEP 4       /* linear mapping: table nodes per brightness unit */
#define K_MAXNODES (1 << 22)
#define K_YTINY 1e-30f    /* y at or below: black (a colour matrix can make it ≤ 0) */
#define K_CODE0 ((127 - GAM_OCT) << 9)  /* float bits >> 14 of 2^-40: cell 0 of c8/t8 */



static inline float k_bits_float(uint32_t u)
{
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

/* log2 v for a positive normal v: v = 2^k·m, m in [√½, √2), log2 m = z·P(z), z = m − 1 */
static inline float k_log2m(float v, int32_t *k)
{
    uint32_t u;
    memcpy(&u, &v, sizeof u);
    int32_t e = (int32_t)((u + 0x004afb0du) >> 23) - 127;
    float z = k_bits_float(u - ((uint32_t)e << 23)) - 1.0f;
    float p = K_LOG2[K_LOG2_N - 1];
    for (int i = K_LOG2_N - 2; i >= 0; i--) p = fmaf(p, z, K_LOG2[i]);
    *k = e;
    return z * p;
}

/* 2^u for u in [−126, 126] */
static inline float k_exp2(float u)
{
    float n = floorf(u + 0.5f), f = u - n;
    float p = K_EXP2[K_EXP2_N - 1];
    for (int i = K_EXP2_N - 2; i >= 0; i--) p = fmaf(p, f, K_EXP2[i]);
    return p * k_bits_float((uint32_t)((int32_t)n + 127) << 23);
}

/* One pixel's colour, luminance and t; 0 when it is black (not counted, mapped to 0). */
static inline int k_decode(const kparams *kp, const unsigned char *q, float c[3], float *y,
                           float *t)
{
    float m0 = (float)q[0], m1 = (float)q[1], m2 = (float)q[2];
    for (int k = 0; k < 3; k++)
        c[k] = fmaf(kp->m[k][2], m2, fmaf(kp->m[k][1], m1, fmaf(kp->m[k][0], m0, kp->o[k])));
    float yy = fmaf(kp->w[2], m2, fmaf(kp->w[1], m1, fmaf(kp->w[0], m0, kp->wo)));
    if (q[3] == 0 || !(yy > K_YTINY)) return 0;
    int32_t e;
    float lg = k_log2m(yy, &e);
    *y = yy;
    *t = (float)(e + (int32_t)q[3] - 136) + lg;
    return 1;
}


/* round(255 v^(1/γ)) through fast_tables' c8/t8 (the cell of v's exponent and 9 mantissa
 * bits, one comparison with the cell's step), v clamped to [2^-40, 1): exact up to the
 * threshold's single-precision rounding (3e-8). */
static inline unsigned char k_code(const kparams *kp, float v)
{
    v = k_min(k_max(v, 0x1p-40f), 0x1.fffffep-1f);
    uint32_t u;
    memcpy(&u, &v, sizeof u);
    int32_t j = (int32_t)(u >> 14) - K_CODE0;
    return (unsigned char)(kp->c8[j] + (v >= kp->t8[j]));
}

/* Pass 2 for one pixel: three 8-bit codes. */
static inline void k_pixel(const kparams *kp, const unsigned char *q, unsigned char *out)
{
    float c[3], y, t;
    if (!k_decode(kp, q, c, &y, &t) || !(k_bin(kp, t) >= 0.0f)) {
        out[0] = out[1] = out[2] = 0;
        return;
    }
    float x = k_min(k_max(fmaf(t, kp->sd, kp->so), 0.0f), kp->xmax);
    int32_t i = (int32_t)x;
    float fr = x - (float)i, a = kp->tab[i];
    float d = fmaf(fr, kp->tab[i + 1] - a, a);
    float qd = d / y;
    if (kp->mesopic && t + kp->tl_off < kp->tl_hi) {  /* below MESUPPER: blend */
        float tl = k_max(t + kp->tl_off, kp->tl_lo);
        float pf = k_min(k_max(fmaf(k_exp2(tl), kp->pfa, kp->pfb), 0.0f), 1.0f);
        float s = fmaf(84.0f / 256, c[2], fmaf(156.0f / 256, c[1], 16.0f / 256 * c[0]));
        for (int k = 0; k < 3; k++) c[k] = fmaf(pf, c[k] - s, s);
    }
    for (int k = 0; k < 3; k++) out[k] = k_code(kp, c[k] * qd);
}

/* Pass 1 in portable C over pixels x0…n−1 (the AVX2 path's remainder too). */
static void k_row1_plain(const kparams *kp, const unsigned char *q, int x0, int n,
                         int32_t *bins, float *tmin, float *tmax)
{
    for (int x = x0; x < n; x++, q += 4) {
        float c[3], y, t;
        float xb = 0;
        int ok = k_decode(kp, q, c, &y, &t) && (xb = k_bin(kp, t)) >= 0.0f;
        bins[x] = ok ? (int32_t)k_min(xb, kp->nb1) : -1;
        if (ok) {
            *tmin = k_min(*tmin, t);
            *tmax = k_max(*tmax, t);
        }
    }
}

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define K_AVX2 __attribute__((target("avx2,fma")))

K_AVX2 static inline __m256 k8_log2m(__m256 v, __m256i *k)
{
    __m256i u = _mm256_castps_si256(v);
    __m256i e = _mm256_sub_epi32(
        _mm256_srli_epi32(_mm256_add_epi32(u, _mm256_set1_epi32(0x004afb0d)), 23),
        _mm256_set1_epi32(127));
    __m256 z = _mm256_sub_ps(_mm256_castsi256_ps(_mm256_sub_epi32(u, _mm256_slli_epi32(e, 23))),
                             _mm256_set1_ps(1.0f));
    __m256 p = _mm256_set1_ps(K_LOG2[K_LOG2_N - 1]);
    for (int i = K_LOG2_N - 2; i >= 0; i--) p = _mm256_fmadd_ps(p, z, _mm256_set1_ps(K_LOG2[i]));
    *k = e;
    return _mm256_mul_ps(z, p);
}

K_AVX2 static inline __m256 k8_exp2(__m256 u)
{
    __m256 n = _mm256_floor_ps(_mm256_add_ps(u, _mm256_set1_ps(0.5f)));
    __m256 f = _mm256_sub_ps(u, n);
    __m256 p = _mm256_set1_ps(K_EXP2[K_EXP2_N - 1]);
    for (int i = K_EXP2_N - 2; i >= 0; i--) p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(K_EXP2[i]));
    __m256i s = _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvttps_epi32(n), _mm256_set1_epi32(127)),
                                  23);
    return _mm256_mul_ps(p, _mm256_castsi256_ps(s));
}

/* Eight pixels: colour, y, t and the mask of the ones that are not black. */
K_AVX2 static inline __m256 k8_decode(const kparams *kp, const unsigned char *q, __m256 c[3],
                                      __m256 *y, __m256 *t)
{
    __m256i px = _mm256_loadu_si256((const __m256i *)(const void *)q);
    __m256i ff = _mm256_set1_epi32(0xff);
    __m256 m0 = _mm256_cvtepi32_ps(_mm256_and_si256(px, ff));
    __m256 m1 = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(px, 8), ff));
    __m256 m2 = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(px, 16), ff));
    __m256i ex = _mm256_srli_epi32(px, 24);
    for (int k = 0; k < 3; k++)
        c[k] = _mm256_fmadd_ps(_mm256_set1_ps(kp->m[k][2]), m2,
               _mm256_fmadd_ps(_mm256_set1_ps(kp->m[k][1]), m1,
               _mm256_fmadd_ps(_mm256_set1_ps(kp->m[k][0]), m0, _mm256_set1_ps(kp->o[k]))));
    __m256 yy = _mm256_fmadd_ps(_mm256_set1_ps(kp->w[2]), m2,
                _mm256_fmadd_ps(_mm256_set1_ps(kp->w[1]), m1,
                _mm256_fmadd_ps(_mm256_set1_ps(kp->w[0]), m0, _mm256_set1_ps(kp->wo))));
    __m256 ok = _mm256_and_ps(
        _mm256_cmp_ps(yy, _mm256_set1_ps(K_YTINY), _CMP_GT_OQ),
        _mm256_castsi256_ps(_mm256_xor_si256(_mm256_cmpeq_epi32(ex, _mm256_setzero_si256()),
                                             _mm256_set1_epi32(-1))));
    yy = _mm256_blendv_ps(_mm256_set1_ps(1.0f), yy, ok);  /* black lanes: harmless values */
    __m256i e;
    __m256 lg = k8_log2m(yy, &e);
    *y = yy;
    *t = _mm256_add_ps(_mm256_cvtepi32_ps(_mm256_sub_epi32(_mm256_add_epi32(e, ex),
                                                           _mm256_set1_epi32(136))), lg);
    return ok;
}

K_AVX2 static inline __m256i k8_code(const kparams *kp, __m256 v)
{
    v = _mm256_min_ps(_mm256_max_ps(v, _mm256_set1_ps(0x1p-40f)),
                      _mm256_set1_ps(0x1.fffffep-1f));
    __m256i j = _mm256_sub_epi32(_mm256_srli_epi32(_mm256_castps_si256(v), 14),
                                 _mm256_set1_epi32(K_CODE0));
    __m256i c = _mm256_and_si256(_mm256_i32gather_epi32((const int *)(const void *)kp->c8, j, 1),
                                 _mm256_set1_epi32(0xff));
    __m256 t = _mm256_i32gather_ps(kp->t8, j, 4);
    /* v ≥ t: the mask is −1, so subtract it */
    return _mm256_sub_epi32(c, _mm256_castps_si256(_mm256_cmp_ps(v, t, _CMP_GE_OQ)));
}

/* Pass 2's values v = d·c'/y of nb groups of 8 pixels into vb. */
K_AVX2 static inline void k8_values(const kparams *kp, const unsigned char *q, int nb,
                                    float vb[3][64])
{
    for (int jb = 0; jb < nb; jb++, q += 32) {
        __m256 c[3], y, t;
        __m256 ok = k8_decode(kp, q, c, &y, &t);
        ok = _mm256_and_ps(ok, _mm256_cmp_ps(_mm256_fmadd_ps(t, _mm256_set1_ps(kp->a1),
                                                             _mm256_set1_ps(kp->b1)),
                                             _mm256_setzero_ps(), _CMP_GE_OQ));
        __m256 xx = _mm256_min_ps(_mm256_max_ps(_mm256_fmadd_ps(t, _mm256_set1_ps(kp->sd),
                                                                _mm256_set1_ps(kp->so)),
                                                _mm256_setzero_ps()), _mm256_set1_ps(kp->xmax));
        __m256i i = _mm256_cvttps_epi32(xx);
        __m256 fr = _mm256_sub_ps(xx, _mm256_cvtepi32_ps(i));
        __m256 a = _mm256_i32gather_ps(kp->tab, i, 4);
        __m256 b = _mm256_i32gather_ps(kp->tab + 1, i, 4);
        __m256 d = _mm256_fmadd_ps(fr, _mm256_sub_ps(b, a), a);
        __m256 qd = _mm256_and_ps(_mm256_div_ps(d, y), ok);  /* black: every v is 0 */
        __m256 tl = _mm256_add_ps(t, _mm256_set1_ps(kp->tl_off));
        __m256 dark = _mm256_cmp_ps(tl, _mm256_set1_ps(kp->tl_hi), _CMP_LT_OQ);
        if (kp->mesopic && _mm256_movemask_ps(dark)) {  /* a lane below MESUPPER: blend */
            tl = _mm256_max_ps(tl, _mm256_set1_ps(kp->tl_lo));
            __m256 pf = _mm256_min_ps(_mm256_max_ps(_mm256_fmadd_ps(k8_exp2(tl),
                                                                    _mm256_set1_ps(kp->pfa),
                                                                    _mm256_set1_ps(kp->pfb)),
                                                    _mm256_setzero_ps()), _mm256_set1_ps(1.0f));
            __m256 s = _mm256_fmadd_ps(_mm256_set1_ps(84.0f / 256), c[2],
                       _mm256_fmadd_ps(_mm256_set1_ps(156.0f / 256), c[1],
                                       _mm256_mul_ps(_mm256_set1_ps(16.0f / 256), c[0])));
            for (int k = 0; k < 3; k++)
                c[k] = _mm256_blendv_ps(c[k], _mm256_fmadd_ps(pf, _mm256_sub_ps(c[k], s), s),
                                        dark);
        }
        for (int k = 0; k < 3; k++) _mm256_storeu_ps(vb[k] + 8 * jb, _mm256_mul_ps(c[k], qd));
    }
}

/* The codes of nb groups of 8 values in vb, packed as RGB bytes. */
K_AVX2 static inline void k8_codes(const kparams *kp, float vb[3][64], int nb,
                                   unsigned char *out)
{
    for (int jb = 0; jb < nb; jb++, out += 24) {
        __m256i r = k8_code(kp, _mm256_loadu_ps(vb[0] + 8 * jb));
        __m256i g = k8_code(kp, _mm256_loadu_ps(vb[1] + 8 * jb));
        __m256i bl = k8_code(kp, _mm256_loadu_ps(vb[2] + 8 * jb));
        __m256i px = _mm256_or_si256(r, _mm256_or_si256(_mm256_slli_epi32(g, 8),
                                                        _mm256_slli_epi32(bl, 16)));
        px = _mm256_shuffle_epi8(px, _mm256_setr_epi8(0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14,
                                                      -1, -1, -1, -1, 0, 1, 2, 4, 5, 6, 8, 9,
                                                      10, 12, 13, 14, -1, -1, -1, -1));
        unsigned char tmp[32];
        _mm256_storeu_si256((__m256i *)(void *)tmp, px);
        memcpy(out, tmp, 12);
        memcpy(out + 12, tmp + 16, 12);
    }
}

K_AVX2 static void k8_row2(const kparams *kp, const unsigned char *q, int n, unsigned char *out)
{
    int x = 0;
    float vb[3][64];  /* blocks of up to 64 pixels in two loops: short chains overlap */
    while (x + 8 <= n) {
        int nb = (n - x) / 8 < 8 ? (n - x) / 8 : 8;
        k8_values(kp, q, nb, vb);
        k8_codes(kp, vb, nb, out);
        q += 32 * nb;
        out += 24 * nb;
        x += 8 * nb;
    }
    for (; x < n; x++, q += 4, out += 3) k_pixel(kp, q, out);
}

/* Pass 1, eight pixels at a time: bins (−1: not counted) and the range of t. */
K_AVX2 static void k8_row1(const kparams *kp, const unsigned char *q, int n, int32_t *bins,
                           float *tmin, float *tmax)
{
    __m256 lo = _mm256_set1_ps(*tmin), hi = _mm256_set1_ps(*tmax);
    int x = 0;
    for (; x + 8 <= n; x += 8, q += 32) {
        __m256 c[3], y, t;
        __m256 ok = k8_decode(kp, q, c, &y, &t);
        __m256 xb = _mm256_fmadd_ps(t, _mm256_set1_ps(kp->a1), _mm256_set1_ps(kp->b1));
        ok = _mm256_and_ps(ok, _mm256_cmp_ps(xb, _mm256_setzero_ps(), _CMP_GE_OQ));
        xb = _mm256_min_ps(xb, _mm256_set1_ps(kp->nb1));
        __m256i bi = _mm256_blendv_epi8(_mm256_set1_epi32(-1), _mm256_cvttps_epi32(xb),
                                        _mm256_castps_si256(ok));
        _mm256_storeu_si256((__m256i *)(void *)(bins + x), bi);
        lo = _mm256_min_ps(lo, _mm256_blendv_ps(_mm256_set1_ps(HUGE_VALF), t, ok));
        hi = _mm256_max_ps(hi, _mm256_blendv_ps(_mm256_set1_ps(-HUGE_VALF), t, ok));
    }
    float l[8], h[8];
    _mm256_storeu_ps(l, lo);
    _mm256_storeu_ps(h, hi);
    for (int k = 0; k < 8; k++) {
        *tmin = k_min(*tmin, l[k]);
        *tmax = k_max(*tmax, h[k]);
    }
    k_row1_plain(kp, q, x, n, bins, tmin, tmax);
}

int kernel_have_avx2(void)
{
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}
#else
int kernel_have_avx2(void) { return 0; }
#endif

void kernel_row1(const kparams *kp, int simd, const unsigned char *q, int n, int32_t *bins,
                 float *tmin, float *tmax)
{
#if defined(__GNUC__) && defined(__x86_64__)
    if (simd) {
        k8_row1(kp, q, n, bins, tmin, tmax);
        return;
    }
#endif
    (void)simd;
    k_row1_plain(kp, q, 0, n, bins, tmin, tmax);
}

void kernel_row2(const kparams *kp, int simd, const unsigned char *q, int n,
                 unsigned char *out)
{
#if defined(__GNUC__) && defined(__x86_64__)
    if (simd) {
        k8_row2(kp, q, n, out);
        return;
    }
#endif
    (void)simd;
    for (int x = 0; x < n; x++, q += 4, out += 3) k_pixel(kp, q, out);
}

void kernel_decode_setup(kparams *kp, const colour_space *cs, double lninpsf, size_t nbins)
{
    for (int k = 0; k < 3; k++) {
        double os = 0;
        for (int j = 0; j < 3; j++) {
            kp->m[k][j] = (float)cs->m.a[k][j];
            os += cs->m.a[k][j];
        }
        kp->o[k] = (float)(0.5 * os);
    }
    double ws = 0;
    for (int j = 0; j < 3; j++) {
        double wj = 0;
        for (int k = 0; k < 3; k++) wj += cs->clf[k] * cs->m.a[k][j];
        kp->w[j] = (float)wj;
        ws += wj;
    }
    kp->wo = (float)(0.5 * ws);
    kp->a1 = (float)(BRTSCALE * LN2 / HISTEP);
    kp->b1 = (float)((BRTSCALE * lninpsf - MINBRT) / HISTEP);
    kp->nb1 = (float)(nbins - 1);
}

/* The table's nodes: d at node i, nd of them (see the comment at the top). */
static void table_nodes(float *tab, size_t nd, double sd, const mapping *mp,
                        const histogram *hg, const dt_options *o, double lninpsf, float tmin)
{
    for (size_t i = 0; i < nd; i++) {
        if (mp->linear) {
            double b = BRTSCALE * (((double)tmin + (double)i / sd) * LN2 + lninpsf);
            tab[i] = (float)tone_display_fraction(mp, hg, o, b);
        } else {  /* node i: i/K_SUB of the way along the stretched bins */
            size_t j = i / K_SUB;
            double fr = (double)(i % K_SUB) / K_SUB;
            double pp = (1 - fr) * mp->cumf[j] + fr * mp->cumf[j + 1];
            tab[i] = (float)((exp(log(o->ldyn) * pp) - 1) / (o->ldyn - 1));
        }
    }
    tab[nd] = tab[nd - 1];
}

int kernel_table(kparams *kp, const mapping *mp, const histogram *hg, const dt_options *o,
                 const fast_tables *ft, double inpsf, float tmin, float tmax, float **tabp)
{
    if (o->bw || o->bits16 || o->exact || !ft->fast8 || !(o->ldyn < 1e30)) return 0;
    double span = (double)tmax - (double)tmin, sd;
    size_t nd;
    if (mp->linear) {
        sd = K_LINSTEP * BRTSCALE * LN2;  /* nodes per unit of t */
        if (span * sd > K_MAXNODES) return 0;
        nd = (size_t)(span * sd) + 2;
    } else {
        if (!(span > 0) || (size_t)hg->len * K_SUB >= K_MAXNODES) return 0;
        nd = (size_t)hg->len * K_SUB + 1;
        sd = (double)hg->len * K_SUB / span;
    }
    float *tab = malloc((nd + 1) * sizeof *tab);
    if (!tab) return -1;
    table_nodes(tab, nd, sd, mp, hg, o, log(inpsf), tmin);
    *tabp = tab;
    kp->tab = tab;
    kp->sd = (float)sd;
    kp->so = (float)(-(double)tmin * sd);
    kp->xmax = (float)(nd - 1);
    kp->mesopic = o->mesopic;
    kp->tl_off = (float)log2(inpsf);
    kp->tl_lo = (float)(log2(MESLOWER) - 1);
    kp->tl_hi = (float)log2(MESUPPER);
    kp->pfa = (float)(1 / (MESUPPER - MESLOWER));
    kp->pfb = (float)(-MESLOWER / (MESUPPER - MESLOWER));
    kp->c8 = ft->c8;
    kp->t8 = ft->t8;
    return 1;
}

/* ------------------------------------------------------------------ the double path's tables */

void fasttab_setup(fast_tables *ft, double gamma)
{
    ft->ig = 1.0 / gamma;
    for (int i = 0; i <= 1 << LNT_BITS; i++) ft->lnt[i] = log1p((double)i / (1 << LNT_BITS));
    for (int j = 0; j <= GAM_OCT << GAM_BITS; j++)
        ft->gam[j] = (float)pow(ldexp(1.0 + (double)(j & ((1 << GAM_BITS) - 1)) / (1 << GAM_BITS),
                                      (j >> GAM_BITS) - GAM_OCT), ft->ig);
    for (int e = 0; e < 256; e++) ft->pow2[e] = ldexp(1.0, e - 136);
    for (int j = 0; j <= GAM_OCT << 9; j++) {
        double lo = ldexp(1.0 + (double)(j & 511) / 512, (j >> 9) - GAM_OCT);
        double hi = ldexp(1.0 + (double)((j & 511) + 1) / 512, (j >> 9) - GAM_OCT);
        int k = (int)(255 * pow(lo, ft->ig) + 0.5);
        double t = pow((k + 0.5) / 255, gamma);
        ft->c8[j] = (unsigned char)(k > 255 ? 255 : k);
        ft->t8[j] = k < 255 && t < hi ? (float)t : 2.0f;
    }
    memset(ft->c8 + (GAM_OCT << 9) + 1, 0, 3);
    ft->fast8 = ft->c8[0] == 0 && ft->t8[0] > 0x1p-40;
}
