/* gaussfilt — Gaussian (or box) resampling of a Radiance picture, streaming.
 *
 *   gaussfilt [-x /N|W] [-y /N|H] [-r R] [-e EXP] [-1] [-wrap] [-stack K]
 *             [-compat] [in.hdr] > out.hdr
 *
 * Options use pfilt's spelling (RADIANCE_SPEC.md §B): -x /N divides the width by the
 * real N (output (int)(W/N + .5) columns), -x W asks for W columns; -y likewise. -r R
 * is the Gaussian radius in output pixels (without -r: a box filter). -e EXP scales the
 * pixels by EXP (or by 2^EXP when written +EXP / -EXP, f-stops, as pfilt reads it) and
 * records EXPOSURE=EXP so that luminance is unchanged.
 *
 * Default mode (photometric, separable, streaming):
 *   - kernel exp(−ρ²/R²), ρ the distance between the output pixel's centre and the input
 *     pixel's centre, in output pixels when reducing (in input pixels on an axis that is
 *     enlarged), evaluated exactly at the true offsets (no table, no quantisation);
 *   - separable: each input row is filtered horizontally once (sums in double) and added,
 *     with its vertical weight, to the few output rows whose windows hold it (sums in
 *     double); an output row is written when its window is complete;
 *   - window: |ρ| ≤ 4R on each axis (and never less than the input pixels within one
 *     input pixel of the centre). The weight left out of a 1-D window is at most
 *     erfc(4) = 1.54e-8 of the whole (3.1e-8 for the 2-D product), far below the
 *     1/256 resolution of an RGBE mantissa;
 *   - weights are normalised to sum to 1 over the input pixels that exist (edges are
 *     renormalised; near an edge the window is simply cut);
 *   - no auto-exposure: input pixels are not rescaled, the input's EXPOSURE lines are
 *     kept, so luminance in = luminance out;
 *   - -wrap: the left and right edges are neighbours (the 360° seam is periodic);
 *   - -stack K: the picture is K panels stacked vertically (2 = over-under stereo); each
 *     panel is filtered on its own (its own top and bottom edges, renormalised), no
 *     output pixel of one panel takes anything from another; -y applies per panel.
 *   - box (no -r): each output pixel is the area-weighted mean of the input pixels it
 *     covers (for integer N exactly the mean of the N×N block).
 *
 * -compat: pfilt's arithmetic and header rules exactly (RADIANCE_SPEC.md §B): two-pass
 * auto-exposure (E = 0.5 / mean brightness of the pixels with 0 < bright < 100 × input
 * EXPOSURE) unless -1, pixels scaled by E, the 0.05-quantised float kernel on pfilt's
 * asymmetric square window, float accumulation, EXPOSURE= omitted within [0.98, 1.02],
 * PIXASPECT= outside [0.995, 1.005], and pfilt's own seam wrap when the header's VIEW= is
 * cylindrical (-vtc) and at least 360° wide (-vh). A second pass over a pipe reads a
 * spooled copy of the picture's RGBE rows in a temporary file (tmpfile()), never memory.
 * Refused with -compat (not reproduced): -wrap, -stack, XYZE input, a Gaussian that
 * enlarges, and kernels narrower than COMPAT_MIN_RAD input pixels (see below).
 * Single-threaded: a reader thread measured no gain on a 2-core host, so there is no -t.
 *
 * Memory: one input row, the output rows in progress (about 2·4R + 2 of them) and one
 * weight set per column phase, never the whole picture.
 * Errors: `gaussfilt: message` on stderr, exit 1. Everything that can be checked before
 * the output header (options, sizes, radius, a two-pass read of the whole input) is; a
 * truncated or corrupt input found later ends the run with exit 1 before the last output
 * row is written (every input row is read before it), so the output never looks complete.
 */
#include "cli.h"
#include "rgbe.h"

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>

#define PROG "gaussfilt"
#define WINDOW_RADII 4.0                /* 1-D window: |ρ| ≤ 4R, omitted ≤ erfc(4) */
#define MAX_TAP_ENTRIES (64L << 20)      /* per-axis weight table (doubles) */
/* -compat refuses R/x_c or R/y_r below this (R in input pixels): there pfilt's outputs
 * were seen to equal single far input pixels whose weight by its formula is ~1e-39, as
 * if it read weights from outside its kernel table; every case at or above it matched. */
#define COMPAT_MIN_RAD 0.25
#define MAX_RING_BYTES  (1LL << 31)      /* rows held for the vertical window */

/* ------------------------------------------------------------------ options */

typedef struct {
    double xdiv, ydiv;    /* -x /N: N (0 when an absolute size is given) */
    long   xabs, yabs;    /* -x W: W (0 when a divisor is given or nothing) */
    double rad;           /* Gaussian radius; 0 = box */
    double expo;          /* product of -e factors */
    int    exp_given;
    int    onepass;       /* -1 */
    int    compat;
    int    wrap;
    long   stack;
    const char *input;    /* NULL: stdin */
} options;

