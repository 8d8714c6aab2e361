/* tone_options.c — devtone's command line (tone.h). */
#include "tone/tone.h"

#include "cli/cli.h"
#include "tone/colour.h"

#include <stdarg.h>
#include <stddef.h>
#include <string.h>
#include <unistd.h>

static void note(dt_options *o, const char *fmt, ...)
{
    size_t len = strlen(o->notes);
    va_list ap;
    va_start(ap, fmt);
    if (len < sizeof o->notes) vsnprintf(o->notes + len, sizeof o->notes - len, fmt, ap);
    va_end(ap);
}

/* -g, -d, -u: a value below the table's lo is taken as its default, as normtiff does. */
static int display_value(const cli_option *opt, char *const v[], void *vo, char err[ERRLEN])
{
    dt_options *o = vo;
    double x;
    if (cli_parse_double(opt->name, v[0], &x, err) < 0) return -1;
    if (x < opt->lo) {
        note(o, "note: %s %g is below %g: using %g, as normtiff does\n", opt->name, x, opt->lo,
             opt->def);
        x = opt->def;
    }
    *(double *)((char *)o + opt->at) = x;
    return 0;
}

/* -h: normtiff assigns: earlier -s -c -l -b are undone. */
static int human_flag(const cli_option *opt, char *const v[], void *vo, char err[ERRLEN])
{
    dt_options *o = vo;
    (void)opt, (void)v, (void)err;
    o->hcontr = o->mesopic = 1;
    o->linear = o->bw = 0;
    o->h_given = 1;
    return 0;
}

#define STR_(x) #x
#define STR(x) STR_(x)
#define AT(field) offsetof(dt_options, field)

static const cli_option table[] = {
    {.name = "-h", .kind = CLI_CALL, .n = 0, .call = human_flag, .flags = CLI_NODEF,
     .help = "human visual response: contrast sensitivity and mesopic colour"},
    {.name = "-s", .kind = CLI_TOGGLE, .at = AT(hcontr),
     .help = "toggle contrast sensitivity (so -h -s turns it off)"},
    {.name = "-c", .kind = CLI_TOGGLE, .at = AT(mesopic), .help = "toggle mesopic colour"},
    {.name = "-l", .kind = CLI_TOGGLE, .at = AT(linear), .help = "toggle linear mapping"},
    {.name = "-b", .kind = CLI_TOGGLE, .at = AT(bw),
     .help = "toggle grey (MINISBLACK) output: the input's luminance, no colour\n"
             "conversion (whatever -p)"},
    {.name = "-g", .meta = "gamma", .kind = CLI_CALL, .n = 1, .at = AT(gamma),
     .lo = DT_MIN_GAMMA, .def = DT_DEF_GAMMA, .call = display_value,
     .help = "display gamma; below " STR(DT_MIN_GAMMA) " it is taken as the default, as\n"
             "normtiff does"},
    {.name = "-d", .meta = "Ld", .kind = CLI_CALL, .n = 1, .at = AT(ldyn),
     .lo = DT_MIN_LDYN, .def = DT_DEF_LDYN, .call = display_value,
     .help = "display dynamic range Lmax/Lmin; below " STR(DT_MIN_LDYN) " it is taken as\n"
             "the default, as normtiff does"},
    {.name = "-u", .meta = "Lm", .kind = CLI_CALL, .n = 1, .at = AT(lmax),
     .lo = DT_MIN_LMAX, .def = DT_DEF_LMAX, .call = display_value,
     .help = "display maximum luminance in cd/m2; below " STR(DT_MIN_LMAX) " it is taken\n"
             "as the default, as normtiff does"},
    {.name = "-z", .kind = CLI_FLAG, .at = AT(lzw), .set = 1, .help = "LZW compression"},
    {.name = "-p", .meta = "xr yr xg yg xb yb xw yw", .kind = CLI_REAL, .at = AT(prims),
     .n = 8, .flags = CLI_NODEF | CLI_MARK, .mark = AT(has_prims),
     .help = "display primaries and white (CIE x y); also written as TIFF tags"},
    {.name = "-compat", .kind = CLI_FLAG, .at = AT(compat), .set = 1,
     .help = "normtiff's fixed-point arithmetic: 8-bit pixels equal normtiff's"},
    {.name = "-mes442", .meta = "V", .kind = CLI_INT, .at = AT(mes442), .lo = 0, .hi = 255,
     .def = 255, .flags = CLI_MARK, .mark = AT(mes442_given),
     .help = "with -compat: the mesopic weight normtiff's build gives brightness\n"
             "code 442 (undefined in C there): 255 as the pinned wheel's,\n"
             "0 as Radiance 6.0.2 built by gcc on x86-64 (make radiance)"},
    {.name = "-w", .kind = CLI_FLAG, .at = AT(weight), .set = 1,
     .help = "weight the histogram by solid angle (cos latitude) of an equirect"},
    {.name = "-stack", .meta = "K", .kind = CLI_INT, .at = AT(stack), .lo = 1, .hi = 64,
     .def = 1,
     .help = "with -w: the picture is K equirect panels stacked vertically\n"
             "(2 for an over-under stereo panorama)"},
    {.name = "-16", .kind = CLI_FLAG, .at = AT(bits16), .set = 1,
     .help = "16-bit samples (default mode only)"},
    {.name = "-threads", .meta = "N", .kind = CLI_INT, .at = AT(threads), .lo = 1,
     .hi = DT_MAX_THREADS, .flags = CLI_NODEF,
     .help = "worker threads (default: the online CPUs, at most " STR(DT_MAX_THREADS) ");\n"
             "the output does not depend on N"},
    {.name = "-exact", .kind = CLI_FLAG, .at = AT(exact), .set = 1, .flags = CLI_HIDDEN,
     .help = "internal: double precision and libm per pixel (the kernel's reference)"},
    {.name = "-portable", .kind = CLI_FLAG, .at = AT(portable), .set = 1,
     .flags = CLI_HIDDEN, .help = "internal: the kernel without AVX2"},
    {.name = NULL}};

