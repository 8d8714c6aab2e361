/* aamark — stage F's pass lists: the first pass's stratified subpixels, then, from the
 * samples traced so far, the subpixels the refinement criterion asks for.
 *
 *   aamark -x W -y H [-f N] [-stack K] [-wrap] -first [-seed S] > list
 *   aamark -x W -y H [-f N] [-stack K] [-wrap] [-e pu|log] [-t T] [-g G | -nogeom]
 *          [-n COS] [-z REL] [-d N] [-w] [-marks] LIST SAMPLES [LIST SAMPLES ...] > list
 *
 * The grid (aa.h): the output picture is W × H (K panels stacked, 2 = over-under eyes),
 * D's render its N-times oversampled grid; a list names subpixels of D's grid, "R C" a
 * line, row by row (eqrays -list's input); SAMPLES are `rtrace -h -ff -ovLNm` for the
 * rays of the list before it.
 *
 * -first: one subpixel of every output pixel, a stratified choice (each N×N block of
 * output pixels of a panel takes each of the N² subpixels once, in an order hashed from
 * -seed S, default 0), so a flat region is sampled evenly over the pixel, not at its
 * centre.
 *
 * Otherwise the criterion (aa_mark.c) on the passes given: a pixel is marked when the
 * contrast between its mean luminance and a neighbour's (8 neighbours, the seam periodic
 * with -wrap, never across a panel's edge) or among its own samples reaches -t T in the
 * encoding -e (pu: PU21, the default, T = 8 by default; log: log10 of cd/m², T = 0.05),
 * or when its first sample and a neighbour's (or its own samples) differ in modifier,
 * normal (cosine below -n COS, 0.95) or distance (by more than -z REL of the nearer, 0.1)
 * — a geometry edge, worth -g G thresholds (4; -nogeom: none). -w multiplies the scores
 * by min(1, N·cos(latitude)): toward a pole the equirect projection samples 1/cos(lat)
 * times denser across than the headset resolves, and beyond acos(1/N) (70.5° for N = 3)
 * that is more than N subpixels would add. Marks grow by -d N pixels (1); every subpixel of a marked
 * pixel not traced yet is listed. One line on stderr counts them. -marks prints the
 * marks instead, before growing: H lines of W digits (0 none, 1 contrast, 2 geometry).
 *
 * Exit status (cli.h): 0; 2 for a usage error; 1 for a runtime error (a file that cannot
 * be read, a malformed list or sample file, named with its line or record).
 */
#include "adaptive/aa.h"
#include "cli/cli.h"

#include <stdlib.h>
#include <string.h>

static const char usage[] =
    "usage: aamark -x W -y H [-f N] [-stack K] [-wrap] -first [-seed S] > list\n"
    "       aamark -x W -y H [-f N] [-stack K] [-wrap] [-e pu|log] [-t T] [-g G|-nogeom]\n"
    "              [-n COS] [-z REL] [-d N] [-w] [-marks] LIST SAMPLES [...] > list\n"
    "       aamark -help\n"
    "Stage F's pass lists: subpixels (\"R C\" of the N-times grid) for eqrays -list.\n"
    "  -x W -y H     output picture (required); -f N oversampling (3); -stack K panels\n"
    "  -wrap         the left and right edges are neighbours (360-degree seam)\n"
    "  -first        the first pass: one stratified subpixel per pixel (-seed S, 0)\n"
    "  LIST SAMPLES  a pass: its list and rtrace -ff -ovLNm's output for it\n"
    "  -e pu|log     contrast encoding: PU21 (default) or log10 of cd/m^2\n"
    "  -t T          contrast threshold in the encoding's units (pu 8, log 0.05)\n"
    "  -g G          a geometry edge counts as G thresholds (4); -nogeom: not at all\n"
    "  -n COS -z REL normals differ below cosine COS (0.95); distances by REL (0.1)\n"
    "  -d N          marks grow by N pixels (1)\n"
    "  -w            scores times min(1, N cos(latitude)): the poles refined less\n"
    "  -marks        print the marks (H lines of W digits: 0, 1 contrast, 2 geometry)\n";

typedef struct {
    aa_grid g;
    aa_criterion c;
    int first, marks, t_set;
    long seed;
    char **files;
    int nfiles;
} options;