static const char usage[] =
    "usage: gaussfilt [-x /N|W] [-y /N|H] [-r R] [-e EXP] [-1] [-wrap] [-stack K]\n"
    "                 [-compat] [in.hdr] > out.hdr\n"
    "  -x /N | W   output width: input width / N (N real, rounded), or W pixels\n"
    "  -y /N | H   output height likewise (per panel with -stack; H must be divisible by K)\n"
    "  -r R        Gaussian exp(-rho^2/R^2), rho in output pixels (input pixels on an axis\n"
    "              that is enlarged); without -r a box filter (area-weighted mean)\n"
    "  -e EXP      scale pixels by EXP (+S / -S: by 2^S) and record EXPOSURE\n"
    "  -1          one pass: no auto-exposure (the default mode never has any)\n"
    "  -wrap       left and right edges are neighbours (360-degree seam)\n"
    "  -stack K    K panels stacked vertically (2 = over-under), filtered apart\n"
    "  -compat     pfilt's arithmetic and header exactly: two-pass exposure unless -1,\n"
    "              0.05-quantised kernel, asymmetric window, float sums (no -wrap/-stack;\n"
    "              the seam wraps, as in pfilt, for a VIEW= -vtc ... -vh 360 header;\n"
    "              -r must reach >= 0.25 input pixels; Gaussian only when reducing)\n"
    "default mode: exact separable kernel, window |rho| <= 4R on each axis (omitted weight\n"
    "  <= erfc(4) = 1.5e-8 per axis), double sums, edges renormalised, photometric\n"
    "  (no auto-exposure, EXPOSURE kept), rows streamed.\n";

static int parse_size(const char *opt, const char *s, double *div, long *abs_, char *err)
{
    if (!s) {
        snprintf(err, RGBE_ERRLEN, "%s: missing value (expected /N or a pixel count)", opt);
        return -1;
    }
    if (s[0] == '/') {
        double v;
        if (cli_parse_double(opt, s + 1, &v, err) < 0) return -1;
        if (!(v > 0)) {
            snprintf(err, RGBE_ERRLEN, "%s: the divisor in '%s' must be > 0", opt, s);
            return -1;
        }
        *div = v;
        *abs_ = 0;
        return 0;
    }
    if (cli_parse_int(opt, s, 1, RGBE_MAX_DIM, abs_, err) < 0) return -1;
    *div = 0;
    return 0;
}

/* Returns 0, 1 for -h, or −1 with a message. */
static int parse_options(int argc, char **argv, options *o, char *err)
{
    memset(o, 0, sizeof *o);
    o->expo = 1.0;
    o->stack = 1;
    o->xdiv = o->ydiv = 1.0;
    int i;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (a[0] != '-' || !a[1]) break;
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) return 1;
        if (!strcmp(a, "-x")) {
            if (parse_size("-x", v, &o->xdiv, &o->xabs, err) < 0) return -1;
            i++;
        } else if (!strcmp(a, "-y")) {
            if (parse_size("-y", v, &o->ydiv, &o->yabs, err) < 0) return -1;
            i++;
        } else if (!strcmp(a, "-r")) {
            if (cli_parse_double("-r", v, &o->rad, err) < 0) return -1;
            if (!(o->rad > 0)) {
                snprintf(err, RGBE_ERRLEN, "-r: the radius must be > 0, got '%s'", v);
                return -1;
            }
            if (o->rad > 1e6) {
                snprintf(err, RGBE_ERRLEN, "-r: radius '%s' is absurdly large (max 1e6)", v);
                return -1;
            }
            i++;
        } else if (!strcmp(a, "-e")) {
            double e;
            if (cli_parse_double("-e", v, &e, err) < 0) return -1;
            if (v[0] == '+' || v[0] == '-') e = pow(2.0, e);  /* f-stops, as pfilt */
            if (!(e > 0) || !isfinite(e) || e < 1e-30 || e > 1e30) {
                snprintf(err, RGBE_ERRLEN, "-e: exposure '%s' must give a factor in "
                                           "(1e-30, 1e30)", v);
                return -1;
            }
            o->expo *= e;
            o->exp_given = 1;
            i++;
        } else if (!strcmp(a, "-1")) {
            o->onepass = 1;
        } else if (!strcmp(a, "-2")) {
            o->onepass = 0;
        } else if (!strcmp(a, "-compat")) {
            o->compat = 1;
        } else if (!strcmp(a, "-wrap")) {
            o->wrap = 1;
        } else if (!strcmp(a, "-stack")) {
            if (cli_parse_int("-stack", v, 1, RGBE_MAX_DIM, &o->stack, err) < 0) return -1;
            i++;
        } else {
            snprintf(err, RGBE_ERRLEN, "unknown option '%s' (gaussfilt -h lists them)", a);
            return -1;
        }
    }
    if (argc - i > 1) {
        snprintf(err, RGBE_ERRLEN, "more than one input file ('%s', '%s')", argv[i],
                 argv[i + 1]);
        return -1;
    }
    o->input = i < argc ? argv[i] : NULL;
    if (o->compat && (o->wrap || o->stack != 1)) {
        snprintf(err, RGBE_ERRLEN, "-compat reproduces pfilt, which has no %s",
                 o->wrap ? "-wrap" : "-stack");
        return -1;
    }
    return 0;
}

