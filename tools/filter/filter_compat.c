/*
 * filter_compat.c — gaussfilt -compat: pfilt's arithmetic and header rules exactly
 * (docs/DESIGN.md §B; filter.h, filter_io.h).
 *
 * Two-pass auto-exposure (E = 0.5 / mean brightness of the pixels with 0 < bright <
 * 100 × input EXPOSURE) unless -1; pixels scaled by E as a float; the 0.05-quantised
 * float kernel on pfilt's asymmetric square window (or its box membership rules); float
 * accumulation; EXPOSURE= omitted within [0.98, 1.02]; PIXASPECT= outside [0.995, 1.005];
 * pfilt's own seam wrap when the header's VIEW= is cylindrical (-vtc) and at least 360°
 * wide (-vh). The second pass over a pipe reads a spooled copy of the rows (filter_io.c).
 * Refused (not reproduced): XYZE input, a Gaussian that enlarges, and kernels narrower
 * than COMPAT_MIN_RAD input pixels.
 *
 * Contract: gf_run_compat returns 0, or −1 with a message in err; all it allocated is
 * freed on every path.
 */
#include "filter/filter_io.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* -compat refuses R/x_c or R/y_r below this (R in input pixels): there pfilt's outputs
 * were seen to equal single far input pixels whose weight by its formula is ~1e-39, as
 * if it read weights from outside its kernel table; every case at or above it matched. */
#define COMPAT_MIN_RAD 0.25
#define MAX_RING_BYTES (1LL << 31)      /* input rows held for the vertical window */

typedef struct {
    int W, H;
    long ncols, nrows;
    double x_c, y_r;          /* output / input size per axis */
    int wrap, gauss;
    double R, d0, E;
    long xrad, yrad, S;       /* window half-sizes, rows held */
    int ntab;
    float *tab;               /* the weights of k = (int)(20u + .5), k < ntab */
    float *ring, *out;
    unsigned char *raw;
    int *xcent;
    gf_decoder dec;
    gf_sink k;
} compat;

/* pfilt's brightness of a decoded pixel (compiled luminance weights, in double). */
static inline double bright(const float *v)
{
    return RGBE_LUM_R * v[0] + RGBE_LUM_G * v[1] + RGBE_LUM_B * v[2];
}

/* Pass 1: the mean brightness of the pixels with 0 < bright < hot; the source is then
 * rewound (or its spooled rows opened) for pass 2. */
static int compat_pass1(gf_source *s, compat *c, double *mean, char *err)
{
    double hot = 100.0 * s->rd.hdr.exposure;
    float *rgb = gf_alloc(sizeof(float) * 3 * (size_t)c->W, "an input row", err);
    if (!rgb || gf_source_spool_begin(s, err) < 0) {
        free(rgb);
        return -1;
    }
    double sum = 0;
    long long n = 0;
    for (int y = 0; y < c->H; y++) {
        if (gf_source_read_raw(s, c->raw, err) < 0 ||
            gf_source_spool_row(s, y, c->raw, err) < 0) {
            free(rgb);
            return -1;
        }
        gf_decode_row(&c->dec, c->raw, rgb, c->W);
        for (int x = 0; x < c->W; x++) {
            double b = bright(rgb + 3 * x);
            if (b > 0 && b < hot) {
                sum += b;
                n++;
            }
        }
    }
    free(rgb);
    if (gf_source_rewind(s, err) < 0) return -1;
    if (n == 0) {
        snprintf(err, ERRLEN, "%s: picture too dark or too bright for the automatic "
                 "exposure (no pixel with 0 < brightness < %g); use -1", s->name, hot);
        return -1;
    }
    *mean = sum / (double)n;
    return 0;
}

/* pfilt's quantised Gaussian: w(k) for k = (int)(20u + .5), as float (k is passed as a
 * double holding that integer, so that a far tap of a tiny radius cannot overflow). */
static inline float gauss_q(double k, double d0)
{
    return (float)(k * 0.05 <= d0 ? exp(-d0) : exp(-k * 0.05));
}

