/*
 * eqray_options.c — eqrays' command line (eqray.h): each option and its value checked, then
 * the combinations (picture size, -rows inside it, the eye offset's sign, single-precision
 * origins far from the scene origin, what -compat and -m do not have).
 *
 * The options are declared once, in the table below (cli.h: name, value, range, default,
 * help), which the usage is printed from. eqray_parse_options returns 0, 1 for -help /
 * --help, or −1 with a message naming the option and its bad value; it prints nothing
 * and never exits.
 */
#include "rays/eqray.h"

#include "cli/cli.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#define AT(field) offsetof(eqray_options, field)

static const cli_option table[] = {
    {.name = "-x", .meta = "W", .kind = CLI_LONG, .at = AT(width), .lo = 2,
     .hi = RGBE_MAX_DIM, .flags = CLI_NODEF, .help = "picture width (required)"},
    {.name = "-y", .meta = "H", .kind = CLI_LONG, .at = AT(height), .lo = 2,
     .hi = RGBE_MAX_DIM, .flags = CLI_NODEF,
     .help = "picture height (required); stereo is over-under, left eye on top, so\n"
             "H must be even unless -m"},
    {.name = "-m", .kind = CLI_FLAG, .at = AT(mono), .set = 1,
     .help = "mono: one panorama, no eye offset"},
    {.name = "-vp", .meta = "X Y Z", .kind = CLI_REAL, .at = AT(vp), .n = 3, .def = 0,
     .help = "neck rotation origin"},
    {.name = "-az", .meta = "A", .kind = CLI_REAL, .at = AT(az_deg), .lo = -360, .hi = 360,
     .flags = CLI_GE | CLI_LE, .def = 0,
     .help = "the centre column faces azimuth A degrees from +X, counter-\n"
             "clockwise seen from above"},
    {.name = "-ipd", .meta = "D", .kind = CLI_REAL, .at = AT(ipd), .def = 0.06,
     .help = "interpupillary distance (>= 0)"},
    {.name = "-ex", .meta = "D", .kind = CLI_REAL, .at = AT(ex), .def = 0,
     .help = "eye offset forward from the neck origin"},
    {.name = "-ez", .meta = "D", .kind = CLI_REAL, .at = AT(ez), .def = 0,
     .help = "eye offset up from the neck origin"},
    {.name = "-j", .meta = "P", .kind = CLI_REAL, .at = AT(jitter), .lo = 0,
     .hi = EQRAY_MAX_JITTER, .flags = CLI_GE | CLI_LE, .def = 0,
     .help = "jitter: a uniform box P pixels wide around each pixel centre"},
    {.name = "-seed", .meta = "S", .kind = CLI_LONG, .at = AT(seed_arg), .lo = 0,
     .hi = 0x7fffffffL, .def = 0, .flags = CLI_MARK, .mark = AT(seed_set),
     .help = "the jitter's seed"},
    {.name = "-rows", .meta = "Y0 Y1", .kind = CLI_LONG, .at = AT(rows), .n = 2, .lo = 0,
     .hi = RGBE_MAX_DIM, .flags = CLI_NODEF | CLI_MARK, .mark = AT(rows_set),
     .help = "only rows Y0 .. Y1-1 (tiles give exactly the whole picture's rays)"},
    {.name = "-pole", .meta = "A0 A1", .kind = CLI_REAL, .at = AT(pole_deg), .n = 2,
     .lo = 0, .hi = 90, .flags = CLI_GE | CLI_LE | CLI_NODEF | CLI_MARK, .mark = AT(pole),
     .help = "fade the eye offset from full at |latitude| <= A0 to 0 at >= A1 deg"},
    {.name = "-list", .meta = "FILE", .kind = CLI_WORD, .at = AT(list),
     .help = "only the pixels FILE lists (\"row col\" lines, strictly increasing\n"
             "row by row): each the same ray as in the whole picture"},
    {.name = "-fa", .kind = CLI_FLAG, .at = AT(format), .set = EQRAY_ASCII,
     .def = EQRAY_FLOAT, .help = "text rays (%.9g)"},
    {.name = "-ff", .kind = CLI_FLAG, .at = AT(format), .set = EQRAY_FLOAT,
     .def = EQRAY_FLOAT, .help = "native floats (the default)"},
    {.name = "-fd", .kind = CLI_FLAG, .at = AT(format), .set = EQRAY_DOUBLE,
     .def = EQRAY_FLOAT, .help = "doubles"},
    {.name = "-compat", .kind = CLI_FLAG, .at = AT(compat), .set = 1,
     .help = "exactly cnt H W | rcalc -f view360stereo.cal (with -j: the paper's\n"
             "jitter; with -m: view360mono.cal; with -pole: its EY times the\n"
             "fade); no -seed"},
    {.name = NULL}};

