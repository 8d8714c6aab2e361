/*
 * aa_options.c — stage F's command lines (aa.h): aamark's and aasplat's option tables
 * (the grid's options are one declaration, AA_GRID_OPTIONS, in both), their parsers, and
 * the pass files they read (pairs of a list and its samples).
 */
#include "adaptive/aa.h"

#include <errno.h>
#include <stddef.h>
#include <string.h>

#define AT(field) offsetof(aa_options, field)

/* The grid: aamark's and aasplat's alike. -x and -y have no default (required). */
#define AA_GRID_OPTIONS                                                                  \
    {.name = "-x", .meta = "W", .kind = CLI_LONG, .at = AT(g.W), .lo = 1,                \
     .hi = RGBE_MAX_DIM, .flags = CLI_NODEF, .help = "output picture width (required)"}, \
    {.name = "-y", .meta = "H", .kind = CLI_LONG, .at = AT(g.H), .lo = 1,                \
     .hi = RGBE_MAX_DIM, .flags = CLI_NODEF, .help = "output picture height (required)"},\
    {.name = "-f", .meta = "N", .kind = CLI_INT, .at = AT(g.f), .lo = 1,                 \
     .hi = AA_MAX_FACTOR, .def = 3, .help = "oversampling factor of D's render"},        \
    {.name = "-stack", .meta = "K", .kind = CLI_INT, .at = AT(g.K), .lo = 1, .hi = 64,   \
     .def = 1, .help = "panels stacked vertically (2: the eyes, over-under)"},           \
    {.name = "-wrap", .kind = CLI_FLAG, .at = AT(g.wrap), .set = 1,                      \
     .help = "the left and right edges are neighbours (360-degree seam)"},               \
    {.name = "-n", .meta = "COS", .kind = CLI_REAL, .at = AT(g.ncos), .lo = -1, .hi = 1, \
     .flags = CLI_GE | CLI_LE, .def = 0.95,                                              \
     .help = "normals differ where their cosine is below COS"},                          \
    {.name = "-z", .meta = "REL", .kind = CLI_REAL, .at = AT(g.zrel), .lo = 0,           \
     .flags = CLI_GE, .def = 0.1,                                                        \
     .help = "distances differ by more than REL of the nearer"}

static const cli_option mark_options[] = {
    AA_GRID_OPTIONS,
    {.name = "-first", .kind = CLI_FLAG, .at = AT(first), .set = 1,
     .help = "the first pass: one stratified subpixel per pixel"},
    {.name = "-seed", .meta = "S", .kind = CLI_LONG, .at = AT(seed), .lo = 0,
     .hi = 0x7fffffffL, .def = 0, .help = "with -first: the order's seed"},
    {.name = "-e", .meta = "pu|log", .kind = CLI_CHOICE, .at = AT(c.encoding),
     .choices = "pu|log", .def = AA_ENC_PU21,
     .help = "contrast encoding: PU21 or log10 of cd/m^2"},
    {.name = "-t", .meta = "T", .kind = CLI_REAL, .at = AT(c.threshold), .lo = 0,
     .flags = CLI_GT | CLI_MARK, .mark = AT(t_set), .def = AA_PU_THRESHOLD,
     .help = "contrast threshold in the encoding's units (-e log: default "
             AA_STR(AA_LOG_THRESHOLD) ")"},
    {.name = "-g", .meta = "G", .kind = CLI_REAL, .at = AT(c.geom_score), .lo = 0,
     .flags = CLI_GT, .def = 4, .help = "a geometry edge counts as G thresholds"},
    {.name = "-nogeom", .kind = CLI_FLAG, .at = AT(c.geometry), .set = 0, .def = 1,
     .help = "geometry edges do not mark"},
    {.name = "-d", .meta = "N", .kind = CLI_INT, .at = AT(c.dilation), .lo = 0, .hi = 64,
     .def = 1, .help = "marks grow by N pixels"},
    {.name = "-w", .kind = CLI_FLAG, .at = AT(c.solid_angle), .set = 1,
     .help = "scores times min(1, N cos(latitude)): the poles refined less"},
    {.name = "-marks", .kind = CLI_FLAG, .at = AT(marks), .set = 1,
     .help = "print the marks (H lines of W digits: 0, 1 contrast, 2 geometry)"},
    {.name = NULL}};

static const cli_option splat_options[] = {
    AA_GRID_OPTIONS,
    {.name = "-r", .meta = "R", .kind = CLI_REAL, .at = AT(radius), .lo = 0, .hi = 16,
     .flags = CLI_GT | CLI_LE, .def = 0.55,
     .help = "radius in output pixels (stage E's)"},
    {.name = NULL}};

