/*
 * eqray_options.c — eqrays' command line (eqray.h): each option and its value checked, then
 * the combinations (picture size, -rows inside it, the eye offset's sign, single-precision
 * origins far from the scene origin, what -compat and -m do not have).
 *
 * eqray_parse_options returns 0, 1 for -help / --help, or −1 with a message naming the
 * option and its bad value; it prints nothing and never exits.
 */
#include "rays/eqray.h"

#include "cli/cli.h"

#include <math.h>
#include <string.h>

/* Options of one or more numbers; the words taken, or −1. */
static int parse_numbers(const char *a, char *const v[3], eqray_options *o, char *err)
{
    long n;
    if (!strcmp(a, "-x") || !strcmp(a, "-y")) {
        if (cli_parse_int(a, v[0], 2, RGBE_MAX_DIM, &n, err) < 0) return -1;
        if (a[1] == 'x') o->width = n;
        else o->height = n;
        return 2;
    }
    if (!strcmp(a, "-vp")) {
        if (cli_parse_double("-vp (X)", v[0], &o->vp[0], err) < 0 ||
            cli_parse_double("-vp (Y)", v[1], &o->vp[1], err) < 0 ||
            cli_parse_double("-vp (Z)", v[2], &o->vp[2], err) < 0)
            return -1;
        return 4;
    }
    if (!strcmp(a, "-az")) {
        if (cli_parse_double(a, v[0], &o->az_deg, err) < 0) return -1;
        if (!(o->az_deg >= -360 && o->az_deg <= 360)) {
            snprintf(err, ERRLEN, "-az: azimuth %s is out of range (-360..360 "
                     "degrees)", v[0]);
            return -1;
        }
        return 2;
    }
    if (!strcmp(a, "-ipd") || !strcmp(a, "-ex") || !strcmp(a, "-ez")) {
        double *dst = a[1] == 'i' ? &o->ipd : a[2] == 'x' ? &o->ex : &o->ez;
        return cli_parse_double(a, v[0], dst, err) < 0 ? -1 : 2;
    }
    if (!strcmp(a, "-j")) {
        if (cli_parse_double(a, v[0], &o->jitter, err) < 0) return -1;
        if (!(o->jitter >= 0 && o->jitter <= EQRAY_MAX_JITTER)) {
            snprintf(err, ERRLEN, "-j: jitter box width %s is out of range "
                     "(0..%g pixels)", v[0], EQRAY_MAX_JITTER);
            return -1;
        }
        return 2;
    }
    if (!strcmp(a, "-seed")) {
        if (cli_parse_int(a, v[0], 0, 0x7fffffffL, &n, err) < 0) return -1;
        o->seed = (uint64_t)n;
        o->seed_set = 1;
        return 2;
    }
    return 0;
}

/* Options of ranges and flags; the words taken, or −1 (an unknown word included). */
static int parse_other(const char *a, char *const v[3], eqray_options *o, char *err)
{
    if (!strcmp(a, "-rows")) {
        if (cli_parse_int("-rows (Y0)", v[0], 0, RGBE_MAX_DIM, &o->row0, err) < 0 ||
            cli_parse_int("-rows (Y1)", v[1], 0, RGBE_MAX_DIM, &o->row1, err) < 0)
            return -1;
        o->rows_set = 1;
        return 3;
    }
    if (!strcmp(a, "-pole")) {
        if (cli_parse_double("-pole (A0)", v[0], &o->pole0, err) < 0 ||
            cli_parse_double("-pole (A1)", v[1], &o->pole1, err) < 0)
            return -1;
        if (!(o->pole0 >= 0 && o->pole0 < o->pole1 && o->pole1 <= 90)) {
            snprintf(err, ERRLEN, "-pole: latitudes %s %s must satisfy "
                     "0 <= A0 < A1 <= 90 (degrees)", v[0], v[1]);
            return -1;
        }
        o->pole = 1;
        return 3;
    }
    if (!strcmp(a, "-list")) {
        if (!v[0]) {
            snprintf(err, ERRLEN, "-list: missing value (a file of \"row col\" lines)");
            return -1;
        }
        o->list = v[0];
        return 2;
    }
    if (!strcmp(a, "-m")) o->mono = 1;
    else if (!strcmp(a, "-fa")) o->format = EQRAY_ASCII;
    else if (!strcmp(a, "-ff")) o->format = EQRAY_FLOAT;
    else if (!strcmp(a, "-fd")) o->format = EQRAY_DOUBLE;
    else if (!strcmp(a, "-compat")) o->compat = 1;
    else {
        snprintf(err, ERRLEN, "unknown option or argument '%.100s'", a);
        return -1;
    }
    return 1;
}

/* The picture's size and the -rows range. */
static int check_size(eqray_options *o, char *err)
{
    if (o->width < 0 || o->height < 0) {
        snprintf(err, ERRLEN, "%s is required (picture size)",
                 o->width < 0 ? "-x W" : "-y H");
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
        o->row0 = 0;
        o->row1 = o->height;
    } else if (!(o->row0 < o->row1 && o->row1 <= o->height)) {
        snprintf(err, ERRLEN, "-rows %ld %ld: outside the picture (need "
                 "0 <= Y0 < Y1 <= %ld)", o->row0, o->row1, o->height);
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
    memset(o, 0, sizeof *o);
    o->ipd = 0.06;
    o->format = EQRAY_FLOAT;
    o->width = o->height = -1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) return 1;
        char *const v[3] = {i + 1 < argc ? argv[i + 1] : NULL,
                            i + 2 < argc ? argv[i + 2] : NULL,
                            i + 3 < argc ? argv[i + 3] : NULL};
        int n = parse_numbers(a, v, o, err);
        if (n == 0) n = parse_other(a, v, o, err);
        if (n < 0) return -1;
        i += n - 1;
    }
    return check_size(o, err) < 0 || check_eyes(o, err) < 0 ? -1 : 0;
}
