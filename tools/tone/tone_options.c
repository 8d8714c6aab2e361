/* tone_options.c — devtone's command line (tone.h). */
#include "tone/tone.h"

#include "cli/cli.h"
#include "tone/colour.h"

#include <stdarg.h>
#include <string.h>
#include <unistd.h>

#define FLAG_HELP 1

static void note(dt_options *o, const char *fmt, ...)
{
    size_t len = strlen(o->notes);
    va_list ap;
    va_start(ap, fmt);
    if (len < sizeof o->notes) vsnprintf(o->notes + len, sizeof o->notes - len, fmt, ap);
    va_end(ap);
}

/* Reads one number argument of option `opt`; fails with a message naming both. */
static int number_arg(int argc, char *const argv[], int *i, const char *opt, double *out,
                      char err[ERRLEN])
{
    if (*i + 1 >= argc) {
        snprintf(err, ERRLEN, "%s: missing value", opt);
        return -1;
    }
    ++*i;
    return cli_parse_double(opt, argv[*i], out, err);
}

/* -g, -d, -u: a value below the minimum is taken as the default, as normtiff does. */
static int display_arg(int argc, char *const argv[], int *i, dt_options *o,
                       char err[ERRLEN])
{
    const char *a = argv[*i];
    double v;
    if (number_arg(argc, argv, i, a, &v, err) < 0) return -1;
    double *dst = a[1] == 'g' ? &o->gamma : a[1] == 'd' ? &o->ldyn : &o->lmax;
    double lo = a[1] == 'g' ? DT_MIN_GAMMA : a[1] == 'd' ? (double)DT_MIN_LDYN
                                                         : (double)DT_MIN_LMAX;
    double def = a[1] == 'g' ? DT_DEF_GAMMA : a[1] == 'd' ? DT_DEF_LDYN : DT_DEF_LMAX;
    if (v < lo) {
        note(o, "note: %s %g is below %g: using %g, as normtiff does\n", a, v, lo, def);
        v = def;
    }
    *dst = v;
    return 0;
}

static int prims_arg(int argc, char *const argv[], int *i, dt_options *o,
                     char err[ERRLEN])
{
    for (int k = 0; k < 8; k++)
        if (number_arg(argc, argv, i, "-p", &o->prims[k], err) < 0) {
            snprintf(err, ERRLEN, "-p: needs 8 numbers (xr yr xg yg xb yb xw yw); "
                     "number %d: %s", k + 1, *i < argc ? argv[*i] : "missing");
            return -1;
        }
    o->has_prims = 1;
    return colour_check_primaries(o->prims, "-p", err);
}

static int int_arg(int argc, char *const argv[], int *i, long hi, int *out,
                   char err[ERRLEN])
{
    const char *opt = argv[*i];
    long k;
    if (*i + 1 >= argc) {
        snprintf(err, ERRLEN, "%s: missing value", opt);
        return -1;
    }
    if (cli_parse_int(opt, argv[++*i], 1, hi, &k, err) < 0) return -1;
    *out = (int)k;
    return 0;
}

/* -mes442: a byte value 0…255. */
static int byte_arg(int argc, char *const argv[], int *i, int *out, char err[ERRLEN])
{
    const char *opt = argv[*i];
    long k;
    if (*i + 1 >= argc) {
        snprintf(err, ERRLEN, "%s: missing value", opt);
        return -1;
    }
    if (cli_parse_int(opt, argv[++*i], 0, 255, &k, err) < 0) return -1;
    *out = (int)k;
    return 0;
}

/* 1 when path ends in a Radiance picture's suffix (.hdr, .pic, .rgbe, .xyze; any case). */
static int looks_like_picture(const char *path)
{
    static const char *const suffix[] = {".hdr", ".pic", ".rgbe", ".xyze"};
    size_t n = strlen(path);
    for (size_t k = 0; k < sizeof suffix / sizeof suffix[0]; k++) {
        size_t m = strlen(suffix[k]);
        if (n < m) continue;
        size_t j = 0;
        while (j < m && (path[n - m + j] | 0x20) == suffix[k][j]) j++;
        if (j == m) return 1;
    }
    return 0;
}

