/* fuzz_gaussfilt — libFuzzer harness for gaussfilt's library: its option parser, its 1-D
 * filters, and the whole filter on a fuzzed picture.
 *
 * Input (fuzzinput.h): argv tokens separated by '\n', a NUL, then the picture (the file
 * named "in.hdr", or stdin when no file or "-" is named, is that piece; any other name is
 * a missing file). gf_parse_options must fail with a message or succeed; then, if the
 * requested output is small enough to make a unit fast (sizes and radius bounded below),
 * gf_filter runs on the piece, opened with fmemopen, writing to /dev/null: success or a
 * failure with a message are both fine, a crash, leak or sanitizer report is a finding.
 * Before that, the parsed options' 1-D filters (axis_build / axis_weights, filter_taps.h)
 * are built for an input size taken from the picture's resolution line and checked
 * directly: every output's weights are finite, >= 0 and sum to 1 within 1e-12, its window
 * lies inside the input (or its periodic padding with -wrap), and the weight set it shares
 * with the outputs a whole period away equals its own weights (computed for it alone, as
 * the vertical axis does) bit for bit.
 */
#include "fuzzinput.h"

#include "filter/filter.h"
#include "filter/filter_taps.h"

#include <math.h>

static void wcheck(int ok, const char *what, int n_in, int n_out, double rad, int i)
{
    if (!ok) {
        fprintf(stderr, "fuzz_gaussfilt: property violated: %s (%d -> %d, r %g, output %d)\n",
                what, n_in, n_out, rad, i);
        abort();
    }
}

static void check_axis(int n_in, double div, long abs_, double rad, int wrap)
{
    long n_out = gf_out_size(n_in, div, abs_);
    if (n_out < 1 || n_out > 4096) return;
    axis_taps a;
    char err[ERRLEN];
    if (axis_build(&a, n_in, (int)n_out, rad, wrap, 1, err) < 0) return;
    double *w = malloc(sizeof(double) * ((size_t)a.ntaps + (size_t)n_in + 2));
    if (!w) {
        axis_free(&a);
        return;
    }
    for (int i = 0; i < n_out; i++) {
        long double sum = 0;  /* the check's own sum must not add n·eps of error */
        const double *t = a.w + (size_t)a.set[i] * a.ntaps;  /* shared by phase */
        wcheck(a.count[i] >= 1 && a.count[i] <= a.ntaps, "tap count", n_in, (int)n_out, rad, i);
        wcheck(a.start[i] >= 0 && a.start[i] + a.count[i] <= n_in + 2 * a.pad, "window inside",
               n_in, (int)n_out, rad, i);
        for (int k = 0; k < a.count[i]; k++) {
            wcheck(isfinite(t[k]) && t[k] >= 0, "weight finite, >= 0", n_in, (int)n_out, rad, i);
            sum += t[k];
        }
        wcheck(fabsl(sum - 1) <= 1e-12L, "weights sum to 1", n_in, (int)n_out, rad, i);
        /* the weights computed for this very output (as the vertical axis does) equal
         * its phase's shared set at the same inputs bit for bit (axis_weights's offsets
         * are exact integers over one denominator); the two windows may differ by a tap
         * at the very edge (|rho| = 4R up to rounding: weight ~e^-16), which shifts the
         * normalisation by that weight */
        long lo, hi;
        axis_range(&a, i, !a.wrap, &lo, &hi);
        int own0 = (int)(lo + a.pad), nown = (int)(hi - lo + 1);
        axis_weights(&a, i, !a.wrap, w);
        double unmatched = 0;
        for (int p = a.start[i]; p < a.start[i] + a.count[i]; p++)
            if (p < own0 || p >= own0 + nown) unmatched += t[p - a.start[i]];
        for (int p = own0; p < own0 + nown; p++)
            if (p < a.start[i] || p >= a.start[i] + a.count[i]) unmatched += w[p - own0];
        wcheck(unmatched <= 5e-7, "windows differ by more than an edge tap", n_in, (int)n_out,
               rad, i);
        for (int p = own0; p < own0 + nown; p++)
            if (p >= a.start[i] && p < a.start[i] + a.count[i])
                wcheck(unmatched > 0 ? fabs(w[p - own0] - t[p - a.start[i]]) <= 1e-12 + unmatched
                                     : w[p - own0] == t[p - a.start[i]],
                       "shared weight set equals the output's own", n_in, (int)n_out, rad, i);
    }
    free(w);
    axis_free(&a);
}

static int claimed_size(const fuzz_input *in, int *w, int *h)
{
    if (!in->npieces || !in->piece_len[0]) return -1;
    FILE *fp = fmemopen((void *)in->piece[0], in->piece_len[0], "rb");
    if (!fp) return -1;
    rgbe_reader r;
    int rc = rgbe_open(&r, fp, "in.hdr");
    if (rc == 0) {
        *w = r.hdr.width;
        *h = r.hdr.height;
        rgbe_close(&r);
    }
    fclose(fp);
    return rc;
}

/* gf_filter on the input the options name, as gaussfilt's main would open it. */
static void run_filter(const fuzz_input *in, const gf_options *o)
{
    int k = 0;  /* stdin: the first piece */
    if (o->input && strcmp(o->input, "-")) k = fuzz_piece_index(in, o->input);
    if (k < 0) return;  /* a missing file: main stops at its open */
    FILE *fp = fuzz_piece_open(in, k), *out = fuzz_devnull();
    if (!fp || !out) abort();
    char err[ERRLEN] = "";
    fuzz_said_why(gf_filter(o, fp, o->input ? o->input : "stdin", out, in->argc, in->argv, err),
                  err);
    fclose(fp);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_input in;
    if (!fuzz_input_split(&in, data, size, "gaussfilt")) return 0;
    gf_options o;
    char err[ERRLEN] = "";
    int rc = fuzz_said_why(gf_parse_options(in.argc, in.argv, &o, err), err);
    int pw, ph;
    if (rc == 0 && claimed_size(&in, &pw, &ph) == 0) {
        check_axis(pw, o.xdiv, o.xabs, o.rad, o.wrap);
        if (ph % o.stack == 0 && (o.yabs == 0 || o.yabs % o.stack == 0))
            check_axis((int)(ph / o.stack), o.ydiv, o.yabs / o.stack, o.rad, 0);
    }
    /* keep a unit cheap: at most 1024 output columns/rows asked outright, divisors that
     * at most enlarge 16x, radii up to 64 */
    if (rc == 0 && o.xabs <= 1024 && o.yabs <= 1024 && (o.xabs || o.xdiv >= 1.0 / 16) &&
        (o.yabs || o.ydiv >= 1.0 / 16) && o.rad <= 64)
        run_filter(&in, &o);
    fuzz_input_free(&in);
    return 0;
}