const cli_spec dt_spec = {
    .prog = "devtone",
    .synopsis =
        "usage: devtone [-h] [-s] [-c] [-l] [-b] [-g gamma] [-d Ld] [-u Lm] [-z]\n"
        "               [-p xr yr xg yg xb yb xw yw] [-compat [-mes442 V]] [-w] [-stack K] [-16]\n"
        "               [-threads N]\n"
        "               [in.hdr|-] out.tif\n"
        "       devtone -help\n",
    .options = table,
    .epilog =
        "Input: RGBE (luminance 179 lm/W x Y / EXPOSURE) or XYZE (Y / EXPOSURE, in cd/m2,\n"
        "as ra_xyze writes it); PRIMARIES= in the header gives the input's colour space.\n"
        "Without in.hdr (or with -) the picture is read from stdin.\n",
    .size = sizeof(dt_options),
    .operands = CLI_OPERANDS,
};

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

int devtone_parse_options(int argc, char *const argv[], dt_options *o, char err[ERRLEN])
{
    int i, rc = cli_parse(&dt_spec, argc, argv, o, &i, err);
    if (rc) return rc;
    if (o->has_prims && colour_check_primaries(o->prims, "-p", err) < 0) return -1;
    if (!o->threads) {
        long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
        o->threads = ncpu < 1 ? 1 : ncpu > DT_MAX_THREADS ? DT_MAX_THREADS : (int)ncpu;
    }
    if (o->h_given && !o->hcontr)  /* normtiff says nothing; the paper used -h -s */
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
    if (o->mes442_given && !o->compat) {
        snprintf(err, ERRLEN, "-mes442 %d: a -compat option (normtiff's mesopic table)",
                 o->mes442);
        return -1;
    }
    if (o->compat && (o->weight || o->bits16)) {
        snprintf(err, ERRLEN, "-compat reproduces normtiff: it takes neither -w nor -16");
        return -1;
    }
    return 0;
}
