/*
 * filter_options.c — gaussfilt's command line as pfilt spells it (docs/DESIGN.md §B), and
 * pfilt's output-size rule (filter.h).
 *
 * gf_parse_options fills a gf_options from argv, or returns −1 with a message naming the
 * option and its bad value; 1 for -help / --help. It prints nothing and never exits.
 * pfilt's -h (star patterns) is not reproduced: -h is refused by name.
 */
#include "filter/filter.h"

#include "cli/cli.h"

#include <math.h>
#include <string.h>

long gf_out_size(long n_in, double div, long abs_)
{
    if (abs_ > 0) return abs_;
    double v = (double)n_in / div + 0.5;
    if (!(v < (double)RGBE_MAX_DIM + 1)) return (long)RGBE_MAX_DIM + 1;
    return (long)v;
}

/* -x / -y: "/N" (a real divisor) or a pixel count. */
static int parse_size(const char *opt, const char *s, double *div, long *abs_, char *err)
{
    if (!s) {
        snprintf(err, ERRLEN, "%s: missing value (expected /N or a pixel count)", opt);
        return -1;
    }
    if (s[0] == '/') {
        double v;
        if (cli_parse_double(opt, s + 1, &v, err) < 0) return -1;
        if (!(v > 0)) {
            snprintf(err, ERRLEN, "%s: the divisor in '%s' must be > 0", opt, s);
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

static int parse_radius(const char *v, double *rad, char *err)
{
    if (cli_parse_double("-r", v, rad, err) < 0) return -1;
    if (!(*rad > 0)) {
        snprintf(err, ERRLEN, "-r: the radius must be > 0, got '%s'", v);
        return -1;
    }
    if (*rad > 1e6) {
        snprintf(err, ERRLEN, "-r: radius '%s' is absurdly large (max 1e6)", v);
        return -1;
    }
    return 0;
}

/* -e EXP: a factor, or 2^S when written +S / -S (f-stops, as pfilt reads it). */
static int parse_exposure(const char *v, gf_options *o, char *err)
{
    double e;
    if (cli_parse_double("-e", v, &e, err) < 0) return -1;
    if (v[0] == '+' || v[0] == '-') e = pow(2.0, e);
    if (!(e > 0) || !isfinite(e) || e < 1e-30 || e > 1e30) {
        snprintf(err, ERRLEN, "-e: exposure '%s' must give a factor in (1e-30, 1e30)", v);
        return -1;
    }
    o->expo *= e;
    o->exp_given = 1;
    return 0;
}

/* One option at argv[i] (its value, if any, at argv[i + 1]): the number of words it
 * took (1 or 2), 0 for help, or −1 with a message. */
static int parse_one(const char *a, const char *v, gf_options *o, char *err)
{
    if (cli_is_help(a)) return 0;
    if (!strcmp(a, "-x")) return parse_size("-x", v, &o->xdiv, &o->xabs, err) < 0 ? -1 : 2;
    if (!strcmp(a, "-y")) return parse_size("-y", v, &o->ydiv, &o->yabs, err) < 0 ? -1 : 2;
    if (!strcmp(a, "-r")) return parse_radius(v, &o->rad, err) < 0 ? -1 : 2;
    if (!strcmp(a, "-e")) return parse_exposure(v, o, err) < 0 ? -1 : 2;
    if (!strcmp(a, "-stack"))
        return cli_parse_int("-stack", v, 1, RGBE_MAX_DIM, &o->stack, err) < 0 ? -1 : 2;
    if (!strcmp(a, "-1")) o->onepass = 1;
    else if (!strcmp(a, "-2")) o->onepass = 0;
    else if (!strcmp(a, "-compat")) o->compat = 1;
    else if (!strcmp(a, "-wrap")) o->wrap = 1;
    else if (!strcmp(a, "-h")) {
        snprintf(err, ERRLEN, "-h: pfilt's star patterns are not reproduced (-help "
                                 "prints the usage)");
        return -1;
    } else {
        snprintf(err, ERRLEN, "unknown option '%s' (gaussfilt -help lists them)", a);
        return -1;
    }
    return 1;
}

int gf_parse_options(int argc, char *const argv[], gf_options *o, char err[ERRLEN])
{
    memset(o, 0, sizeof *o);
    o->expo = 1.0;
    o->stack = 1;
    o->xdiv = o->ydiv = 1.0;
    int i;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (a[0] != '-' || !a[1]) break;
        int n = parse_one(a, i + 1 < argc ? argv[i + 1] : NULL, o, err);
        if (n < 0) return -1;
        if (n == 0) return 1;
        i += n - 1;
    }
    if (argc - i > 1) {
        snprintf(err, ERRLEN, "more than one input file ('%s', '%s')", argv[i], argv[i + 1]);
        return -1;
    }
    o->input = i < argc ? argv[i] : NULL;
    if (o->compat && (o->wrap || o->stack != 1)) {
        snprintf(err, ERRLEN, "-compat reproduces pfilt, which has no %s",
                 o->wrap ? "-wrap" : "-stack");
        return -1;
    }
    return 0;
}
