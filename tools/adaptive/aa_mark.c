/*
 * aa_mark.c — stage F's first pass and refinement criterion (aa.h).
 *
 * The criterion scores every output pixel that has samples:
 *   - contrast: the largest difference, in a perceptual encoding of luminance (PU21, or
 *     log10), between the pixel's mean and each of its 8 neighbours' (the seam periodic
 *     with wrap, never across a panel's edge), and between the pixel's own samples;
 *     divided by the threshold;
 *   - geometry: geom_score when the pixel's first sample and a neighbour's differ in
 *     modifier, normal (cosine below ncos) or distance (by more than zrel of the nearer),
 *     or when the pixel's own samples differ so; 0 without geometry;
 * its score is the larger, times min(1, f·cos(latitude of the row's centre)) with
 * solid_angle: at latitude φ the equirect projection already samples 1/cos φ times
 * denser across than at the horizon, and once that reaches the factor f (φ ≥ 70.5° for
 * f = 3) nine subpixels add nothing the headset can show. Score ≥ 1 marks the pixel; the marks grow
 * by `dilation` pixels (a square, within the panel, across a wrapped seam), and every
 * subpixel of a marked pixel not yet traced is listed.
 */
#include "adaptive/aa.h"
#include "common/mix64.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

/* PU21 (Mantiuk & Azimi 2021, 'banding_glare'): absolute cd/m² to perceptually uniform
 * units, the accuracy study's encoding (radpano/metrics.py). */
static double pu21(double L)
{
    static const double p[7] = {0.353487901, 0.3734658629, 8.277049286e-05, 0.9062562627,
                                0.09150303166, 0.9099517204, 596.3148142};
    if (L < 0.005) L = 0.005;
    if (L > 10000.0) L = 10000.0;
    double y = pow(L, p[3]);
    double v = p[6] * (pow((p[0] + p[1] * y) / (1 + p[2] * y), p[4]) - p[5]);
    return v > 0 ? v : 0;
}

static double encode(int encoding, double L)
{
    if (encoding == AA_ENC_LOG) return log10(L > 1e-3 ? L : 1e-3);
    return pu21(L);
}

/* ------------------------------------------------------------------ first pass */

/* Subpixel of output pixel (r, c): a hashed permutation of the f² subpixels over each
 * f×f block of the panel (Fisher–Yates driven by the block's hash). */
static int first_subpixel(const aa_grid *g, uint64_t seed, long r, long c)
{
    long hp = g->H / g->K, panel = r / hp, lr = r % hp;
    int f = g->f, n = f * f, perm[AA_MAX_FACTOR * AA_MAX_FACTOR];
    uint64_t h = mix64(seed * 0x9e3779b97f4a7c15ULL ^ mix64(((uint64_t)panel << 42) ^
                       ((uint64_t)(lr / f) << 21) ^ (uint64_t)(c / f)));
    for (int k = 0; k < n; k++) perm[k] = k;
    for (int k = n - 1; k > 0; k--) {
        h = mix64(h + 0x632be59bd9b4e019ULL);
        int j = (int)(h % (uint64_t)(k + 1));
        int t = perm[k];
        perm[k] = perm[j];
        perm[j] = t;
    }
    return perm[(lr % f) * f + c % f];
}

int aa_first_pass(const aa_grid *g, uint64_t seed, FILE *out, const char *out_name,
                  char err[ERRLEN])
{
    int f = g->f;
    for (long R = 0; R < g->H * f; R++) {
        long r = R / f;
        for (long c = 0; c < g->W; c++) {
            int k = first_subpixel(g, seed, r, c);
            if (k / f != R % f) continue;
            if (fprintf(out, "%ld %ld\n", R, c * f + k % f) < 0) {
                snprintf(err, ERRLEN, "write error on %s at subpixel row %ld", out_name, R);
                return -1;
            }
        }
    }
    if (fflush(out) != 0) {
        snprintf(err, ERRLEN, "write error on %s", out_name);
        return -1;
    }
    return 0;
}

/* ------------------------------------------------------------------ criterion */

/* Neighbour column c + dc: wrapped, or −1 past an edge. */
static long neighbour_col(const aa_grid *g, long c, int dc)
{
    long x = c + dc;
    if (x >= 0 && x < g->W) return x;
    return g->wrap ? (x + g->W) % g->W : -1;
}

/* The spread of one pixel's own samples, encoded. */
static double own_spread(const aa_store *s, const aa_criterion *cr, long r, long c)
{
    int f = s->g.f;
    unsigned mask = s->present[(size_t)r * (size_t)s->g.W + (size_t)c];
    double lo = INFINITY, hi = -INFINITY;
    for (int k = 0; k < f * f; k++) {
        if (!(mask >> k & 1)) continue;
        float rgb[3];
        long R = r * f + k / f, C = c * f + k % f;
        rgbe_to_float(s->rgbe + 4 * ((size_t)R * (size_t)s->fw + (size_t)C), rgb);
        double e = encode(cr->encoding, rgbe_luminance(rgb, 1.0));
        if (e < lo) lo = e;
        if (e > hi) hi = e;
    }
    return hi > lo ? hi - lo : 0;
}