/* Whether the header's VIEW= lines, read in order as pfilt does (later options override
 * earlier ones, the default view is a 45° perspective), describe a cylindrical view
 * (-vtc) at least 360° wide (-vh): pfilt then filters across the left/right seam. */
static int view_is_360(const rgbe_header *h)
{
    char type = 'v';
    double hsize = 45;
    const char *p = h->text;
    while (p && *p) {
        const char *eol = strchr(p, '\n');
        size_t n = eol ? (size_t)(eol - p) : strlen(p);
        if (n > 5 && !strncmp(p, "VIEW=", 5)) {
            char line[1024];
            if (n >= sizeof line) n = sizeof line - 1;
            memcpy(line, p, n);
            line[n] = '\0';
            char *save = NULL;
            for (char *t = strtok_r(line + 5, " \t", &save); t; t = strtok_r(NULL, " \t", &save)) {
                if (!strncmp(t, "-vt", 3) && t[3]) {
                    type = t[3];
                } else if (!strcmp(t, "-vh")) {
                    char *v = strtok_r(NULL, " \t", &save), *end;
                    if (!v) break;
                    double d = strtod(v, &end);
                    if (end != v) hsize = d;
                }
            }
        }
        p = eol ? eol + 1 : NULL;
    }
    return type == 'c' && hsize >= 360.0;
}

/* What -compat refuses, and the output size. */
static int compat_check(const gf_options *o, const rgbe_header *h, compat *c, char *err)
{
    if (h->xyze) {
        snprintf(err, ERRLEN, "-compat: the input is XYZE; pfilt's exposure rules need RGBE");
        return -1;
    }
    c->ncols = gf_out_size(c->W, o->xdiv, o->xabs);
    c->nrows = gf_out_size(c->H, o->ydiv, o->yabs);
    if (c->ncols < 1 || c->nrows < 1) {
        snprintf(err, ERRLEN, "%d x %d input gives %ld x %ld output pixels: need at "
                 "least 1", c->W, c->H, c->ncols, c->nrows);
        return -1;
    }
    if (c->ncols > RGBE_MAX_DIM || c->nrows > RGBE_MAX_DIM) {
        snprintf(err, ERRLEN, "output %ld x %ld is larger than %d on a side", c->ncols,
                 c->nrows, RGBE_MAX_DIM);
        return -1;
    }
    double x_c = c->x_c = (double)c->ncols / c->W, y_r = c->y_r = (double)c->nrows / c->H;
    if (o->rad > 0 && (o->rad / x_c < COMPAT_MIN_RAD || o->rad / y_r < COMPAT_MIN_RAD)) {
        snprintf(err, ERRLEN, "-compat -r %g: a kernel this narrow (%.3g x %.3g input "
                 "pixels, below %g) is not reproduced: pfilt's output there does not follow "
                 "its own kernel formula; use a larger radius or drop -compat", o->rad,
                 o->rad / x_c, o->rad / y_r, COMPAT_MIN_RAD);
        return -1;
    }
    if (o->rad > 0 && (x_c > 1.0 || y_r > 1.0)) {
        snprintf(err, ERRLEN, "-compat -r %g: enlarging %d x %d to %ld x %ld is not "
                 "reproduced (pfilt's Gaussian changes meaning when enlarging); reduce, use "
                 "the box filter, or drop -compat", o->rad, c->W, c->H, c->ncols, c->nrows);
        return -1;
    }
    return 0;
}

