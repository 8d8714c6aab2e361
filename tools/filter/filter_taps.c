/*
 * filter_taps.c — the exact 1-D weights of gaussfilt's default filter (filter_taps.h).
 */
#include "filter/filter_taps.h"

#include "filter/filter_io.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define WINDOW_RADII 4.0                /* 1-D window: |rho| <= 4R, omitted <= erfc(4) */
#define MAX_TAP_ENTRIES (64L << 20)     /* per-axis weight table (doubles) */

void axis_free(axis_taps *a)
{
    free(a->start);
    free(a->count);
    free(a->set);
    free(a->w);
    a->start = a->count = a->set = NULL;
    a->w = NULL;
}

void axis_range(const axis_taps *a, int i, int clip, long *lo, long *hi)
{
    int n_in = a->n_in, n_out = a->n_out;
    double scale = (double)n_out / n_in;
    if (a->rad > 0) {
        double unit = scale > 1 ? scale : 1.0;        /* output pixels per kernel unit */
        double half = WINDOW_RADII * a->rad * unit / scale; /* in input pixels */
        if (half < 1.0) half = 1.0;                   /* always the nearest inputs */
        double cen = (i + 0.5) * n_in / n_out - 0.5;  /* input index of the centre */
        *lo = (long)ceil(cen - half);
        *hi = (long)floor(cen + half);
    } else {
        double x0 = (double)i * n_in / n_out, x1 = (double)(i + 1) * n_in / n_out;
        *lo = (long)floor(x0);
        *hi = (long)ceil(x1) - 1;
        if (*hi < *lo) *hi = *lo;
    }
    if (clip) {
        if (*lo < 0) *lo = 0;
        if (*hi > n_in - 1) *hi = n_in - 1;
    }
}

void axis_weights(const axis_taps *a, int i, int clip, double *w)
{
    int n_in = a->n_in, n_out = a->n_out;
    long lo, hi;
    axis_range(a, i, clip, &lo, &hi);
    int n = (int)(hi - lo + 1);
    double scale = (double)n_out / n_in, sum = 0;
    if (a->rad > 0) {
        /* exp(−ρ²/R²), ρ in kernel units (output pixels, or input pixels on an enlarged
         * axis) between the centres; relative to the nearest tap, so never all zero.
         * ρ = (n_out·(2j+1) − n_in·(2i+1)) / (2·max(n_in, n_out)·R) for input j: the numerator
         * is an exact integer (< 2^43), the same for every output of one column phase
         * (its window moved by whole periods), so outputs that share a weight set
         * (axis_table) get that set's weights bit for bit, whatever their distance
         * from the phase's first output. */
        double rmin = INFINITY, denom = 2.0 * (scale > 1 ? n_out : n_in) * a->rad;
        long long ci = (long long)n_in * (2LL * i + 1);
        for (int k = 0; k < n; k++) {
            double d = (double)((long long)n_out * (2LL * (lo + k) + 1) - ci) / denom;
            if (d * d < rmin) rmin = d * d;
        }
        for (int k = 0; k < n; k++) {
            double d = (double)((long long)n_out * (2LL * (lo + k) + 1) - ci) / denom;
            w[k] = exp(-(d * d - rmin));
            sum += w[k];
        }
    } else {  /* box: the length of [x, x+1) inside the output pixel's [x0, x1), counted
               * in units of 1/n_out, where both ends are integers: exact, and the same
               * for every output of a phase, as above */
        long long x0 = (long long)i * n_in, x1 = x0 + n_in;
        for (int k = 0; k < n; k++) {
            long long l = (lo + k) * (long long)n_out, r = l + n_out;
            if (l < x0) l = x0;
            if (r > x1) r = x1;
            w[k] = r > l ? (double)(r - l) : 0;
            sum += w[k];  /* n_in in all: the window covers [x0, x1) */
        }
    }
    for (int k = 0; k < n; k++) w[k] /= sum;
}

static long gcd(long a, long b)
{
    while (b) {
        long t = a % b;
        a = b;
        b = t;
    }
    return a;
}

/* Every output's window (start unpadded, count) and, with a table, its weight set;
 * the largest count, the reach past both edges and the number of sets come back. */
