/* aasplat — stage F's picture: E's Gaussian over the samples traced.
 *
 *   aasplat -x W -y H [-f N] [-stack K] [-wrap] [-r R] LIST SAMPLES [LIST SAMPLES ...]
 *           > out.hdr
 *
 * The grid and the pass files are aamark's (aa.h). Output pixel (r, c) is the mean of
 * the samples present in its window, each weighted by exp(−ρ²/R²) (-r R: stage E's
 * radius by default), ρ in output pixels between the output pixel's centre and the centre of the
 * sample's subpixel — gaussfilt's default weights for D's render reduced by N, the same
 * window (|ρ| ≤ 4R), per panel (-stack K) and across the seam with -wrap. Where every
 * subpixel of the window was traced the sum is gaussfilt's, in its order: with every
 * subpixel traced the picture is `gaussfilt -x /N -y /N -r R` of the render holding those
 * samples, bit for bit. Otherwise the sum is divided by the weight of the samples present.
 * The header records the command line; no EXPOSURE (luminance as traced).
 *
 * The options are declared once, in aa_options.c's table (aasplat -help prints them).
 * Exit status (cli.h): 0; 2 for a usage error; 1 for a runtime error (a malformed list
 * or sample file, a pixel without a sample in its window): the output then stops short
 * of its last row, so it never looks complete.
 */
#include "adaptive/aa.h"
#include "cli/cli.h"

#include <string.h>

static int parse(int argc, char **argv, void *o, char err[ERRLEN])
{
    return aa_splat_parse_options(argc, argv, o, err);
}

static int run(void *vo, int argc, char **argv, char err[ERRLEN])
{
    aa_options *o = vo;
    aa_store s;
    memset(&s, 0, sizeof s);
    int rc = aa_load_passes(&s, &o->g, o->files, o->nfiles, err);
    if (rc == 0) rc = aa_splat(&s, o->radius, stdout, argc, argv, err);
    aa_store_free(&s);
    return rc;
}

int main(int argc, char **argv)
{
    static const cli_command aasplat = {&aa_splat_spec, parse, run};
    aa_options o;
    return cli_main(&aasplat, &o, argc, argv);
}
