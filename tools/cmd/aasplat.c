/* aasplat — stage F's picture: E's Gaussian over the samples traced.
 *
 *   aasplat -x W -y H [-f N] [-stack K] [-wrap] [-r R] LIST SAMPLES [LIST SAMPLES ...]
 *           > out.hdr
 *
 * The grid and the pass files are aamark's (aa.h). Output pixel (r, c) is the mean of
 * the samples present in its window, each weighted by exp(−ρ²/R²) (-r R, 0.55: stage E's
 * radius), ρ in output pixels between the output pixel's centre and the centre of the
 * sample's subpixel — gaussfilt's default weights for D's render reduced by N, the same
 * window (|ρ| ≤ 4R), per panel (-stack K) and across the seam with -wrap. Where every
 * subpixel of the window was traced the sum is gaussfilt's, in its order: with every
 * subpixel traced the picture is `gaussfilt -x /N -y /N -r R` of the render holding those
 * samples, bit for bit. Otherwise the sum is divided by the weight of the samples present.
 * The header records the command line; no EXPOSURE (luminance as traced).
 *
 * Exit status (cli.h): 0; 2 for a usage error; 1 for a runtime error (a malformed list or
 * sample file, a pixel without a sample in its window): the output then stops short of
 * its last row, so it never looks complete.
 */
#include "adaptive/aa.h"
#include "cli/cli.h"

#include <string.h>

static const char usage[] =
    "usage: aasplat -x W -y H [-f N] [-stack K] [-wrap] [-r R] LIST SAMPLES [...] > out.hdr\n"
    "       aasplat -help\n"
    "Stage F's picture: a Gaussian exp(-rho^2/R^2) over the samples traced, rho in output\n"
    "pixels from each subpixel's centre, normalised over the samples present.\n"
    "  -x W -y H     output picture (required); -f N oversampling (3); -stack K panels\n"
    "  -wrap         the left and right edges are neighbours (360-degree seam)\n"
    "  -r R          radius in output pixels (0.55, stage E's)\n"
    "  LIST SAMPLES  a pass: its list and rtrace -ff -ovLNm's output for it\n"
    "every subpixel traced: gaussfilt -x /N -y /N -r R of that render, bit for bit.\n";

typedef struct {
    aa_grid g;
    double radius;
    char **files;
    int nfiles;
} options;

static int parse(int argc, char **argv, void *vo, char err[ERRLEN])
{
    options *o = vo;
    memset(o, 0, sizeof *o);
    aa_grid_defaults(&o->g);
    o->radius = 0.55;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) return 1;
        int k = aa_grid_option(argc, argv, i, &o->g, err);
        if (k < 0) return -1;
        if (k > 0) {
            i += k - 1;
            continue;
        }
        if (!strcmp(a, "-r")) {
            if (cli_parse_double(a, i + 1 < argc ? argv[i + 1] : NULL, &o->radius, err) < 0)
                return -1;
            if (!(o->radius > 0 && o->radius <= 16)) {
                snprintf(err, ERRLEN, "-r %s: the radius must be in (0, 16] output "
                         "pixels", argv[i + 1]);
                return -1;
            }
            i++;
        } else if (a[0] == '-' && a[1]) {
            snprintf(err, ERRLEN, "unknown option '%.100s'", a);
            return -1;
        } else {
            o->files = argv + i;
            o->nfiles = argc - i;
            for (int j = i; j < argc; j++)
                if (argv[j][0] == '-' && argv[j][1]) {
                    snprintf(err, ERRLEN, "option '%.100s' after the pass files", argv[j]);
                    return -1;
                }
            break;
        }
    }
    if (aa_grid_check(&o->g, err) < 0) return -1;
    if (!o->nfiles) {
        snprintf(err, ERRLEN, "no pass files: give LIST SAMPLES pairs");
        return -1;
    }
    return 0;
}

static int run(void *vo, int argc, char **argv, char err[ERRLEN])
{
    options *o = vo;
    aa_store s;
    memset(&s, 0, sizeof s);
    int rc = aa_load_passes(&s, &o->g, o->files, o->nfiles, err);
    if (rc == -2) return CLI_RUN_USAGE;
    if (rc == 0) rc = aa_splat(&s, o->radius, stdout, argc, argv, err);
    aa_store_free(&s);
    return rc;
}

int main(int argc, char **argv)
{
    static const cli_command aasplat = {{"aasplat", usage}, parse, run};
    options o;
    return cli_main(&aasplat, &o, argc, argv);
}