int aa_marks(const aa_store *s, const aa_criterion *cr, unsigned char *mark,
             char err[ERRLEN])
{
    const aa_grid *g = &s->g;
    size_t n = (size_t)g->W * (size_t)g->H;
    double *enc = malloc(n * sizeof *enc);
    if (!enc) {
        snprintf(err, ERRLEN, "out of memory for %zu pixels' luminance", n);
        return -1;
    }
    for (long r = 0; r < g->H; r++)
        for (long c = 0; c < g->W; c++) {
            double L = aa_pixel_luminance(s, r, c);
            enc[(size_t)r * g->W + c] = L < 0 ? NAN : encode(cr->encoding, L);
        }
    long hp = g->H / g->K;
    for (long r = 0; r < g->H; r++) {
        long top = r / hp * hp;
        double w = cr->solid_angle ? g->f * cos(PI * (0.5 - ((r - top) + 0.5) / hp)) : 1.0;
        if (w > 1) w = 1;
        for (long c = 0; c < g->W; c++) {
            size_t p = (size_t)r * g->W + c;
            mark[p] = 0;
            if (isnan(enc[p])) continue;
            double con = own_spread(s, cr, r, c);
            int geo = cr->geometry && s->mixed[p];
            for (int dr = -1; dr <= 1; dr++) {
                long y = r + dr;
                if (y < top || y >= top + hp) continue;
                for (int dc = -1; dc <= 1; dc++) {
                    long x = neighbour_col(g, c, dc);
                    if ((!dr && !dc) || x < 0) continue;
                    size_t q = (size_t)y * g->W + x;
                    if (isnan(enc[q])) continue;
                    double d = fabs(enc[p] - enc[q]);
                    if (d > con) con = d;
                    if (cr->geometry && !geo) {
                        const float *a = s->nrm + 3 * p, *b = s->nrm + 3 * q;
                        double dot = (double)a[0] * b[0] + (double)a[1] * b[1] +
                                     (double)a[2] * b[2];
                        double lo = s->dist[p] < s->dist[q] ? s->dist[p] : s->dist[q];
                        geo = s->mod[p] != s->mod[q] || dot < g->ncos ||
                              fabs((double)s->dist[p] - s->dist[q]) > g->zrel * lo;
                    }
                }
            }
            double sc = con / cr->threshold, sg = geo ? cr->geom_score : 0;
            if (sc * w >= 1) mark[p] = 1;
            else if (sg * w >= 1) mark[p] = 2;
        }
    }
    free(enc);
    return 0;
}

int aa_refine(const aa_store *s, const aa_criterion *cr, FILE *out, const char *out_name,
              aa_mark_stats *st, char err[ERRLEN])
{
    const aa_grid *g = &s->g;
    size_t n = (size_t)g->W * (size_t)g->H;
    unsigned char *mark = malloc(n), *grown = calloc(n, 1);
    int rc = 0;
    memset(st, 0, sizeof *st);
    if (!mark || !grown) {
        snprintf(err, ERRLEN, "out of memory for %zu pixels' marks", n);
        rc = -1;
    } else {
        rc = aa_marks(s, cr, mark, err);
    }
    long hp = g->H / g->K, d = cr->dilation;
    for (long r = 0; rc == 0 && r < g->H; r++) {
        long top = r / hp * hp;
        for (long c = 0; c < g->W; c++) {
            unsigned char m = mark[(size_t)r * g->W + c];
            if (!m) continue;
            st->contrast += m == 1;
            st->geometry += m == 2;
            for (long y = r - d; y <= r + d; y++) {
                if (y < top || y >= top + hp) continue;
                for (long dc = -d; dc <= d; dc++) {
                    long x = c + dc;
                    if (x < 0 || x >= g->W) {
                        if (!g->wrap) continue;
                        x = ((x % g->W) + g->W) % g->W;
                    }
                    grown[(size_t)y * g->W + x] = 1;
                }
            }
        }
    }
    int f = g->f, full = (1 << (f * f)) - 1;
    for (size_t p = 0; rc == 0 && p < n; p++) {
        st->marked += mark[p] != 0;
        st->dilated += grown[p];
    }
    for (long R = 0; rc == 0 && R < g->H * f; R++) {
        long r = R / f;
        for (long C = 0; C < g->W * f; C++) {
            size_t p = (size_t)r * g->W + (size_t)(C / f);
            if (!grown[p] || s->present[p] == full) continue;
            if (s->present[p] >> ((R % f) * f + C % f) & 1) continue;
            if (fprintf(out, "%ld %ld\n", R, C) < 0) {
                snprintf(err, ERRLEN, "write error on %s at subpixel %ld %ld", out_name, R,
                         C);
                rc = -1;
                break;
            }
            st->listed++;
        }
    }
    if (rc == 0 && fflush(out) != 0) {
        snprintf(err, ERRLEN, "write error on %s", out_name);
        rc = -1;
    }
    free(mark);
    free(grown);
    return rc;
}