/* The options without a value; 0 when a is none of them. */
static int plain_flag(const char *a, dt_options *o, int *seen_h)
{
    if (!strcmp(a, "-h")) {  /* normtiff assigns: earlier -s -c -l -b are undone */
        o->hcontr = o->mesopic = 1;
        o->linear = o->bw = 0;
        *seen_h = 1;
    } else if (!strcmp(a, "-s")) {
        o->hcontr = !o->hcontr;
    } else if (!strcmp(a, "-c")) {
        o->mesopic = !o->mesopic;
    } else if (!strcmp(a, "-l")) {
        o->linear = !o->linear;
    } else if (!strcmp(a, "-b")) {
        o->bw = !o->bw;
    } else if (!strcmp(a, "-z")) {
        o->lzw = 1;
    } else if (!strcmp(a, "-compat")) {
        o->compat = 1;
    } else if (!strcmp(a, "-exact")) {  /* internal: the reference for the kernel */
        o->exact = 1;
    } else if (!strcmp(a, "-portable")) {  /* internal: the kernel without AVX2 */
        o->portable = 1;
    } else if (!strcmp(a, "-w")) {
        o->weight = 1;
    } else if (!strcmp(a, "-16")) {
        o->bits16 = 1;
    } else {
        return 0;
    }
    return 1;
}

/* Option argv[*i] (and its values): 0, FLAG_HELP, or −1 with a message. */
static int one_option(int argc, char *const argv[], int *i, dt_options *o, int *seen_h,
                      char err[ERRLEN])
{
    const char *a = argv[*i];
    if (plain_flag(a, o, seen_h)) return 0;
    if (!strcmp(a, "-g") || !strcmp(a, "-d") || !strcmp(a, "-u"))
        return display_arg(argc, argv, i, o, err);
    if (!strcmp(a, "-p")) return prims_arg(argc, argv, i, o, err);
    if (!strcmp(a, "-stack")) return int_arg(argc, argv, i, 64, &o->stack, err);
    if (!strcmp(a, "-threads")) return int_arg(argc, argv, i, DT_MAX_THREADS, &o->threads, err);
    if (!strcmp(a, "-mes442")) return byte_arg(argc, argv, i, &o->mes442, err);
    if (cli_is_help(a)) return FLAG_HELP;
    snprintf(err, ERRLEN, "unknown option '%s' (devtone -help lists them)", a);
    return -1;
}

static void defaults(dt_options *o)
{
    memset(o, 0, sizeof *o);
    o->gamma = DT_DEF_GAMMA;
    o->ldyn = DT_DEF_LDYN;
    o->lmax = DT_DEF_LMAX;
    o->stack = 1;
    o->mes442 = -1;  /* not given */
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    o->threads = ncpu < 1 ? 1 : ncpu > DT_MAX_THREADS ? DT_MAX_THREADS : (int)ncpu;
}

int devtone_parse_options(int argc, char *const argv[], dt_options *o, char err[ERRLEN])
{
    defaults(o);
    int seen_h = 0, i;
    for (i = 1; i < argc && argv[i][0] == '-' && argv[i][1]; i++) {
        int rc = one_option(argc, argv, &i, o, &seen_h, err);
        if (rc) return rc;
    }
    if (seen_h && !o->hcontr)  /* normtiff says nothing; the paper used -h -s */
        note(o, "note: -s after -h turns human contrast sensitivity off "
                "(histogram adjustment with mesopic colour only)\n");
    int nfiles = argc - i;
    if (nfiles != 1 && nfiles != 2) {
        snprintf(err, ERRLEN, "expected [an input picture and] an output TIFF, got %d "
                 "file argument%s (devtone -help)", nfiles, nfiles == 1 ? "" : "s");
        return -1;
    }
    o->in = nfiles == 2 ? argv[i] : NULL;
    o->out = argv[argc - 1];
    if (looks_like_picture(o->out)) {   /* `devtone in.hdr` would overwrite the picture */
        snprintf(err, ERRLEN, "the output '%s' is named like a Radiance picture; devtone "
                 "writes a TIFF (devtone [options] in.hdr out.tif)", o->out);
        return -1;
    }
    if (o->mes442 >= 0 && !o->compat) {
        snprintf(err, ERRLEN, "-mes442 %d: a -compat option (normtiff's mesopic table)",
                 o->mes442);
        return -1;
    }
    if (o->mes442 < 0) o->mes442 = 255;  /* as the pinned wheel's normtiff */
    if (o->compat && (o->weight || o->bits16)) {
        snprintf(err, ERRLEN, "-compat reproduces normtiff: it takes neither -w nor -16");
        return -1;
    }
    return 0;
}