const cli_spec eqray_spec = {
    .prog = "eqrays",
    .synopsis =
        "usage: eqrays -x W -y H [-m] [-vp X Y Z] [-az A] [-ipd D] [-ex D] [-ez D] [-j P]\n"
        "              [-seed S] [-rows Y0 Y1] [-pole A0 A1] [-list FILE] [-fa|-ff|-fd]\n"
        "              [-compat] > rays\n"
        "       eqrays -help\n"
        "One ray per pixel of a 360-degree equirectangular picture, rows top to bottom, as\n"
        "\"xorg yorg zorg xdir ydir zdir\" for rtrace (Z up, centre facing +X, seam at -X).\n",
    .options = table,
    .size = sizeof(eqray_options),
    .operands = CLI_NO_OPERANDS,
};

/* The picture's size and the -rows range. */
static int check_size(eqray_options *o, char *err)
{
    if (o->width < 1 || o->height < 1) {
        snprintf(err, ERRLEN, "%s is required (picture size)",
                 o->width < 1 ? "-x W" : "-y H");
        return -1;
    }
    if ((long long)o->width * o->height > RGBE_MAX_PIXELS) {
        snprintf(err, ERRLEN, "-x %ld -y %ld: %lld rays is absurd (at most %lld)",
                 o->width, o->height, (long long)o->width * o->height,
                 (long long)RGBE_MAX_PIXELS);
        return -1;
    }
    if (!o->mono && o->height % 2) {
        snprintf(err, ERRLEN, "-y %ld: a stereo (over-under) picture needs an even "
                 "height (or -m for mono)", o->height);
        return -1;
    }
    if (!o->rows_set) {
        o->rows[0] = 0;
        o->rows[1] = o->height;
    } else if (!(o->rows[0] < o->rows[1] && o->rows[1] <= o->height)) {
        snprintf(err, ERRLEN, "-rows %ld %ld: outside the picture (need "
                 "0 <= Y0 < Y1 <= %ld)", o->rows[0], o->rows[1], o->height);
        return -1;
    }
    return 0;
}

/* The eye offset, the precision of the origins, and what -compat and -m lack. */
static int check_eyes(const eqray_options *o, char *err)
{
    if (!(o->ipd >= 0)) {
        snprintf(err, ERRLEN, "-ipd %g: the interpupillary distance must be >= 0 (a "
                 "negative one would swap the eyes: the top half is the left eye)", o->ipd);
        return -1;
    }
    if (o->format == EQRAY_FLOAT && !o->mono && o->ipd > 0) {
        /* single-precision origins: their spacing far from the scene origin must stay well
         * below the eye offset, or the two eyes' rays start from quantised points */
        double r = fabs(o->vp[0]) + fabs(o->vp[1]) + fabs(o->vp[2]) + fabs(o->ex) +
                   fabs(o->ez) + 0.5 * o->ipd;
        double spacing = r * 0x1p-23;
        if (spacing > 0.1 * 0.5 * o->ipd) {
            snprintf(err, ERRLEN, "-vp %g %g %g: single-precision rays (-ff) this far "
                     "from the origin are spaced %.3g apart, more than 10%% of the eye offset "
                     "%g (use -fd, or move the scene nearer the origin)", o->vp[0], o->vp[1],
                     o->vp[2], spacing, 0.5 * o->ipd);
            return -1;
        }
    }
    const char *why = NULL;
    if (o->compat && o->seed_set)
        why = "-seed: not available with -compat (the cal's rand() jitter has no seed)";
    else if (o->mono && o->pole)
        why = "-pole: a mono picture has no eye offset to fade";
    if (why) {
        snprintf(err, ERRLEN, "%s", why);
        return -1;
    }
    return 0;
}

int eqray_parse_options(int argc, char *const argv[], eqray_options *o,
                        char err[ERRLEN])
{
    int first, rc = cli_parse(&eqray_spec, argc, argv, o, &first, err);
    if (rc) return rc;
    o->seed = (uint64_t)o->seed_arg;
    if (o->pole && !(o->pole_deg[0] < o->pole_deg[1])) {
        snprintf(err, ERRLEN, "-pole: latitudes %g %g must satisfy 0 <= A0 < A1 <= 90 "
                 "(degrees)", o->pole_deg[0], o->pole_deg[1]);
        return -1;
    }
    return check_size(o, err) < 0 || check_eyes(o, err) < 0 ? -1 : 0;
}