/* pfilt's windows and kernel table, and the buffers of pass 2. */
static int compat_setup(compat *c, char *err)
{
    double R = c->R;
    if (c->gauss) {
        c->xrad = (long)(2.0 * R / c->x_c + 1);
        c->yrad = (long)(2.0 * R / c->y_r + 1);
    } else {  /* box: generous windows; membership is decided per pixel */
        c->xrad = (long)(1.0 / c->x_c) + 2;
        c->yrad = (long)(1.0 / c->y_r) + 2;
    }
    if (c->xrad > RGBE_MAX_DIM) c->xrad = RGBE_MAX_DIM;
    if (c->yrad > c->H) c->yrad = c->H;
    c->S = 2 * c->yrad + 1;
    if (c->S > c->H) c->S = c->H;
    if ((double)c->S * c->W * 3 * sizeof(float) > (double)MAX_RING_BYTES) {
        snprintf(err, ERRLEN, "the window of %ld rows of %d pixels is too large", c->S, c->W);
        return -1;
    }
    c->d0 = c->gauss ? c->x_c * c->y_r * 0.25 / (R * R) : 0;
    c->ntab = 1;
    if (c->gauss) {
        double ux = c->x_c * (c->xrad + 2.0) / R, uy = c->y_r * (c->yrad + 2.0) / R;
        double kmax = 20.0 * (ux * ux + uy * uy) + 2;
        c->ntab = kmax < 65536 ? (int)kmax : 65536;  /* beyond: computed when met */
        c->tab = gf_alloc(sizeof(float) * (size_t)c->ntab, "the kernel table", err);
        if (!c->tab) return -1;
        for (int q = 0; q < c->ntab; q++) c->tab[q] = gauss_q(q, c->d0);
    }
    c->ring = gf_alloc(sizeof(float) * 3 * (size_t)c->W * (size_t)c->S, "the row window", err);
    return c->ring ? 0 : -1;
}

/* Output pixel (r, col) of the Gaussian: pfilt's float sums of the quantised weights. */
static void compat_gauss(const compat *c, long r, long col, long ycent, float cs[3])
{
    long xc = c->xcent[col];
    double wsum = 1e-6;
    for (long y = ycent - c->yrad; y <= ycent + c->yrad; y++) {
        if (y < 0) continue;
        if (y >= c->H) break;
        const float *row = c->ring + 3 * (size_t)c->W * (size_t)(y % c->S);
        double dy = (c->y_r * (y + .5) - (r + .5)) / c->R;
        for (long x = xc - c->xrad; x <= xc + c->xrad; x++) {
            long xs = x;  /* the pixel used: x, or its wrapped twin */
            if (x < 0 || x >= c->W) {
                if (!c->wrap) {
                    if (x < 0) continue;
                    break;
                }
                xs = x < 0 ? x + c->W : x - c->W;
                if (xs < 0 || xs >= c->W) continue;
            }
            double dx = (c->x_c * (x + .5) - (col + .5)) / c->R;
            double q = 20.0 * (dx * dx + dy * dy) + .5;  /* k = (int)q */
            double wt = q < c->ntab ? c->tab[(int)q] : gauss_q(floor(q), c->d0);
            wsum += wt;
            for (int ch = 0; ch < 3; ch++) cs[ch] += (float)(row[3 * xs + ch] * wt);
        }
    }
    float f = (float)(1.0 / wsum);  /* pfilt scales by a float factor */
    for (int ch = 0; ch < 3; ch++) cs[ch] = (float)((double)cs[ch] * f);
}

/* pfilt's box membership of input p along one axis (ratio: output / input size) for
 * output pixel out centred on input cent: −1 before the pixel, 0 in it, 1 past it. */
static int box_side(double ratio, long p, long out, long cent)
{
    double d = ratio < 1.0 ? ratio * p - (out + .5) : (double)(p - cent);
    return d < -0.5 ? -1 : d >= 0.5 ? 1 : 0;
}

/* Output pixel (r, col) of the box: the mean of the pixels pfilt counts in. */
static void compat_box(const compat *c, long r, long col, long ycent, float cs[3])
{
    long xc = c->xcent[col], cnt = 0;
    for (long y = ycent - c->yrad; y <= ycent + c->yrad; y++) {
        int ys = y < 0 ? -1 : y >= c->H ? 1 : box_side(c->y_r, y, r, ycent);
        if (ys < 0) continue;
        if (ys > 0) break;
        const float *row = c->ring + 3 * (size_t)c->W * (size_t)(y % c->S);
        for (long x = xc - c->xrad; x <= xc + c->xrad; x++) {
            int xs = x < 0 ? -1 : x >= c->W ? 1 : box_side(c->x_c, x, col, xc);
            if (xs < 0) continue;
            if (xs > 0) break;
            cnt++;
            for (int ch = 0; ch < 3; ch++) cs[ch] += row[3 * x + ch];
        }
    }
    if (cnt > 1) {
        double f = 1.0 / cnt;
        for (int ch = 0; ch < 3; ch++) cs[ch] = (float)(cs[ch] * f);
    }
}

