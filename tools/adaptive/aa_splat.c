/*
 * aa_splat.c — stage F's reconstruction (aa.h): gaussfilt's default Gaussian (the weights
 * of filter_taps.h, D's grid → the output size, per panel, the seam periodic with wrap)
 * over the samples present.
 *
 * Each output row takes the input rows of its vertical window; each of those is filtered
 * horizontally as gaussfilt does (a missing subpixel weighs 0 and its weight is counted
 * apart), then the rows are summed with their vertical weights, in gaussfilt's order. A
 * window with every subpixel present is gaussfilt's sum exactly; otherwise the sum is
 * divided by the weight of the samples present. Memory: the store, one padded input row
 * and one output row.
 */
#include "adaptive/aa.h"

#include "filter/filter_io.h"
#include "filter/filter_taps.h"

#include <stdlib.h>
#include <string.h>

typedef struct {
    axis_taps ax, ay;
    float *in;                /* one input row, padded by ax.pad each side */
    unsigned char *pin;       /* its presence, padded alike */
    double *num, *den;        /* an output row: 3 sums, and the weight present */
    unsigned char *full;      /* every tap of the window present */
    double *wy;
    gf_decoder dec;
} splat;

static void splat_free(splat *sp)
{
    axis_free(&sp->ax);
    axis_free(&sp->ay);
    free(sp->in);
    free(sp->pin);
    free(sp->num);
    free(sp->den);
    free(sp->full);
    free(sp->wy);
}

/* Input row Y of D's grid, decoded, with its presence, padded periodically. */
static void load_row(const aa_store *s, splat *sp, long Y)
{
    const aa_grid *g = &s->g;
    int f = g->f, pad = sp->ax.pad;
    long fw = s->fw;
    float *row = sp->in + 3 * (size_t)pad;
    unsigned char *pr = sp->pin + pad;
    gf_decode_row(&sp->dec, s->rgbe + 4 * (size_t)Y * (size_t)fw, row, (int)fw);
    const uint16_t *mask = s->present + (size_t)(Y / f) * (size_t)g->W;
    int bit = (int)(Y % f) * f;
    for (long C = 0; C < fw; C++) pr[C] = mask[C / f] >> (bit + C % f) & 1;
    for (int x = 1; x <= pad; x++) {
        long a = ((-x) % fw + fw) % fw, b = (fw - 1 + x) % fw;
        memcpy(row - 3 * x, row + 3 * a, 3 * sizeof(float));
        memcpy(row + 3 * (fw - 1 + x), row + 3 * b, 3 * sizeof(float));
        pr[-x] = pr[a];
        pr[fw - 1 + x] = pr[b];
    }
}

/* Adds input row (loaded) with vertical weight wt to the output row's sums. */
static void add_row(const aa_store *s, splat *sp, double wt, int first)
{
    const axis_taps *ax = &sp->ax;
    for (long c = 0; c < s->g.W; c++) {
        const float *q = sp->in + 3 * (size_t)ax->start[c];
        const unsigned char *pq = sp->pin + ax->start[c];
        const double *w = ax->w + (size_t)ax->set[c] * ax->ntaps;
        double r = 0, g = 0, b = 0, wp = 0;
        int all = 1;
        for (int t = 0; t < ax->count[c]; t++) {
            r += w[t] * q[3 * t];
            g += w[t] * q[3 * t + 1];
            b += w[t] * q[3 * t + 2];
            if (pq[t]) wp += w[t];
            else all = 0;
        }
        double *dst = sp->num + 3 * c;
        if (first) {
            dst[0] = dst[1] = dst[2] = 0;
            sp->den[c] = 0;
            sp->full[c] = 1;
        }
        dst[0] += wt * r;
        dst[1] += wt * g;
        dst[2] += wt * b;
        sp->den[c] += wt * wp;
        sp->full[c] &= (unsigned char)all;
    }
}