const cli_spec aa_mark_spec = {
    .prog = "aamark",
    .synopsis =
        "usage: aamark -x W -y H [-f N] [-stack K] [-wrap] -first [-seed S] > list\n"
        "       aamark -x W -y H [-f N] [-stack K] [-wrap] [-e pu|log] [-t T] [-g G|-nogeom]\n"
        "              [-n COS] [-z REL] [-d N] [-w] [-marks] LIST SAMPLES [...] > list\n"
        "       aamark -help\n"
        "Stage F's pass lists: subpixels (\"R C\" of the N-times grid) for eqrays -list.\n",
    .options = mark_options,
    .epilog = "  LIST SAMPLES   a pass: its list and rtrace -ff -ovLNm's output for it\n",
    .size = sizeof(aa_options),
    .operands = CLI_OPERANDS,
};

const cli_spec aa_splat_spec = {
    .prog = "aasplat",
    .synopsis =
        "usage: aasplat -x W -y H [-f N] [-stack K] [-wrap] [-r R] LIST SAMPLES [...] > out.hdr\n"
        "       aasplat -help\n"
        "Stage F's picture: a Gaussian exp(-rho^2/R^2) over the samples traced, rho in output\n"
        "pixels from each subpixel's centre, normalised over the samples present.\n",
    .options = splat_options,
    .epilog = "  LIST SAMPLES   a pass: its list and rtrace -ff -ovLNm's output for it\n"
              "every subpixel traced: gaussfilt -x /N -y /N -r R of that render, bit for bit.\n",
    .size = sizeof(aa_options),
    .operands = CLI_OPERANDS,
};

/* The pass files come in pairs (after the command's own checks, as they were). */
static int check_pairs(const aa_options *o, char err[ERRLEN])
{
    if (o->nfiles % 2) {
        snprintf(err, ERRLEN, "'%.200s' has no sample file: passes come as pairs LIST "
                 "SAMPLES", o->files[o->nfiles - 1]);
        return -1;
    }
    return 0;
}

/* The table's words, then the grid's and the pass files' checks common to both. */
static int parse_common(const cli_spec *spec, int argc, char *const argv[], aa_options *o,
                        char err[ERRLEN])
{
    int first;
    int rc = cli_parse(spec, argc, argv, o, &first, err);
    if (rc) return rc;
    o->files = argv + first;  /* the passes: every word from the first operand on */
    o->nfiles = argc - first;
    for (int j = first; j < argc; j++)
        if (argv[j][0] == '-' && argv[j][1]) {
            snprintf(err, ERRLEN, "option '%.100s' after the pass files", argv[j]);
            return -1;
        }
    if (o->g.W < 1 || o->g.H < 1) {
        snprintf(err, ERRLEN, "%s is required (the output picture's size)",
                 o->g.W < 1 ? "-x W" : "-y H");
        return -1;
    }
    if (o->g.H % o->g.K) {
        snprintf(err, ERRLEN, "-stack %d does not divide -y %ld", o->g.K, o->g.H);
        return -1;
    }
    return 0;
}

int aa_mark_parse_options(int argc, char *const argv[], aa_options *o, char err[ERRLEN])
{
    int rc = parse_common(&aa_mark_spec, argc, argv, o, err);
    if (rc) return rc;
    if (!o->t_set && o->c.encoding == AA_ENC_LOG) o->c.threshold = AA_LOG_THRESHOLD;
    if (o->first && o->nfiles) {
        snprintf(err, ERRLEN, "-first takes no pass files (got '%.200s')", o->files[0]);
        return -1;
    }
    if (!o->first && !o->nfiles) {
        snprintf(err, ERRLEN, "no pass files: give LIST SAMPLES pairs, or -first");
        return -1;
    }
    return check_pairs(o, err);
}

int aa_splat_parse_options(int argc, char *const argv[], aa_options *o, char err[ERRLEN])
{
    int rc = parse_common(&aa_splat_spec, argc, argv, o, err);
    if (rc) return rc;
    if (!o->nfiles) {
        snprintf(err, ERRLEN, "no pass files: give LIST SAMPLES pairs");
        return -1;
    }
    return check_pairs(o, err);
}

int aa_load_passes(aa_store *s, const aa_grid *g, char *const files[], int n,
                   char err[ERRLEN])
{
    memset(s, 0, sizeof *s);
    if (n % 2) {
        snprintf(err, ERRLEN, "'%.200s' has no sample file: passes come as pairs LIST "
                 "SAMPLES", files[n - 1]);
        return -1;
    }
    if (aa_store_init(s, g, err) < 0) return -1;
    for (int k = 0; k < n; k += 2) {
        FILE *list = fopen(files[k], "r");
        if (!list) {
            snprintf(err, ERRLEN, "cannot open list '%.300s': %s", files[k], strerror(errno));
            return -1;
        }
        FILE *smp = fopen(files[k + 1], "rb");
        if (!smp) {
            snprintf(err, ERRLEN, "cannot open samples '%.300s': %s", files[k + 1],
                     strerror(errno));
            fclose(list);
            return -1;
        }
        int rc = aa_store_add(s, list, files[k], smp, files[k + 1], err);
        fclose(list);
        fclose(smp);
        if (rc < 0) return -1;
    }
    return 0;
}
