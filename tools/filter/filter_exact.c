/*
 * filter_exact.c — gaussfilt's default mode: the exact separable Gaussian (or box)
 * filter, streamed (filter.h, filter_io.h).
 *
 * Each input row is filtered horizontally once (double sums, the column weights of
 * filter_taps.c) and added, with its vertical weight, to the few output rows whose
 * windows hold it (double sums); an output row is written when its window is complete.
 * -stack K filters K vertically stacked panels apart (each its own top and bottom
 * edges); -wrap makes the left and right edges neighbours. No auto-exposure: the input's
 * EXPOSURE lines are kept and -e's factor is applied as recorded (%.4e), so luminance is
 * unchanged. Memory: one input row, the output rows in progress, one weight set per
 * column phase.
 *
 * Contract: gf_run_exact returns 0, or −1 with a message in err; all it allocated is
 * freed on every path. Every input row is read before the last output row is written.
 */
#include "filter/filter_io.h"
#include "filter/filter_taps.h"

#include <stdlib.h>
#include <string.h>

#define MAX_RING_BYTES (1LL << 31)      /* output rows held for the vertical window */

typedef struct {
    int K, Hp, W, H;          /* panels, rows per panel, input size */
    long ncols, nrp;          /* output columns, output rows per panel */
    axis_taps ax, ay;
    int A;                    /* output rows in progress at most */
    size_t rowd;              /* doubles in an output row */
    float *in;                /* the decoded input row, padded by ax.pad each side */
    double *acc, *hrow, *wy;  /* rows in progress, the filtered row, their weights */
    unsigned char *raw;
    gf_decoder dec;
    gf_sink k;
    double scale;             /* -e's factor as recorded */
} exact;

static void exact_free(exact *e)
{
    axis_free(&e->ax);
    axis_free(&e->ay);
    free(e->in);
    free(e->acc);
    free(e->hrow);
    free(e->wy);
    free(e->raw);
    gf_sink_free(&e->k);
}

/* The output size: ncols × nrp per panel, checked. */
static int exact_sizes(const gf_options *o, exact *e, char *err)
{
    if (e->H % o->stack) {
        snprintf(err, ERRLEN, "-stack %ld does not divide the picture height %d", o->stack,
                 e->H);
        return -1;
    }
    e->K = (int)o->stack;
    e->Hp = e->H / e->K;
    e->ncols = gf_out_size(e->W, o->xdiv, o->xabs);
    if (o->yabs > 0) {
        if (o->yabs % e->K) {
            snprintf(err, ERRLEN, "-y %ld is not divisible by -stack %d (each panel gets "
                     "the same number of rows)", o->yabs, e->K);
            return -1;
        }
        e->nrp = o->yabs / e->K;
    } else {
        e->nrp = gf_out_size(e->Hp, o->ydiv, 0);
    }
    if (e->ncols < 1 || e->nrp < 1) {
        snprintf(err, ERRLEN, "%d x %d %s gives %ld x %ld output pixels: need at least 1",
                 e->W, e->Hp, e->K > 1 ? "(per panel)" : "(input)", e->ncols, e->nrp);
        return -1;
    }
    if (e->ncols > RGBE_MAX_DIM || e->nrp * e->K > RGBE_MAX_DIM) {
        snprintf(err, ERRLEN, "output %ld x %ld is larger than %d on a side", e->ncols,
                 e->nrp * e->K, RGBE_MAX_DIM);
        return -1;
    }
    return 0;
}

/* The weights, the number of live output rows (windows start and end in order, so the
 * live rows are consecutive: A slots) and the buffers. */
static int exact_setup(const gf_options *o, exact *e, char *err)
{
    if (axis_build(&e->ax, e->W, (int)e->ncols, o->rad, o->wrap, 1, err) < 0) return -1;
    if (axis_build(&e->ay, e->Hp, (int)e->nrp, o->rad, 0, 0, err) < 0) return -1;
    e->A = 1;
    for (int ly = 0, lo = 0; ly < e->Hp; ly++) {
        while (lo < e->nrp && e->ay.start[lo] + e->ay.count[lo] <= ly) lo++;
        int n = 0;
        for (int r = lo; r < e->nrp && e->ay.start[r] <= ly; r++) n++;
        if (n > e->A) e->A = n;
    }
    e->rowd = 3 * (size_t)e->ncols;
    if ((double)(e->A + 1) * e->rowd * sizeof(double) > (double)MAX_RING_BYTES) {
        snprintf(err, ERRLEN, "the vertical window of %d output rows of %ld pixels needs "
                 "more than %lld bytes", e->A, e->ncols, MAX_RING_BYTES);
        return -1;
    }
    int Wp = e->W + 2 * e->ax.pad;
    if (!(e->in = gf_alloc(sizeof(float) * 3 * (size_t)Wp, "an input row", err)) ||
        !(e->acc = gf_alloc(sizeof(double) * e->rowd * (size_t)e->A,
                            "the output rows in progress", err)) ||
        !(e->hrow = gf_alloc(sizeof(double) * e->rowd, "a filtered row", err)) ||
        !(e->wy = gf_alloc(sizeof(double) * (size_t)e->A * (size_t)e->ay.ntaps,
                           "vertical weights", err)) ||
        !(e->raw = gf_alloc((size_t)e->W * 4, "an input row", err)))
        return -1;
    gf_decoder_init(&e->dec);
    return 0;
}

/* Decodes the row in e->raw, pads it periodically (only -wrap) and filters it
 * horizontally into e->hrow. */