static void axis_windows(axis_taps *a, int table, long P, long Q, long *maxn, long *minlo,
                         long *maxhi, long *nsets)
{
    int n_in = a->n_in, clip = !a->wrap;
    for (long i = 0; i < a->n_out; i++) {
        long lo, hi, m = i % P;
        if (!table) {  /* the window axis_weights will compute the weights for */
            axis_range(a, (int)i, clip, &lo, &hi);
        } else {
            axis_range(a, (int)m, 0, &lo, &hi);  /* the phase's window, moved by periods */
            lo += (i / P) * Q;
            hi += (i / P) * Q;
            if (clip && (lo < 0 || hi > n_in - 1)) {  /* cut by an edge: a set of its own */
                axis_range(a, (int)i, 1, &lo, &hi);
                a->set[i] = (int)(*nsets)++;
            } else {
                a->set[i] = (int)m;  /* phase m's weights are computed below */
            }
        }
        if (hi - lo + 1 > *maxn) *maxn = hi - lo + 1;
        if (lo < *minlo) *minlo = lo;
        if (hi > *maxhi) *maxhi = hi;
        a->start[i] = (int)lo;  /* pad added below */
        a->count[i] = (int)(hi - lo + 1);
    }
}

/* The weight table: each set once; a phase only if some uncut column uses it (its window
 * is that column's, moved by whole periods, so it fits in maxn). */
static int axis_table(axis_taps *a, long P, long nsets, char *err)
{
    long maxn = a->ntaps;
    a->w = gf_alloc(sizeof(double) * (size_t)nsets * (size_t)maxn, "filter weights", err);
    unsigned char *done = a->w ? gf_alloc((size_t)P, "filter taps", err) : NULL;
    if (!done) return -1;
    for (long k = 0; k < nsets * maxn; k++) a->w[k] = 0;
    memset(done, 0, (size_t)P);
    for (long i = 0; i < a->n_out; i++) {
        if (a->set[i] >= P) {
            axis_weights(a, (int)i, 1, a->w + (size_t)a->set[i] * maxn);
        } else if (!done[a->set[i]]) {
            axis_weights(a, a->set[i], 0, a->w + (size_t)a->set[i] * maxn);
            done[a->set[i]] = 1;
        }
    }
    free(done);
    return 0;
}

int axis_build(axis_taps *a, int n_in, int n_out, double rad, int wrap, int table,
               char err[ERRLEN])
{
    memset(a, 0, sizeof *a);
    a->n_in = n_in;
    a->n_out = n_out;
    a->rad = rad;
    a->wrap = rad > 0 && wrap;  /* a box never reaches past the edges */
    long g = gcd(n_in, n_out), P = n_out / g, Q = n_in / g;
    size_t nbytes = sizeof(int) * (size_t)n_out;  /* n_out <= RGBE_MAX_DIM */
    if (!(a->start = gf_alloc(nbytes, "filter taps", err)) ||
        !(a->count = gf_alloc(nbytes, "filter taps", err)) ||
        (table && !(a->set = gf_alloc(nbytes, "filter taps", err)))) {
        axis_free(a);
        return -1;
    }
    long maxn = 1, minlo = 0, maxhi = n_in - 1, nsets = P;
    axis_windows(a, table, P, Q, &maxn, &minlo, &maxhi, &nsets);
    if ((double)maxn * (table ? nsets : 1) > (double)MAX_TAP_ENTRIES ||
        -minlo > RGBE_MAX_DIM || maxhi - (n_in - 1) > RGBE_MAX_DIM) {
        snprintf(err, ERRLEN, "radius %g needs %ld taps per output pixel for %d -> %d "
                 "pixels: too large a window", rad, maxn, n_in, n_out);
        axis_free(a);
        return -1;
    }
    a->ntaps = (int)maxn;
    long padr = maxhi - (n_in - 1);
    a->pad = (int)(-minlo > padr ? -minlo : padr);
    for (long i = 0; i < n_out; i++) a->start[i] += a->pad;
    if (table && axis_table(a, P, nsets, err) < 0) {
        axis_free(a);
        return -1;
    }
    return 0;
}