static int parse(int argc, char **argv, void *vo, char err[ERRLEN])
{
    options *o = vo;
    memset(o, 0, sizeof *o);
    aa_grid_defaults(&o->g);
    o->c = (aa_criterion){AA_ENC_PU21, 8.0, 1, 4.0, 1, 0};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        long n;
        if (cli_is_help(a)) return 1;
        int k = aa_grid_option(argc, argv, i, &o->g, err);
        if (k < 0) return -1;
        if (k > 0) {
            i += k - 1;
            continue;
        }
        if (!strcmp(a, "-first")) {
            o->first = 1;
        } else if (!strcmp(a, "-marks")) {
            o->marks = 1;
        } else if (!strcmp(a, "-nogeom")) {
            o->c.geometry = 0;
        } else if (!strcmp(a, "-w")) {
            o->c.solid_angle = 1;
        } else if (!strcmp(a, "-seed")) {
            if (cli_parse_int(a, v, 0, 0x7fffffffL, &o->seed, err) < 0) return -1;
            i++;
        } else if (!strcmp(a, "-d")) {
            if (cli_parse_int(a, v, 0, 64, &n, err) < 0) return -1;
            o->c.dilation = (int)n;
            i++;
        } else if (!strcmp(a, "-e")) {
            if (!v || (strcmp(v, "pu") && strcmp(v, "log"))) {
                snprintf(err, ERRLEN, "-e: expected pu or log, got '%.100s'",
                         v ? v : "(nothing)");
                return -1;
            }
            o->c.encoding = v[0] == 'l' ? AA_ENC_LOG : AA_ENC_PU21;
            i++;
        } else if (!strcmp(a, "-t") || !strcmp(a, "-g")) {
            double *dst = a[1] == 't' ? &o->c.threshold : &o->c.geom_score;
            if (cli_parse_double(a, v, dst, err) < 0) return -1;
            if (!(*dst > 0)) {
                snprintf(err, ERRLEN, "%s %s: must be > 0", a, v);
                return -1;
            }
            o->t_set |= a[1] == 't';
            i++;
        } else if (a[0] == '-' && a[1]) {
            snprintf(err, ERRLEN, "unknown option '%.100s'", a);
            return -1;
        } else {
            o->files = argv + i;  /* the passes: every word from here on */
            o->nfiles = argc - i;
            for (int j = i; j < argc; j++)
                if (argv[j][0] == '-' && argv[j][1]) {
                    snprintf(err, ERRLEN, "option '%.100s' after the pass files", argv[j]);
                    return -1;
                }
            break;
        }
    }
    if (!o->t_set && o->c.encoding == AA_ENC_LOG) o->c.threshold = 0.05;
    if (aa_grid_check(&o->g, err) < 0) return -1;
    if (o->first && o->nfiles) {
        snprintf(err, ERRLEN, "-first takes no pass files (got '%.200s')", o->files[0]);
        return -1;
    }
    if (!o->first && !o->nfiles) {
        snprintf(err, ERRLEN, "no pass files: give LIST SAMPLES pairs, or -first");
        return -1;
    }
    return 0;
}

static int print_marks(const aa_store *s, const aa_criterion *c, char *err)
{
    size_t n = (size_t)s->g.W * (size_t)s->g.H;
    unsigned char *m = malloc(n);
    if (!m) {
        snprintf(err, ERRLEN, "out of memory for %zu marks", n);
        return -1;
    }
    int rc = aa_marks(s, c, m, err);
    for (long r = 0; rc == 0 && r < s->g.H; r++) {
        for (long x = 0; x < s->g.W; x++) putchar('0' + m[(size_t)r * s->g.W + x]);
        putchar('\n');
    }
    free(m);
    if (rc == 0 && fflush(stdout) != 0) {
        snprintf(err, ERRLEN, "write error on stdout");
        rc = -1;
    }
    return rc;
}

static int run(void *vo, int argc, char **argv, char err[ERRLEN])
{
    options *o = vo;
    (void)argc, (void)argv;
    if (o->first) return aa_first_pass(&o->g, (uint64_t)o->seed, stdout, "stdout", err);
    aa_store s;
    memset(&s, 0, sizeof s);
    int rc = aa_load_passes(&s, &o->g, o->files, o->nfiles, err);
    if (rc == -2) return CLI_RUN_USAGE;
    aa_mark_stats st;
    if (rc == 0 && o->marks) {
        rc = print_marks(&s, &o->c, err);
    } else if (rc == 0) {
        rc = aa_refine(&s, &o->c, stdout, "stdout", &st, err);
        if (rc == 0)
            fprintf(stderr, "aamark: %ld of %ld pixels marked (%ld by contrast, %ld by "
                    "geometry), %ld after growing by %d; %ld subpixels listed\n", st.marked,
                    o->g.W * o->g.H, st.contrast, st.geometry, st.dilated, o->c.dilation,
                    st.listed);
    }
    aa_store_free(&s);
    return rc;
}

int main(int argc, char **argv)
{
    static const cli_command aamark = {{"aamark", usage}, parse, run};
    options o;
    return cli_main(&aamark, &o, argc, argv);
}
