/*
 * filter_options.c — gaussfilt's command line as pfilt spells it (docs/DESIGN.md §B), and
 * pfilt's output-size rule (filter.h).
 *
 * The options are declared once, in the table below (cli.h), which the usage is printed
 * from. gf_parse_options fills a gf_options from argv, or returns −1 with a message
 * naming the option and its bad value; 1 for -help / --help. It prints nothing and never
 * exits.
 * pfilt's -h (star patterns) is not reproduced: -h is refused by name.
 */
#include "filter/filter.h"

#include "cli/cli.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

long gf_out_size(long n_in, double div, long abs_)
{
    if (abs_ > 0) return abs_;
    double v = (double)n_in / div + 0.5;
    if (!(v < (double)RGBE_MAX_DIM + 1)) return (long)RGBE_MAX_DIM + 1;
    return (long)v;
}

/* -x / -y: "/N" (a real divisor) or a pixel count. */
static int parse_size(const cli_option *opt, char *const v[], void *vo, char err[ERRLEN])
{
    gf_options *o = vo;
    const char *s = v[0], *name = opt->name;
    double *div = name[1] == 'x' ? &o->xdiv : &o->ydiv;
    long *abs_ = name[1] == 'x' ? &o->xabs : &o->yabs;
    if (!s) {
        snprintf(err, ERRLEN, "%s: missing value (expected /N or a pixel count)", name);
        return -1;
    }
    if (s[0] == '/') {
        double d;
        if (cli_parse_double(name, s + 1, &d, err) < 0) return -1;
        if (!(d > 0)) {
            snprintf(err, ERRLEN, "%s: the divisor in '%s' must be > 0", name, s);
            return -1;
        }
        *div = d;
        *abs_ = 0;
        return 0;
    }
    if (cli_parse_int(name, s, 1, RGBE_MAX_DIM, abs_, err) < 0) return -1;
    *div = 0;
    return 0;
}

/* -e EXP: a factor, or 2^S written +S / -S (f-stops); factors multiply. */
static int parse_exposure(const cli_option *opt, char *const v[], void *vo,
                          char err[ERRLEN])
{
    gf_options *o = vo;
    double e;
    if (cli_parse_double(opt->name, v[0], &e, err) < 0) return -1;
    if (v[0][0] == '+' || v[0][0] == '-') e = pow(2.0, e);
    if (!(e > 0) || !isfinite(e) || e < 1e-30 || e > 1e30) {
        snprintf(err, ERRLEN, "-e: exposure '%s' must give a factor in (1e-30, 1e30)", v[0]);
        return -1;
    }
    o->expo *= e;
    return 0;
}

/* -h: pfilt's star patterns, refused by name. */
static int refuse_h(const cli_option *opt, char *const v[], void *vo, char err[ERRLEN])
{
    (void)opt, (void)v, (void)vo;
    snprintf(err, ERRLEN, "-h: pfilt's star patterns are not reproduced (-help prints the "
             "usage)");
    return -1;
}

#define AT(field) offsetof(gf_options, field)

static const cli_option table[] = {
    {.name = "-x", .meta = "/N|W", .kind = CLI_CALL, .n = 1, .call = parse_size,
     .flags = CLI_NODEF,
     .help = "output width: input width / N (N real, rounded), or W pixels"},
    {.name = "-y", .meta = "/N|H", .kind = CLI_CALL, .n = 1, .call = parse_size,
     .flags = CLI_NODEF,
     .help = "output height likewise (per panel with -stack K, which must divide it)"},
    {.name = "-r", .meta = "R", .kind = CLI_REAL, .at = AT(rad), .lo = 0, .hi = 1e6,
     .flags = CLI_GT | CLI_LE | CLI_NODEF,
     .help = "Gaussian exp(-rho^2/R^2), rho in output pixels (input pixels on an axis\n"
             "that is enlarged); without -r a box filter (area-weighted mean)"},
    {.name = "-e", .meta = "EXP", .kind = CLI_CALL, .n = 1, .at = AT(expo), .def = 1,
     .call = parse_exposure, .flags = CLI_MARK, .mark = AT(exp_given),
     .help = "scale pixels by EXP (+S / -S: by 2^S) and record EXPOSURE"},
    {.name = "-1", .kind = CLI_FLAG, .at = AT(onepass), .set = 1,
     .help = "one pass: no auto-exposure (the default mode never has any)"},
    {.name = "-2", .kind = CLI_FLAG, .at = AT(onepass), .set = 0, .flags = CLI_HIDDEN,
     .help = "two passes (-compat's default)"},
    {.name = "-wrap", .kind = CLI_FLAG, .at = AT(wrap), .set = 1,
     .help = "left and right edges are neighbours (360-degree seam)"},
    {.name = "-stack", .meta = "K", .kind = CLI_LONG, .at = AT(stack), .lo = 1,
     .hi = RGBE_MAX_DIM, .def = 1,
     .help = "K panels stacked vertically (2 = over-under), filtered apart"},
    {.name = "-compat", .kind = CLI_FLAG, .at = AT(compat), .set = 1,
     .help = "pfilt's arithmetic and header exactly: two-pass exposure unless -1,\n"
             "0.05-quantised kernel, asymmetric window, float sums (no -wrap/-stack;\n"
             "the seam wraps, as in pfilt, for a VIEW= -vtc ... -vh 360 header;\n"
             "-r must reach >= 0.25 input pixels; Gaussian only when reducing)"},
    {.name = "-h", .kind = CLI_CALL, .n = 0, .call = refuse_h, .flags = CLI_NODEF | CLI_HIDDEN,
     .help = "pfilt's star patterns: refused"},
    {.name = NULL}};

const cli_spec gf_spec = {
    .prog = "gaussfilt",
    .synopsis =
        "usage: gaussfilt [-x /N|W] [-y /N|H] [-r R] [-e EXP] [-1] [-wrap] [-stack K]\n"
        "                 [-compat] [in.hdr | -] > out.hdr\n"
        "       gaussfilt -help\n",
    .options = table,
    .epilog =
        "default mode: exact separable kernel, window |rho| <= 4R on each axis (omitted weight\n"
        "  <= erfc(4) = 1.5e-8 per axis), double sums, edges renormalised, photometric\n"
        "  (no auto-exposure, EXPOSURE kept), rows streamed.\n"
        "no input file, or -: the picture is read from stdin. pfilt's -h is not reproduced.\n",
    .size = sizeof(gf_options),
    .operands = CLI_OPERANDS,
};

int gf_parse_options(int argc, char *const argv[], gf_options *o, char err[ERRLEN])
{
    int i, rc = cli_parse(&gf_spec, argc, argv, o, &i, err);
    if (rc) return rc;
    if (!o->xabs) o->xdiv = o->xdiv ? o->xdiv : 1.0;
    if (!o->yabs) o->ydiv = o->ydiv ? o->ydiv : 1.0;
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
