/*
 * aa_options.c — aamark's and aasplat's shared command-line parts (aa.h): the grid's
 * options and the pass files (pairs of a list and its samples).
 */
#include "adaptive/aa.h"

#include "cli/cli.h"

#include <errno.h>
#include <string.h>

void aa_grid_defaults(aa_grid *g)
{
    memset(g, 0, sizeof *g);
    g->W = g->H = -1;
    g->f = 3;
    g->K = 1;
    g->ncos = 0.95;
    g->zrel = 0.1;
}

int aa_grid_option(int argc, char *const argv[], int i, aa_grid *g, char err[ERRLEN])
{
    const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
    long n;
    if (!strcmp(a, "-x") || !strcmp(a, "-y")) {
        if (cli_parse_int(a, v, 1, RGBE_MAX_DIM, &n, err) < 0) return -1;
        *(a[1] == 'x' ? &g->W : &g->H) = n;
        return 2;
    }
    if (!strcmp(a, "-f")) {
        if (cli_parse_int(a, v, 1, AA_MAX_FACTOR, &n, err) < 0) return -1;
        g->f = (int)n;
        return 2;
    }
    if (!strcmp(a, "-stack")) {
        if (cli_parse_int(a, v, 1, 64, &n, err) < 0) return -1;
        g->K = (int)n;
        return 2;
    }
    if (!strcmp(a, "-n")) {
        if (cli_parse_double(a, v, &g->ncos, err) < 0) return -1;
        if (!(g->ncos >= -1 && g->ncos <= 1)) {
            snprintf(err, ERRLEN, "-n %s: a cosine must lie in -1 .. 1", v);
            return -1;
        }
        return 2;
    }
    if (!strcmp(a, "-z")) {
        if (cli_parse_double(a, v, &g->zrel, err) < 0) return -1;
        if (!(g->zrel >= 0)) {
            snprintf(err, ERRLEN, "-z %s: a relative distance must be >= 0", v);
            return -1;
        }
        return 2;
    }
    if (!strcmp(a, "-wrap")) {
        g->wrap = 1;
        return 1;
    }
    return 0;
}

int aa_grid_check(const aa_grid *g, char err[ERRLEN])
{
    if (g->W < 0 || g->H < 0) {
        snprintf(err, ERRLEN, "%s is required (the output picture's size)",
                 g->W < 0 ? "-x W" : "-y H");
        return -1;
    }
    if (g->H % g->K) {
        snprintf(err, ERRLEN, "-stack %d does not divide -y %ld", g->K, g->H);
        return -1;
    }
    return 0;
}

int aa_load_passes(aa_store *s, const aa_grid *g, char *const files[], int n,
                   char err[ERRLEN])
{
    if (n % 2) {
        snprintf(err, ERRLEN, "'%.200s' has no sample file: passes come as pairs LIST "
                 "SAMPLES", files[n - 1]);
        return -2;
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