/* ------------------------------------------------------------------ errors */

static void die(const char *msg)
{
    fprintf(stderr, PROG ": %s\n", msg);
    exit(1);
}

static void *xmalloc(size_t n, const char *what)
{
    void *p = malloc(n ? n : 1);
    if (!p) {
        char msg[RGBE_ERRLEN];
        snprintf(msg, sizeof msg, "out of memory for %s (%zu bytes)", what, n);
        die(msg);
    }
    return p;
}

/* ------------------------------------------------------------------ geometry */

/* Output size along one axis: (int)(n/N + .5) as pfilt, or the absolute size. */
static long out_size(long n_in, double div, long abs_)
{
    if (abs_ > 0) return abs_;
    double v = (double)n_in / div + 0.5;
    if (!(v < (double)RGBE_MAX_DIM + 1)) return (long)RGBE_MAX_DIM + 1;
    return (long)v;
}

/* --------------------------------------------------------- default: 1-D taps */

/* The weights of one axis: output i takes input start[i] … start[i]+count[i]−1 (in the
 * padded coordinates of that axis: index p stands for input p − pad, wrapped when the
 * axis is periodic) with weights that sum to 1. The horizontal axis keeps them in a
 * table, used for every row: w + set[i]·ntaps. Outputs whose windows differ only by a
 * whole number of periods (n_out/gcd(n_in, n_out) outputs, n_in/gcd inputs) share one
 * set, unless an edge cuts the window; for 17280 -> 5760 that is one set instead of 5760.
 * The vertical axis keeps none: axis_weights computes a row's weights when it starts. */
typedef struct {
    int     n_in, n_out, ntaps, pad, wrap;
    double  rad;
    int    *start, *count, *set;
    double *w;
} axis_taps;

static void axis_free(axis_taps *a)
{
    free(a->start);
    free(a->count);
    free(a->set);
    free(a->w);
}

/* Input index range [lo, hi] of output i (clipped to the input if clip is set). */
static void axis_range(const axis_taps *a, int i, int clip, long *lo, long *hi)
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