/* Pass 2: rows into the window (scaled by E as a float), output rows out. */
static int compat_rows(compat *c, gf_source *s, char *err)
{
    float Ef = (float)c->E;
    long next_in = 0;
    for (long r = 0; r < c->nrows; r++) {
        long ycent = (long)((r + .5) * c->H / c->nrows);
        long need = ycent + c->yrad + 1;
        if (need > c->H || r == c->nrows - 1) need = c->H;
        while (next_in < need) {
            if (gf_source_read_raw(s, c->raw, err) < 0) return -1;
            float *row = c->ring + 3 * (size_t)c->W * (size_t)(next_in % c->S);
            gf_decode_row(&c->dec, c->raw, row, c->W);
            if (c->E != 1.0)  /* pfilt scales by the exposure as a float */
                for (long i = 0; i < 3L * c->W; i++) row[i] = (float)((double)row[i] * Ef);
            next_in++;
        }
        for (long col = 0; col < c->ncols; col++) {
            float cs[3] = {0, 0, 0};
            if (c->gauss) compat_gauss(c, r, col, ycent, cs);
            else compat_box(c, r, col, ycent, cs);
            c->out[3 * col] = cs[0];
            c->out[3 * col + 1] = cs[1];
            c->out[3 * col + 2] = cs[2];
        }
        if (rgbe_write_row(&c->k.w, c->out) < 0) {
            snprintf(err, ERRLEN, "%s", c->k.w.err);
            return -1;
        }
    }
    return gf_sink_close(&c->k, err);
}

static int compat_run(const gf_options *o, compat *c, gf_source *s, FILE *out, int argc,
                      char *const argv[], char *err)
{
    rgbe_header *h = &s->rd.hdr;
    c->W = h->width;
    c->H = h->height;
    if (compat_check(o, h, c, err) < 0) return -1;
    c->wrap = view_is_360(h);  /* pfilt wraps the seam of a full cylindrical panorama */
    gf_decoder_init(&c->dec);
    c->raw = gf_alloc((size_t)c->W * 4, "an input row", err);
    if (!c->raw) return -1;
    c->E = o->expo;
    if (!o->onepass) {
        double mean;
        if (compat_pass1(s, c, &mean, err) < 0) return -1;
        c->E *= 0.5 / mean;
    }
    /* pfilt holds the exposure in single precision: its EXPOSURE= line and the
     * [0.98, 1.02] test see the float (measured: an exposure of 0.26769499708 is written
     * 2.6770e-01, the float's 0.26769500971, not the double's 2.6769e-01) */
    c->E = (double)(float)c->E;
    c->R = o->rad;
    c->gauss = c->R > 0;
    if (compat_setup(c, err) < 0) return -1;
    if (gf_sink_open(&c->k, h, out, argc, argv, c->x_c / c->y_r, c->E < 0.98 || c->E > 1.02,
                     c->E, (int)c->ncols, (int)c->nrows, err) < 0)
        return -1;
    c->out = gf_alloc(sizeof(float) * 3 * (size_t)c->ncols, "an output row", err);
    c->xcent = c->out ? gf_alloc(sizeof(int) * (size_t)c->ncols, "column centres", err) : NULL;
    if (!c->xcent) return -1;
    for (long col = 0; col < c->ncols; col++)
        c->xcent[col] = (int)((col + .5) * c->W / c->ncols);
    return compat_rows(c, s, err);
}

int gf_run_compat(const gf_options *o, gf_source *s, FILE *out, int argc,
                  char *const argv[], char err[ERRLEN])
{
    compat c;
    memset(&c, 0, sizeof c);
    int rc = compat_run(o, &c, s, out, argc, argv, err);
    free(c.tab);
    free(c.ring);
    free(c.out);
    free(c.raw);
    free(c.xcent);
    gf_sink_free(&c.k);
    return rc;
}