static int splat_run(const aa_store *s, splat *sp, double radius, rgbe_writer *wr,
                     unsigned char *raw, char *err)
{
    const aa_grid *g = &s->g;
    long hp = g->H / g->K, fhp = hp * g->f;
    if (axis_build(&sp->ax, (int)s->fw, (int)g->W, radius, g->wrap, 1, err) < 0 ||
        axis_build(&sp->ay, (int)fhp, (int)hp, radius, 0, 0, err) < 0)
        return -1;
    size_t wp = (size_t)s->fw + 2 * (size_t)sp->ax.pad;
    if (!(sp->in = gf_alloc(3 * sizeof(float) * wp, "an input row", err)) ||
        !(sp->pin = gf_alloc(wp, "an input row", err)) ||
        !(sp->num = gf_alloc(3 * sizeof(double) * (size_t)g->W, "an output row", err)) ||
        !(sp->den = gf_alloc(sizeof(double) * (size_t)g->W, "an output row", err)) ||
        !(sp->full = gf_alloc((size_t)g->W, "an output row", err)) ||
        !(sp->wy = gf_alloc(sizeof(double) * (size_t)sp->ay.ntaps, "vertical weights", err)))
        return -1;
    gf_decoder_init(&sp->dec);
    for (long r = 0; r < g->H; r++) {
        long panel = r / hp, lr = r % hp, lo, hi;
        axis_range(&sp->ay, (int)lr, 1, &lo, &hi);
        axis_weights(&sp->ay, (int)lr, 1, sp->wy);
        for (long y = lo; y <= hi; y++) {
            load_row(s, sp, panel * fhp + y);
            add_row(s, sp, sp->wy[y - lo], y == lo);
        }
        for (long c = 0; c < g->W; c++) {
            double *v = sp->num + 3 * c, d = sp->den[c];
            if (!sp->full[c]) {
                if (!(d > 0)) {
                    snprintf(err, ERRLEN, "output pixel %ld %ld: no sample in its window "
                             "(radius %g)", r, c, radius);
                    return -1;
                }
                v[0] /= d;
                v[1] /= d;
                v[2] /= d;
            }
            rgbe_from_float(v[0], v[1], v[2], raw + 4 * c);
        }
        if (rgbe_write_row_raw(wr, raw) < 0) {
            snprintf(err, ERRLEN, "%s", wr->err);
            return -1;
        }
    }
    return 0;
}

int aa_splat(const aa_store *s, double radius, FILE *out, int argc, char *const argv[],
             char err[ERRLEN])
{
    if (!(radius > 0)) {
        snprintf(err, ERRLEN, "-r %g: the Gaussian's radius must be > 0", radius);
        return -1;
    }
    splat sp;
    memset(&sp, 0, sizeof sp);
    rgbe_header h;
    memset(&h, 0, sizeof h);
    h.exposure = h.pixaspect = 1;
    rgbe_writer wr;
    memset(&wr, 0, sizeof wr);
    unsigned char *raw = gf_alloc(4 * (size_t)s->g.W, "an output row", err);
    int rc = raw ? 0 : -1;
    if (rc == 0 && rgbe_header_add_args(&h, argc, argv) < 0) {
        snprintf(err, ERRLEN, "out of memory for the header");
        rc = -1;
    }
    if (rc == 0 && rgbe_writer_open(&wr, out, &h, (int)s->g.W, (int)s->g.H) < 0) {
        snprintf(err, ERRLEN, "%s", wr.err);
        rc = -1;
    }
    if (rc == 0) rc = splat_run(s, &sp, radius, &wr, raw, err);
    if (rc == 0 && rgbe_writer_close(&wr) < 0) {
        snprintf(err, ERRLEN, "%s", wr.err);
        rc = -1;
    }
    if (rc < 0) free(wr.buf);
    splat_free(&sp);
    rgbe_header_free(&h);
    free(raw);
    return rc;
}