/* The normalised weights of output i over axis_range(a, i, clip). */
static void axis_weights(const axis_taps *a, int i, int clip, double *w)
{
    int n_in = a->n_in, n_out = a->n_out;
    long lo, hi;
    axis_range(a, i, clip, &lo, &hi);
    int n = (int)(hi - lo + 1);
    double scale = (double)n_out / n_in, sum = 0;
    if (a->rad > 0) {
        /* exp(−ρ²/R²), ρ in kernel units (output pixels, or input pixels on an enlarged
         * axis) between the centres; relative to the nearest tap, so never all zero */
        double unit = scale > 1 ? scale : 1.0, rmin = INFINITY;
        for (int k = 0; k < n; k++) {
            double d = (scale * (lo + k + 0.5) - (i + 0.5)) / (unit * a->rad);
            if (d * d < rmin) rmin = d * d;
        }
        for (int k = 0; k < n; k++) {
            double d = (scale * (lo + k + 0.5) - (i + 0.5)) / (unit * a->rad);
            w[k] = exp(-(d * d - rmin));
            sum += w[k];
        }
    } else {  /* box: the length of [x, x+1) inside the output pixel's [x0, x1) */
        double x0 = (double)i * n_in / n_out, x1 = (double)(i + 1) * n_in / n_out;
        for (int k = 0; k < n; k++) {
            double l = lo + k > x0 ? lo + k : x0, r = lo + k + 1 < x1 ? lo + k + 1 : x1;
            w[k] = r > l ? r - l : 0;
            sum += w[k];
        }
        if (!(sum > 0)) {  /* degenerate rounding: take the nearest pixel */
            for (int k = 0; k < n; k++) w[k] = 0;
            w[0] = sum = 1;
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

static int axis_build(axis_taps *a, int n_in, int n_out, double rad, int wrap, int table,
                      char *err)
{
    memset(a, 0, sizeof *a);
    a->n_in = n_in;
    a->n_out = n_out;
    a->rad = rad;
    a->wrap = rad > 0 && wrap;  /* a box never reaches past the edges */
    int clip = !a->wrap;
    long g = gcd(n_in, n_out), P = n_out / g, Q = n_in / g;
    a->start = xmalloc(sizeof(int) * (size_t)n_out, "filter taps");
    a->count = xmalloc(sizeof(int) * (size_t)n_out, "filter taps");
    long maxn = 1, minlo = 0, maxhi = n_in - 1, nsets = P;
    int *set = table ? xmalloc(sizeof(int) * (size_t)n_out, "filter taps") : NULL;
    for (long i = 0; i < n_out; i++) {
        long lo, hi, m = i % P;
        if (!table) {  /* the window axis_weights will compute the weights for */
            axis_range(a, (int)i, clip, &lo, &hi);
        } else {
            axis_range(a, (int)m, 0, &lo, &hi);  /* the phase's window, moved by periods */
            lo += (i / P) * Q;
            hi += (i / P) * Q;
            if (clip && (lo < 0 || hi > n_in - 1)) {  /* cut by an edge: a set of its own */
                axis_range(a, (int)i, 1, &lo, &hi);
                set[i] = (int)nsets++;
            } else {
                set[i] = (int)m;  /* phase m's weights are computed below */
            }
        }
        if (hi - lo + 1 > maxn) maxn = hi - lo + 1;
        if (lo < minlo) minlo = lo;
        if (hi > maxhi) maxhi = hi;
        a->start[i] = (int)lo;  /* pad added below */
        a->count[i] = (int)(hi - lo + 1);
    }
    if ((double)maxn * (table ? nsets : 1) > (double)MAX_TAP_ENTRIES ||
        -minlo > RGBE_MAX_DIM || maxhi - (n_in - 1) > RGBE_MAX_DIM) {
        snprintf(err, RGBE_ERRLEN, "radius %g needs %ld taps per output pixel for %d -> %d "
                 "pixels: too large a window", rad, maxn, n_in, n_out);
        free(set);
        return -1;
    }
    a->ntaps = (int)maxn;
    long padr = maxhi - (n_in - 1);
    a->pad = (int)(-minlo > padr ? -minlo : padr);
    for (long i = 0; i < n_out; i++) a->start[i] += a->pad;
    if (table) {
        a->set = set;
        a->w = xmalloc(sizeof(double) * (size_t)nsets * (size_t)maxn, "filter weights");
        for (long k = 0; k < nsets * maxn; k++) a->w[k] = 0;
        /* each set once; a phase only if some uncut column uses it (its window is that
         * column's, moved by whole periods, so it fits in maxn) */
        unsigned char *done = xmalloc((size_t)P, "filter taps");
        memset(done, 0, (size_t)P);
        for (long i = 0; i < n_out; i++) {
            if (set[i] >= P) {
                axis_weights(a, (int)i, 1, a->w + (size_t)set[i] * maxn);
            } else if (!done[set[i]]) {
                axis_weights(a, set[i], 0, a->w + (size_t)set[i] * maxn);
                done[set[i]] = 1;
            }
        }
        free(done);
    }
    return 0;
}

/* ------------------------------------------------------------------ input */

/* Decoding table: channel = (m + 0.5) · 2^(E − 136), as rgbe_to_float. */
typedef struct {
    float scale[256];
} decoder;

static void decoder_init(decoder *d)
{
    d->scale[0] = 0;
    for (int e = 1; e < 256; e++) d->scale[e] = (float)ldexp(1.0, e - 136);
}

static inline void decode_row(const decoder *d, const unsigned char *raw, float *rgb, int w)
{
    for (int x = 0; x < w; x++) {
        const unsigned char *p = raw + 4 * x;
        if (p[3] == 0) {
            rgb[3 * x] = rgb[3 * x + 1] = rgb[3 * x + 2] = 0;
        } else {
            /* (m + 0.5) has 9 significant bits: the product is exact in float, as the
             * double product rounded to float in rgbe_to_float */
            float f = d->scale[p[3]];
            rgb[3 * x] = ((float)p[0] + 0.5f) * f;
            rgb[3 * x + 1] = ((float)p[1] + 0.5f) * f;
            rgb[3 * x + 2] = ((float)p[2] + 0.5f) * f;
        }
    }
}

/* The picture's rows, read once or twice (the second time from the start of a regular
 * file, or from a temporary copy of the rows of a pipe). */
typedef struct {
    FILE         *fp;
    const char   *name;
    rgbe_reader   rd;
    int           opened;
    off_t         data_start;  /* −1: not seekable */
    FILE         *spool;       /* copy of the rows for a second pass over a pipe */
    rgbe_writer   spw;
    rgbe_reader   sprd;
    int           from_spool;
    unsigned char *raw;
} source;

static int source_read_raw(source *s, unsigned char *raw)
{
    rgbe_reader *r = s->from_spool ? &s->sprd : &s->rd;
    if (rgbe_read_row_raw(r, raw) < 0) {
        if (s->from_spool) {  /* the spool's own messages name "<spool>" */
            const char *m = s->sprd.err;
            if (!strncmp(m, "<spool>: ", 9)) m += 9;
            snprintf(s->rd.err, RGBE_ERRLEN, "%.120s: second pass over the spooled rows: "
                     "%.340s", s->name, m);
        }
        return -1;
    }
    return 0;
}

/* ------------------------------------------------------------------ output */

typedef struct {
    rgbe_writer    w;
    unsigned char *raw;
} sink;

static void write_header(sink *k, rgbe_header *h, int argc, char **argv, double aspect,
                         int put_exposure, double exposure, int width, int height)
{
    char line[128];
    if (rgbe_header_add_args(h, argc, argv) < 0) die("out of memory for the header");
    if (aspect < 0.995 || aspect > 1.005) {
        snprintf(line, sizeof line, "PIXASPECT=%f", aspect);
        if (rgbe_header_add(h, line) < 0) die("out of memory for the header");
    }
    if (put_exposure) {
        snprintf(line, sizeof line, "EXPOSURE=%.4e", exposure);
        if (rgbe_header_add(h, line) < 0) die("out of memory for the header");
    }
    if (rgbe_writer_open(&k->w, stdout, h, width, height) < 0) die(k->w.err);
    k->raw = xmalloc((size_t)width * 4, "an output row");
}

/* ------------------------------------------------------------- default mode */

static void run_default(const options *o, source *s, int argc, char **argv)
{
    rgbe_header *h = &s->rd.hdr;
    int W = h->width, H = h->height;
    char err[RGBE_ERRLEN];
    if (H % o->stack) {
        snprintf(err, sizeof err, "-stack %ld does not divide the picture height %d", o->stack,
                 H);
        die(err);
    }
    int K = (int)o->stack, Hp = H / K;
    long ncols = out_size(W, o->xdiv, o->xabs);
    long nrp;
    if (o->yabs > 0) {
        if (o->yabs % K) {
            snprintf(err, sizeof err, "-y %ld is not divisible by -stack %d (each panel gets "
                     "the same number of rows)", o->yabs, K);
            die(err);
        }
        nrp = o->yabs / K;
    } else {
        nrp = out_size(Hp, o->ydiv, 0);
    }
    if (ncols < 1 || nrp < 1) {
        snprintf(err, sizeof err, "%d x %d %s gives %ld x %ld output pixels: need at least 1",
                 W, Hp, K > 1 ? "(per panel)" : "(input)", ncols, nrp);
        die(err);
    }
    if (ncols > RGBE_MAX_DIM || nrp * K > RGBE_MAX_DIM) {
        snprintf(err, sizeof err, "output %ld x %ld is larger than %d on a side", ncols,
                 nrp * K, RGBE_MAX_DIM);
        die(err);
    }
    axis_taps ax, ay;
    if (axis_build(&ax, W, (int)ncols, o->rad, o->wrap, 1, err) < 0) die(err);
    if (axis_build(&ay, Hp, (int)nrp, o->rad, 0, 0, err) < 0) die(err);
    /* The vertical pass pushes: each filtered input row is added, with its weight, to
     * the output rows whose windows hold it; a row goes out when its window is complete.
     * Windows start and end in order, so the live rows are consecutive: A slots. */
    int A = 1;
    for (int ly = 0, lo = 0; ly < Hp; ly++) {
        while (lo < nrp && ay.start[lo] + ay.count[lo] <= ly) lo++;
        int n = 0;
        for (int r = lo; r < nrp && ay.start[r] <= ly; r++) n++;
        if (n > A) A = n;
    }
    size_t rowd = 3 * (size_t)ncols;
    if ((double)(A + 1) * rowd * sizeof(double) > (double)MAX_RING_BYTES) {
        snprintf(err, sizeof err, "the vertical window of %d output rows of %ld pixels needs "
                 "more than %lld bytes", A, ncols, MAX_RING_BYTES);
        die(err);
    }
    int Wp = W + 2 * ax.pad;
    float *in = xmalloc(sizeof(float) * 3 * (size_t)Wp, "an input row");
    double *acc = xmalloc(sizeof(double) * rowd * (size_t)A, "the output rows in progress");
    double *hrow = xmalloc(sizeof(double) * rowd, "a filtered row");
    double *wy = xmalloc(sizeof(double) * (size_t)A * (size_t)ay.ntaps, "vertical weights");
    unsigned char *raw = xmalloc((size_t)W * 4, "an input row");
    decoder dec;
    decoder_init(&dec);

    sink k;
    double scale = 1.0;
    if (o->exp_given && o->expo != 1.0) {
        /* the recorded value is what readers multiply: scale by exactly that */
        char buf[64];
        snprintf(buf, sizeof buf, "%.4e", o->expo);
        scale = strtod(buf, NULL);
    }
    double aspect = ((double)ncols / W) / ((double)nrp / Hp);
    write_header(&k, h, argc, argv, aspect, scale != 1.0, scale, (int)ncols, (int)(nrp * K));

    int gy = 0;  /* global input rows read */
    for (int p = 0; p < K; p++) {
        int next_start = 0, next_emit = 0;  /* local output rows */
        for (int ly = 0; ly < Hp && next_emit < nrp; ly++, gy++) {
            if (source_read_raw(s, raw) < 0) die(s->rd.err);
            while (next_start < nrp && ay.start[next_start] <= ly) {
                memset(acc + rowd * (size_t)(next_start % A), 0, sizeof(double) * rowd);
                axis_weights(&ay, next_start, 1, wy + (size_t)(next_start % A) * ay.ntaps);
                next_start++;
            }
            if (next_start > next_emit) {  /* someone needs this row */
                float *row = in + 3 * (size_t)ax.pad;
                decode_row(&dec, raw, row, W);
                for (int x = 1; x <= ax.pad; x++) {  /* periodic copies (only -wrap) */
                    memcpy(row - 3 * x, row + 3 * (((-x) % W + W) % W), 3 * sizeof(float));
                    memcpy(row + 3 * (W - 1 + x), row + 3 * ((W - 1 + x) % W),
                           3 * sizeof(float));
                }
                for (int c = 0; c < ncols; c++) {
                    const float *q = in + 3 * (size_t)ax.start[c];
                    const double *w = ax.w + (size_t)ax.set[c] * ax.ntaps;
                    double r = 0, g = 0, b = 0;
                    for (int t = 0; t < ax.count[c]; t++) {
                        r += w[t] * q[3 * t];
                        g += w[t] * q[3 * t + 1];
                        b += w[t] * q[3 * t + 2];
                    }
                    hrow[3 * c] = r;
                    hrow[3 * c + 1] = g;
                    hrow[3 * c + 2] = b;
                }
                for (int r = next_emit; r < next_start; r++) {
                    int t = ly - ay.start[r];
                    if (t >= ay.count[r]) continue;
                    double wt = wy[(size_t)(r % A) * ay.ntaps + (size_t)t];
                    double *dst = acc + rowd * (size_t)(r % A);
                    for (size_t i = 0; i < rowd; i++) dst[i] += wt * hrow[i];
                }
            }
            while (next_emit < next_start &&
                   ay.start[next_emit] + ay.count[next_emit] <= ly + 1) {
                if (p == K - 1 && next_emit == nrp - 1)  /* all input read before the last row */
                    for (int y = gy + 1; y < H; y++)
                        if (source_read_raw(s, raw) < 0) die(s->rd.err);
                const double *src = acc + rowd * (size_t)(next_emit % A);
                for (int c = 0; c < ncols; c++)
                    rgbe_from_float(src[3 * c] * scale, src[3 * c + 1] * scale,
                                    src[3 * c + 2] * scale, k.raw + 4 * c);
                if (rgbe_write_row_raw(&k.w, k.raw) < 0) die(k.w.err);
                next_emit++;
            }
        }
        for (; gy < (p + 1) * Hp && p < K - 1; gy++)  /* rows below the panel's last window */
            if (source_read_raw(s, raw) < 0) die(s->rd.err);
    }
    if (rgbe_writer_close(&k.w) < 0) die(k.w.err);
    free(k.raw);
    free(in);
    free(hrow);
    free(wy);
    free(acc);
    free(raw);
    axis_free(&ax);
    axis_free(&ay);
}

/* -------------------------------------------------------------- compat mode */

/* pfilt's brightness of a decoded pixel (compiled luminance weights, in double). */
static inline double bright(const float *v)
{
    return RGBE_LUM_R * v[0] + RGBE_LUM_G * v[1] + RGBE_LUM_B * v[2];
}

/* Pass 1: the mean brightness of the pixels with 0 < bright < hot; the rows are
 * spooled to a temporary file when the input cannot be rewound. */
static double compat_pass1(source *s)
{
    rgbe_header *h = &s->rd.hdr;
    int W = h->width, H = h->height;
    double hot = 100.0 * h->exposure;
    unsigned char *raw = xmalloc((size_t)W * 4, "an input row");
    float *rgb = xmalloc(sizeof(float) * 3 * (size_t)W, "an input row");
    decoder dec;
    decoder_init(&dec);
    if (s->data_start < 0) {
        s->spool = tmpfile();
        if (!s->spool) {
            char msg[RGBE_ERRLEN];
            snprintf(msg, sizeof msg, "%s: cannot create a temporary file to spool the "
                     "input for the second pass (%s); give a file or use -1", s->name,
                     strerror(errno));
            die(msg);
        }
        if (rgbe_writer_open(&s->spw, s->spool, NULL, W, H) < 0) die(s->spw.err);
    }
    double sum = 0;
    long long n = 0;
    for (int y = 0; y < H; y++) {
        if (source_read_raw(s, raw) < 0) die(s->rd.err);
        if (s->spool && rgbe_write_row_raw(&s->spw, raw) < 0) {
            char msg[RGBE_ERRLEN];
            snprintf(msg, sizeof msg, "spooling row %d to a temporary file: %.400s", y,
                     s->spw.err);
            die(msg);
        }
        decode_row(&dec, raw, rgb, W);
        for (int x = 0; x < W; x++) {
            double b = bright(rgb + 3 * x);
            if (b > 0 && b < hot) {
                sum += b;
                n++;
            }
        }
    }
    /* rewind for pass 2 */
    if (s->spool) {
        if (rgbe_writer_close(&s->spw) < 0) die(s->spw.err);
        rewind(s->spool);
        if (rgbe_open(&s->sprd, s->spool, "<spool>") < 0) die(s->sprd.err);
        s->from_spool = 1;
    } else {
        if (fseeko(s->fp, s->data_start, SEEK_SET) != 0) {
            char msg[RGBE_ERRLEN];
            snprintf(msg, sizeof msg, "%s: cannot rewind for the second pass (%s)", s->name,
                     strerror(errno));
            die(msg);
        }
        s->rd.row = 0;
    }
    free(raw);
    free(rgb);
    if (n == 0) {
        char msg[RGBE_ERRLEN];
        snprintf(msg, sizeof msg, "%s: picture too dark or too bright for the automatic "
                 "exposure (no pixel with 0 < brightness < %g); use -1", s->name, hot);
        die(msg);
    }
    return sum / (double)n;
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

static void run_compat(const options *o, source *s, int argc, char **argv)
{
    rgbe_header *h = &s->rd.hdr;
    int W = h->width, H = h->height;
    char err[RGBE_ERRLEN];
    if (h->xyze) die("-compat: the input is XYZE; pfilt's exposure rules need RGBE");
    long ncols = out_size(W, o->xdiv, o->xabs), nrows = out_size(H, o->ydiv, o->yabs);
    if (ncols < 1 || nrows < 1) {
        snprintf(err, sizeof err, "%d x %d input gives %ld x %ld output pixels: need at "
                 "least 1", W, H, ncols, nrows);
        die(err);
    }
    if (ncols > RGBE_MAX_DIM || nrows > RGBE_MAX_DIM) {
        snprintf(err, sizeof err, "output %ld x %ld is larger than %d on a side", ncols,
                 nrows, RGBE_MAX_DIM);
        die(err);
    }
    double x_c = (double)ncols / W, y_r = (double)nrows / H;
    int wrap = view_is_360(h);  /* pfilt wraps the seam of a full cylindrical panorama */
    if (o->rad > 0 && (o->rad / x_c < COMPAT_MIN_RAD || o->rad / y_r < COMPAT_MIN_RAD)) {
        snprintf(err, sizeof err, "-compat -r %g: a kernel this narrow (%.3g x %.3g input "
                 "pixels, below %g) is not reproduced: pfilt's output there does not follow "
                 "its own kernel formula; use a larger radius or drop -compat", o->rad,
                 o->rad / x_c, o->rad / y_r, COMPAT_MIN_RAD);
        die(err);
    }
    if (o->rad > 0 && (x_c > 1.0 || y_r > 1.0)) {
        snprintf(err, sizeof err, "-compat -r %g: enlarging %d x %d to %ld x %ld is not "
                 "reproduced (pfilt's Gaussian changes meaning when enlarging); reduce, use "
                 "the box filter, or drop -compat", o->rad, W, H, ncols, nrows);
        die(err);
    }
    double E = o->expo;
    if (!o->onepass) E *= 0.5 / compat_pass1(s);

    double R = o->rad;
    int gauss = R > 0;
    long xrad, yrad;
    if (gauss) {
        xrad = (long)(2.0 * R / x_c + 1);
        yrad = (long)(2.0 * R / y_r + 1);
    } else {  /* box: generous windows; membership is decided per pixel below */
        xrad = (long)(1.0 / x_c) + 2;
        yrad = (long)(1.0 / y_r) + 2;
    }
    if (xrad > RGBE_MAX_DIM) xrad = RGBE_MAX_DIM;
    if (yrad > H) yrad = H;
    long S = 2 * yrad + 1;
    if (S > H) S = H;
    if ((double)S * W * 3 * sizeof(float) > (double)MAX_RING_BYTES) {
        snprintf(err, sizeof err, "the window of %ld rows of %d pixels is too large", S, W);
        die(err);
    }
    double d0 = gauss ? x_c * y_r * 0.25 / (R * R) : 0;
    float Ef = (float)E;
    /* pfilt's weights as a table of k = (int)(20u + .5) over the window's reach */
    int ntab = 1;
    float *tab = NULL;
    if (gauss) {
        double ux = x_c * (xrad + 2.0) / R, uy = y_r * (yrad + 2.0) / R;
        double kmax = 20.0 * (ux * ux + uy * uy) + 2;
        ntab = kmax < 65536 ? (int)kmax : 65536;  /* beyond: computed when met */
        tab = xmalloc(sizeof(float) * (size_t)ntab, "the kernel table");
        for (int q = 0; q < ntab; q++) tab[q] = gauss_q(q, d0);
    }

    float *ring = xmalloc(sizeof(float) * 3 * (size_t)W * (size_t)S, "the row window");
    unsigned char *raw = xmalloc((size_t)W * 4, "an input row");
    decoder dec;
    decoder_init(&dec);
    sink k;
    write_header(&k, h, argc, argv, x_c / y_r, E < 0.98 || E > 1.02, E, (int)ncols,
                 (int)nrows);
    float *out = xmalloc(sizeof(float) * 3 * (size_t)ncols, "an output row");
    int *xcent = xmalloc(sizeof(int) * (size_t)ncols, "column centres");
    for (long c = 0; c < ncols; c++) xcent[c] = (int)((c + .5) * W / ncols);

    long next_in = 0;
    for (long r = 0; r < nrows; r++) {
        long ycent = (long)((r + .5) * H / nrows);
        long need = ycent + yrad + 1;
        if (need > H || r == nrows - 1) need = H;
        while (next_in < need) {
            if (source_read_raw(s, raw) < 0) die(s->rd.err);
            float *row = ring + 3 * (size_t)W * (size_t)(next_in % S);
            decode_row(&dec, raw, row, W);
            if (E != 1.0)  /* pfilt scales by the exposure as a float */
                for (long i = 0; i < 3L * W; i++) row[i] = (float)((double)row[i] * Ef);
            next_in++;
        }
        for (long c = 0; c < ncols; c++) {
            long xc = xcent[c];
            float cs[3] = {0, 0, 0};
            if (gauss) {
                double wsum = 1e-6;
                for (long y = ycent - yrad; y <= ycent + yrad; y++) {
                    if (y < 0) continue;
                    if (y >= H) break;
                    const float *row = ring + 3 * (size_t)W * (size_t)(y % S);
                    double dy = (y_r * (y + .5) - (r + .5)) / R;
                    for (long x = xc - xrad; x <= xc + xrad; x++) {
                        long xs = x;  /* the pixel used: x, or its wrapped twin */
                        if (x < 0 || x >= W) {
                            if (!wrap) {
                                if (x < 0) continue;
                                break;
                            }
                            xs = x < 0 ? x + W : x - W;
                            if (xs < 0 || xs >= W) continue;
                        }
                        double dx = (x_c * (x + .5) - (c + .5)) / R;
                        double q = 20.0 * (dx * dx + dy * dy) + .5;  /* k = (int)q */
                        double wt = q < ntab ? tab[(int)q] : gauss_q(floor(q), d0);
                        wsum += wt;
                        for (int ch = 0; ch < 3; ch++) cs[ch] += (float)(row[3 * xs + ch] * wt);
                    }
                }
                float f = (float)(1.0 / wsum);  /* pfilt scales by a float factor */
                for (int ch = 0; ch < 3; ch++) cs[ch] = (float)((double)cs[ch] * f);
            } else {
                long cnt = 0;
                for (long y = ycent - yrad; y <= ycent + yrad; y++) {
                    if (y < 0) continue;
                    if (y >= H) break;
                    double d = y_r < 1.0 ? y_r * y - (r + .5) : (double)(y - ycent);
                    if (d < -0.5) continue;
                    if (d >= 0.5) break;
                    const float *row = ring + 3 * (size_t)W * (size_t)(y % S);
                    for (long x = xc - xrad; x <= xc + xrad; x++) {
                        if (x < 0) continue;
                        if (x >= W) break;
                        double dd = x_c < 1.0 ? x_c * x - (c + .5) : (double)(x - xc);
                        if (dd < -0.5) continue;
                        if (dd >= 0.5) break;
                        cnt++;
                        for (int ch = 0; ch < 3; ch++) cs[ch] += row[3 * x + ch];
                    }
                }
                if (cnt > 1) {
                    double f = 1.0 / cnt;
                    for (int ch = 0; ch < 3; ch++) cs[ch] = (float)(cs[ch] * f);
                }
            }
            out[3 * c] = cs[0];
            out[3 * c + 1] = cs[1];
            out[3 * c + 2] = cs[2];
        }
        if (rgbe_write_row(&k.w, out) < 0) die(k.w.err);
    }
    if (rgbe_writer_close(&k.w) < 0) die(k.w.err);
    free(k.raw);
    free(out);
    free(tab);
    free(xcent);
    free(ring);
    free(raw);
}

/* ------------------------------------------------------------------ main */

int main(int argc, char **argv)
{
    options o;
    char err[RGBE_ERRLEN];
    int rc = parse_options(argc, argv, &o, err);
    if (rc == 1) {
        fputs(usage, stdout);
        return 0;
    }
    if (rc < 0) {
        fprintf(stderr, PROG ": %s\n%s", err, usage);
        return 1;
    }
    source s;
    memset(&s, 0, sizeof s);
    s.name = o.input ? o.input : "<stdin>";
    s.fp = o.input ? fopen(o.input, "rb") : stdin;
    if (!s.fp) {
        snprintf(err, sizeof err, "cannot open '%s' (%s)", o.input, strerror(errno));
        die(err);
    }
    if (rgbe_open(&s.rd, s.fp, s.name) < 0) die(s.rd.err);
    if (rgbe_require_standard(&s.rd) < 0) die(s.rd.err);
    s.data_start = ftello(s.fp);  /* −1 on a pipe */

    if (o.compat) run_compat(&o, &s, argc, argv);
    else run_default(&o, &s, argc, argv);

    if (s.from_spool) rgbe_close(&s.sprd);
    if (s.spool) fclose(s.spool);
    rgbe_close(&s.rd);
    if (s.fp != stdin) fclose(s.fp);
    return 0;
}
