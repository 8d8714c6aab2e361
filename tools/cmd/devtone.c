/* devtone — tone-map a Radiance picture to a display device's gamut, writing TIFF.
 *
 *   devtone [-h] [-s] [-c] [-l] [-b] [-g γ] [-d Ld] [-u Lm] [-z]
 *           [-p xr yr xg yg xb yb xw yw] [-compat [-mes442 V]] [-w] [-stack K] [-16] [-threads N]
 *           [in.hdr|-] out.tif
 *
 * The operator is normtiff's (docs/DESIGN.md §C): histogram adjustment after Ward
 * Larson, Rushmeier and Piatko (1997), optionally with human contrast sensitivity and
 * mesopic colour, and a von Kries white adaptation into the display primaries; the
 * flags are read left to right with normtiff's meaning (-h stays normtiff's flag; help
 * is -help / --help). Two arithmetics:
 *   default   the operator in floating point: one mapping for the whole picture (so both
 *             eyes of an over-under stereo panorama get the same curve), optional
 *             solid-angle weighting of the histogram (-w, per panel with -stack K), 8- or
 *             16-bit output. 8-bit RGB goes through a single-precision kernel (AVX2 where
 *             the CPU has it, the same bits in portable C otherwise: tonekernel.h); -b and
 *             -16 through double precision (its tables: tonekernel.h too).
 *   -compat   normtiff's fixed-point arithmetic, so the 8-bit pixels equal normtiff's
 *             (normtiff_fixed.h says what was measured); -mes442 V: the one pixel
 *             value normtiff's own builds disagree on (its mesopic table at code 442).
 * Internal switches, for the tests: -exact (double precision and libm for every pixel:
 * the reference the kernel is checked against), -portable (the kernel without AVX2).
 *
 * The work is the library's (tools/tone/, tone.h: the options and the run); this file
 * parses, calls the run and exits by the convention of cli.h: usage errors exit 2,
 * runtime errors 1; no input file (or -) reads stdin.
 */
#include "cli/cli.h"
#include "tone/tone.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define IOBUF (1 << 18)

/* The parser's notes, each line as "devtone: note: …". */
static void print_notes(const char *notes)
{
    for (const char *s = notes; *s;) {
        const char *nl = strchr(s, '\n');
        int n = nl ? (int)(nl - s) : (int)strlen(s);
        fprintf(stderr, "%s: %.*s\n", dt_spec.prog, n, s);
        s += n + (nl != NULL);
    }
}

/* The options, and the parser's notes on stderr whatever the outcome. */
static int parse(int argc, char **argv, void *opts, char err[ERRLEN])
{
    dt_options *o = opts;
    int rc = devtone_parse_options(argc, argv, o, err);
    print_notes(o->notes);
    return rc;
}

/* The input picture (stdin without one, never a terminal) tone-mapped into the TIFF. */
static int tone(void *opts, int argc, char **argv, char err[ERRLEN])
{
    const dt_options *o = opts;
    if ((!o->in || !strcmp(o->in, "-")) && isatty(STDIN_FILENO)) {
        snprintf(err, ERRLEN, "no input picture: name one, or pipe it into stdin");
        return CLI_RUN_USAGE;
    }
    FILE *in = cli_open_input(o->in, err);
    if (!in) return -1;
    char *iobuf = in != stdin ? malloc(IOBUF) : NULL;
    if (iobuf) setvbuf(in, iobuf, _IOFBF, IOBUF);  /* a read call per 256 KiB, not per page */
    int rc = devtone_run(o, in, cli_input_name(o->in), argc, argv, err);
    cli_close_input(in);
    free(iobuf);
    return rc;
}

int main(int argc, char **argv)
{
    static const cli_command devtone = {&dt_spec, parse, tone};
    dt_options o;
    return cli_main(&devtone, &o, argc, argv);
}
