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
 * -seed S), so a flat region is sampled evenly over the pixel, not at its
 * centre.
 *
 * Otherwise the criterion (aa_mark.c) on the passes given: a pixel is marked when the
 * contrast between its mean luminance and a neighbour's (8 neighbours, the seam periodic
 * with -wrap, never across a panel's edge) or among its own samples reaches -t T in the
 * encoding -e (pu: PU21; log: log10 of cd/m²), or when its first sample and a
 * neighbour's (or its own samples) differ in modifier, normal (cosine below -n COS) or
 * distance (by more than -z REL of the nearer) — a geometry edge, worth -g G thresholds
 * (-nogeom: none). -w multiplies the scores by min(1, N·cos(latitude)): toward a pole the
 * equirect projection samples 1/cos(lat) times denser across than the headset resolves,
 * and beyond acos(1/N) (70.5° for N = 3) that is more than N subpixels would add. Marks
 * grow by -d N pixels; every subpixel of a marked pixel not traced yet is listed. One line on stderr counts them. -marks prints the
 * marks instead, before growing: H lines of W digits (0 none, 1 contrast, 2 geometry).
 *
 * The options, their ranges and defaults are declared once, in aa_options.c's table
 * (aamark -help prints them). Exit status (cli.h): 0; 2 for a usage error; 1 for a
 * runtime error (a file that cannot be read, a malformed list or sample file, named with
 * its line or record).
 */
#include "adaptive/aa.h"
#include "cli/cli.h"

#include <stdlib.h>
#include <string.h>

static int parse(int argc, char **argv, void *o, char err[ERRLEN])
{
    return aa_mark_parse_options(argc, argv, o, err);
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
    aa_options *o = vo;
    (void)argc, (void)argv;
    if (o->first) return aa_first_pass(&o->g, (uint64_t)o->seed, stdout, "stdout", err);
    aa_store s;
    memset(&s, 0, sizeof s);
    int rc = aa_load_passes(&s, &o->g, o->files, o->nfiles, err);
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
    static const cli_command aamark = {&aa_mark_spec, parse, run};
    aa_options o;
    return cli_main(&aamark, &o, argc, argv);
}