static void exact_hfilter(exact *e)
{
    const axis_taps *ax = &e->ax;
    int W = e->W;
    float *row = e->in + 3 * (size_t)ax->pad;
    gf_decode_row(&e->dec, e->raw, row, W);
    for (int x = 1; x <= ax->pad; x++) {
        memcpy(row - 3 * x, row + 3 * (((-x) % W + W) % W), 3 * sizeof(float));
        memcpy(row + 3 * (W - 1 + x), row + 3 * ((W - 1 + x) % W), 3 * sizeof(float));
    }
    for (int c = 0; c < e->ncols; c++) {
        const float *q = e->in + 3 * (size_t)ax->start[c];
        const double *w = ax->w + (size_t)ax->set[c] * ax->ntaps;
        double r = 0, g = 0, b = 0;
        for (int t = 0; t < ax->count[c]; t++) {
            r += w[t] * q[3 * t];
            g += w[t] * q[3 * t + 1];
            b += w[t] * q[3 * t + 2];
        }
        e->hrow[3 * c] = r;
        e->hrow[3 * c + 1] = g;
        e->hrow[3 * c + 2] = b;
    }
}

/* Adds the filtered row (local row ly) to the output rows [first, end) that hold it. */
static void exact_vadd(exact *e, int ly, int first, int end)
{
    const axis_taps *ay = &e->ay;
    for (int r = first; r < end; r++) {
        int t = ly - ay->start[r];
        if (t >= ay->count[r]) continue;
        double wt = e->wy[(size_t)(r % e->A) * ay->ntaps + (size_t)t];
        double *dst = e->acc + e->rowd * (size_t)(r % e->A);
        for (size_t i = 0; i < e->rowd; i++) dst[i] += wt * e->hrow[i];
    }
}

/* Writes the output row in progress r. */
static int exact_emit(exact *e, int r, char *err)
{
    const double *src = e->acc + e->rowd * (size_t)(r % e->A);
    for (int c = 0; c < e->ncols; c++)
        rgbe_from_float(src[3 * c] * e->scale, src[3 * c + 1] * e->scale,
                        src[3 * c + 2] * e->scale, e->k.raw + 4 * c);
    if (rgbe_write_row_raw(&e->k.w, e->k.raw) < 0) {
        snprintf(err, ERRLEN, "%s", e->k.w.err);
        return -1;
    }
    return 0;
}

/* Panel p: its rows in, its output rows out; *gy counts the input rows read. */
static int exact_panel(exact *e, gf_source *s, int p, int *gy, char *err)
{
    const axis_taps *ay = &e->ay;
    int next_start = 0, next_emit = 0;  /* local output rows */
    for (int ly = 0; ly < e->Hp && next_emit < e->nrp; ly++, (*gy)++) {
        if (gf_source_read_raw(s, e->raw, err) < 0) return -1;
        while (next_start < e->nrp && ay->start[next_start] <= ly) {
            memset(e->acc + e->rowd * (size_t)(next_start % e->A), 0,
                   sizeof(double) * e->rowd);
            axis_weights(ay, next_start, 1, e->wy + (size_t)(next_start % e->A) * ay->ntaps);
            next_start++;
        }
        if (next_start > next_emit) {  /* someone needs this row */
            exact_hfilter(e);
            exact_vadd(e, ly, next_emit, next_start);
        }
        while (next_emit < next_start && ay->start[next_emit] + ay->count[next_emit] <= ly + 1) {
            if (p == e->K - 1 && next_emit == e->nrp - 1)  /* all input read before the last row */
                for (int y = *gy + 1; y < e->H; y++)
                    if (gf_source_read_raw(s, e->raw, err) < 0) return -1;
            if (exact_emit(e, next_emit, err) < 0) return -1;
            next_emit++;
        }
    }
    for (; *gy < (p + 1) * e->Hp && p < e->K - 1; (*gy)++)  /* rows below the last window */
        if (gf_source_read_raw(s, e->raw, err) < 0) return -1;
    return 0;
}

static int exact_run(const gf_options *o, exact *e, gf_source *s, FILE *out, int argc,
                     char *const argv[], char *err)
{
    e->W = s->rd.hdr.width;
    e->H = s->rd.hdr.height;
    if (exact_sizes(o, e, err) < 0 || exact_setup(o, e, err) < 0) return -1;
    e->scale = 1.0;
    if (o->exp_given && o->expo != 1.0) {
        /* the recorded value is what readers multiply: scale by exactly that */
        char buf[64];
        snprintf(buf, sizeof buf, "%.4e", o->expo);
        e->scale = strtod(buf, NULL);
    }
    double aspect = ((double)e->ncols / e->W) / ((double)e->nrp / e->Hp);
    if (gf_sink_open(&e->k, &s->rd.hdr, out, argc, argv, aspect, e->scale != 1.0, e->scale,
                     (int)e->ncols, (int)(e->nrp * e->K), err) < 0)
        return -1;
    int gy = 0;  /* global input rows read */
    for (int p = 0; p < e->K; p++)
        if (exact_panel(e, s, p, &gy, err) < 0) return -1;
    return gf_sink_close(&e->k, err);
}

int gf_run_exact(const gf_options *o, gf_source *s, FILE *out, int argc, char *const argv[],
                 char err[ERRLEN])
{
    exact e;
    memset(&e, 0, sizeof e);
    int rc = exact_run(o, &e, s, out, argc, argv, err);
    exact_free(&e);
    return rc;
}
