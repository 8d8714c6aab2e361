/* gaussfilt — Gaussian (or box) resampling of a Radiance picture, streaming.
 *
 *   gaussfilt [-x /N|W] [-y /N|H] [-r R] [-e EXP] [-1] [-wrap] [-stack K]
 *             [-compat] [in.hdr | -] > out.hdr
 *
 * Options use pfilt's spelling (docs/DESIGN.md §B): -x /N divides the width by the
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
 * -compat: pfilt's arithmetic and header rules exactly (docs/DESIGN.md §B): two-pass
 * auto-exposure (E = 0.5 / mean brightness of the pixels with 0 < bright < 100 × input
 * EXPOSURE) unless -1, pixels scaled by E, the 0.05-quantised float kernel on pfilt's
 * asymmetric square window, float accumulation, EXPOSURE= omitted within [0.98, 1.02],
 * PIXASPECT= outside [0.995, 1.005], and pfilt's own seam wrap when the header's VIEW= is
 * cylindrical (-vtc) and at least 360° wide (-vh). A second pass over a pipe reads a
 * spooled copy of the picture's RGBE rows in a temporary file (tmpfile()), never memory.
 * Refused with -compat (not reproduced): -wrap, -stack, XYZE input, a Gaussian that
 * enlarges, and kernels narrower than COMPAT_MIN_RAD input pixels (filter_compat.c).
 * Single-threaded: a reader thread measured no gain on a 2-core host, so there is no -t.
 *
 * Memory: one input row, the output rows in progress (about 2·4R + 2 of them) and one
 * weight set per column phase, never the whole picture.
 *
 * The work is the library's (tools/filter/, filter.h); this file is the command. Exit
 * status (cli.h): 0; 2 for a usage error (`gaussfilt: message`, then the usage, on
 * stderr); 1 for a runtime error (`gaussfilt: message`). -help / --help print the usage
 * on stdout; -h is pfilt's star patterns, not reproduced, and refused. No input file, or
 * -, reads stdin. Everything that can be checked before the output header (options,
 * sizes, radius, a two-pass read of the whole input) is; a truncated or corrupt input
 * found later ends the run with exit 1 before the last output row is written (every
 * input row is read before it), so the output never looks complete.
 */
#include "cli/cli.h"
#include "filter/filter.h"

#include <stdio.h>

/* The input picture (stdin without one) filtered onto stdout. */
static int filter(void *opts, int argc, char **argv, char err[ERRLEN])
{
    const gf_options *o = opts;
    FILE *in = cli_open_input(o->input, err);
    if (!in) return -1;
    int rc = gf_filter(o, in, cli_input_name(o->input), stdout, argc, argv, err);
    cli_close_input(in);
    return rc;
}

static int parse(int argc, char **argv, void *o, char err[ERRLEN])
{
    return gf_parse_options(argc, argv, o, err);
}

int main(int argc, char **argv)
{
    static const cli_command gaussfilt = {&gf_spec, parse, filter};
    gf_options o;
    return cli_main(&gaussfilt, &o, argc, argv);
}
