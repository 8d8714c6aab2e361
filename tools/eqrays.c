/* eqrays — stereo (or mono) 360° equirectangular rays for rtrace.
 *
 *   eqrays -x W -y H [-m] [-vp X Y Z] [-ipd D] [-ex D] [-ez D] [-j P] [-seed S]
 *          [-rows Y0 Y1] [-pole A0 A1] [-fa | -ff | -fd] [-compat]
 *
 * One ray per pixel, in rtrace's pixel order (rows top to bottom, columns left to
 * right), each ray "xorg yorg zorg xdir ydir zdir": text (-fa, %.9g tab-separated, one
 * ray a line, as rcalc prints), or binary native floats (-ff, the default) or doubles
 * (-fd) for rtrace's float / double ray input (`rtrace -ffc` / `-fdc`: the first letter
 * after -f is the input format). A ray stream has no header, so no command line is
 * recorded in it.
 *
 * Geometry (RADIANCE_SPEC.md §D, view360stereo.cal's conventions): Z up, the image
 * centre faces +X, the seam is at −X; azimuth az = 2π·px/W with px = (W−1)/2 − col;
 * direction d = (cos az·cos alt, sin az·cos alt, sin alt). Stereo pictures are
 * over-under, left eye on top; each half is a full −90…+90° panorama. The eye sits at
 * origin = vp + EX·d + EY·(−sin az, cos az, 0) + EZ·(−cos az·sin alt, −sin az·sin alt,
 * cos alt), EY = +IPD/2 for the left eye, −IPD/2 for the right one.
 *
 * Default mode (radpano's): rows 0…H/2−1 are the left eye, rows H/2…H−1 the right eye;
 * in each eye's band of h rows, py = h − ½ − (row within band) + jitter and
 * alt = (py/h − ½)·π. Jitter is a uniform box of width P pixels around the pixel
 * centre (rpict's -pj meaning); a sample jittered beyond a pole is reflected back into
 * its own band at the same azimuth (never to the other pole, never into the other eye);
 * azimuth jitter simply wraps around the seam. The jitter of pixel (row, col) is a hash
 * of (seed, row, col): any split into -rows tiles gives exactly the whole picture's rays.
 * -pole A0 A1 fades the eye offset EY smoothly (smoothstep) from full at |latitude|
 * ≤ A0° to 0 at ≥ A1°.
 *
 * -compat: exactly `cnt H W | rcalc -f view360stereo.cal -e "XD:W;YD:H;X:..;..."`
 * (its arithmetic, operation by operation, including its defect: row H/2 is rendered
 * from the left eye, since the cal tests row − H/2 > 0); with -j P the paper's jitter
 * (cal/view360stereo_jitter.cal with J = P/2; P = 1.2 is the paper's ±0.6): px and py
 * get J·(1 − 2·rand(3.5381·recno + 17.385)) and J·(1 − 2·rand(−1.568·recno + 4.2874))
 * with rcalc's chaotic rand() and recno = row·W + col + 1, and py still passes through
 * frac(), so the first rows of each half can wrap to the opposite pole. -m -compat is
 * cal/view360mono.cal (alt = (py/H − ½)·π, no frac, no IPD).
 *
 * Errors: `eqrays: message` on stderr; bad arguments exit 2 before anything is written.
 */
#include "cli.h"
#include "rgbe.h"

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define PROG "eqrays"
#define RCALC_PI 3.14159265358979323846   /* rcalc's PI */
#define MAX_JITTER 2.0                    /* -j P: box width, pixels */

enum { OUT_ASCII, OUT_FLOAT, OUT_DOUBLE };

typedef struct {
    long   width, height;      /* -x, -y (required) */
    int    mono;               /* -m */
    double vp[3];              /* -vp: neck rotation origin */
    double ipd, ex, ez;        /* -ipd, -ex, -ez */
    double jitter;             /* -j P, box width in pixels */
    uint64_t seed;             /* -seed */
    int    seed_set;
    long   row0, row1;         /* -rows Y0 Y1: rows Y0 … Y1−1 */
    int    rows_set;
    int    pole;               /* -pole given */
    double pole0, pole1;       /* degrees */
    int    format;             /* -fa / -ff / -fd */
    int    compat;             /* -compat */
} options;

static const char usage[] =
    "usage: eqrays -x W -y H [-m] [-vp X Y Z] [-ipd D] [-ex D] [-ez D] [-j P] [-seed S]\n"
    "              [-rows Y0 Y1] [-pole A0 A1] [-fa|-ff|-fd] [-compat]\n";

/* ------------------------------------------------------------ jitter sources */

/* rcalc's rand(x) (RADIANCE_SPEC.md §D), in double, step by step. */
static double rcalc_rand(double x)
{
    double x2 = x * x;
    double g = 1.0 / (1.0 + x2);
    g = g + 2.71828182845904;
    x = x * g;
    x = x + (0.785398163397447 - floor(x));  /* this grouping, checked against rcalc */
    x = 1e5 / x;
    return x - floor(x);
}

/* A 64-bit finaliser (splitmix64's): a bijection that mixes every input bit. */
static uint64_t mix64(uint64_t z)
{
    z ^= z >> 30;
    z *= 0xbf58476d1ce4e5b9ULL;
    z ^= z >> 27;
    z *= 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return z;
}

/* Counter-based uniform number in [0, 1) for (seed, row, col, axis): no state, so the
 * value of a pixel does not depend on which other pixels were generated before it. */
static double hash_uniform(uint64_t seed, long row, long col, unsigned axis)
{
    uint64_t k = ((uint64_t)row << 22) ^ (uint64_t)col;  /* row, col < 2^21 */
    uint64_t h = mix64(seed * 0x9e3779b97f4a7c15ULL + axis + 1);
    h = mix64(h ^ mix64(k + 0x632be59bd9b4e019ULL));
    return (double)(h >> 11) * (1.0 / 9007199254740992.0);  /* 2^-53 */
}

/* --------------------------------------------------------------- the rays */

typedef struct {
    double org[3], dir[3];
} ray;

/* smoothstep fade of the eye offset between |latitude| a0 and a1 (degrees) */
static double pole_fade(const options *o, double alt)
{
    double lat = fabs(alt) * (180.0 / RCALC_PI);
    if (lat <= o->pole0) return 1.0;
    if (lat >= o->pole1) return 0.0;
    double t = (lat - o->pole0) / (o->pole1 - o->pole0);
    return 1.0 - t * t * (3.0 - 2.0 * t);
}

/* Pixel position of (row, col) in pixels, jittered: px from the picture centre
 * (azimuth), py from the bottom of the band (altitude). Then the angles. */
static void pixel_angles(const options *o, long row, long col, double *az, double *alt)
{
    const double XD = (double)o->width;
    const double c = (double)col, rr = (double)row;
    if (o->compat) {  /* the cal files' expressions, operation by operation */
        const double YD = (double)o->height;
        double px = (XD - 1) / 2 - c;
        double py = YD - .5 - rr;
        if (o->jitter > 0) {
            double J = o->jitter / 2;
            double recno = rr * XD + c + 1;  /* exact: < 2^53 */
            double a = 3.5381 * recno;
            a = a + 17.385;
            double b = -1.568 * recno;
            b = b + 4.2874;
            px = px + J * (1 - 2 * rcalc_rand(a));
            py = py + J * (1 - 2 * rcalc_rand(b));
        }
        if (o->mono) {
            *alt = (py / YD - 0.5) * RCALC_PI;
        } else {
            double q = py / (YD / 2);
            *alt = ((q - floor(q)) - 0.5) * RCALC_PI;
        }
        *az = 2 * RCALC_PI / XD * px;
        return;
    }
    /* default: each eye's band of h rows is its own full panorama */
    long band = o->mono ? o->height : o->height / 2;
    double h = (double)band;
    double px = (XD - 1) / 2 - c;
    double py = h - 0.5 - (double)(row % band);
    if (o->jitter > 0) {
        px += o->jitter * (hash_uniform(o->seed, row, col, 0) - 0.5);
        py += o->jitter * (hash_uniform(o->seed, row, col, 1) - 0.5);
        if (py > h) py = 2 * h - py;   /* beyond the zenith: back into this band */
        if (py < 0) py = -py;          /* beyond the nadir */
    }
    *alt = (py / h - 0.5) * RCALC_PI;
    *az = 2 * RCALC_PI / XD * px;
}

/* The eye's sideways offset EY of a row (stereo): +IPD/2 left eye, −IPD/2 right eye. */
static double eye_offset(const options *o, long row, double alt)
{
    if (o->mono) return 0;
    double rr = (double)row, YD = (double)o->height;
    if (o->compat)  /* the cal's test: row H/2 still gets the left eye */
        return (rr - YD / 2 > 0) ? -0.5 * o->ipd : 0.5 * o->ipd;
    double ey = (row >= o->height / 2 ? -0.5 : 0.5) * o->ipd;
    if (o->pole) ey *= pole_fade(o, alt);
    return ey;
}

/* Origin and direction from the angles' sines and cosines, in the cal's order. */
static void assemble(const options *o, double saz, double caz, double salt, double calt,
                     double EY, ray *r)
{
    const double EX = o->ex, EZ = o->ez;
    double xdir = caz * calt, ydir = saz * calt, zdir = salt;
    if (o->mono) {
        r->org[0] = o->vp[0] + xdir * EX - caz * salt * EZ;
        r->org[1] = o->vp[1] + ydir * EX - saz * salt * EZ;
        r->org[2] = o->vp[2] + zdir * EX + calt * EZ;
    } else {
        r->org[0] = o->vp[0] + xdir * EX - saz * EY - caz * salt * EZ;
        r->org[1] = o->vp[1] + ydir * EX + caz * EY - saz * salt * EZ;
        r->org[2] = o->vp[2] + zdir * EX + 0 * EY + calt * EZ;
    }
    r->dir[0] = xdir;
    r->dir[1] = ydir;
    r->dir[2] = zdir;
}

/* Without jitter, azimuth depends on the column only and altitude on the row only:
 * their sines and cosines are computed once (same values, so still exact). */
typedef struct {
    double *saz, *caz;   /* per column, when not jittered */
} trig_cache;

static void make_row(const options *o, const trig_cache *tc, long row, ray *rays)
{
    if (o->jitter > 0) {
        for (long col = 0; col < o->width; col++) {
            double az, alt;
            pixel_angles(o, row, col, &az, &alt);
            assemble(o, sin(az), cos(az), sin(alt), cos(alt), eye_offset(o, row, alt),
                     &rays[col]);
        }
        return;
    }
    double az, alt;
    pixel_angles(o, row, 0, &az, &alt);
    double salt = sin(alt), calt = cos(alt), EY = eye_offset(o, row, alt);
    for (long col = 0; col < o->width; col++)
        assemble(o, tc->saz[col], tc->caz[col], salt, calt, EY, &rays[col]);
}

/* ----------------------------------------------------------- command line */

static int parse_num(const char *opt, const char *s, double *v, char *err)
{
    return cli_parse_double(opt, s, v, err);
}

/* 0 on success; −1 with a message in err */
static int parse_options(int argc, char **argv, options *o, char *err)
{
    memset(o, 0, sizeof *o);
    o->ipd = 0.06;
    o->format = OUT_FLOAT;
    o->width = o->height = -1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v1 = i + 1 < argc ? argv[i + 1] : NULL;
        const char *v2 = i + 2 < argc ? argv[i + 2] : NULL;
        const char *v3 = i + 3 < argc ? argv[i + 3] : NULL;
        long n;
        if (!strcmp(a, "-x") || !strcmp(a, "-y")) {
            if (cli_parse_int(a, v1, 2, RGBE_MAX_DIM, &n, err) < 0) return -1;
            if (a[1] == 'x') o->width = n;
            else o->height = n;
            i += 1;
        } else if (!strcmp(a, "-m")) {
            o->mono = 1;
        } else if (!strcmp(a, "-vp")) {
            if (parse_num("-vp (X)", v1, &o->vp[0], err) < 0 ||
                parse_num("-vp (Y)", v2, &o->vp[1], err) < 0 ||
                parse_num("-vp (Z)", v3, &o->vp[2], err) < 0)
                return -1;
            i += 3;
        } else if (!strcmp(a, "-ipd") || !strcmp(a, "-ex") || !strcmp(a, "-ez")) {
            double *dst = a[1] == 'i' ? &o->ipd : a[2] == 'x' ? &o->ex : &o->ez;
            if (parse_num(a, v1, dst, err) < 0) return -1;
            i += 1;
        } else if (!strcmp(a, "-j")) {
            if (parse_num(a, v1, &o->jitter, err) < 0) return -1;
            if (!(o->jitter >= 0 && o->jitter <= MAX_JITTER)) {
                snprintf(err, RGBE_ERRLEN, "-j: jitter box width %s is out of range "
                         "(0..%g pixels)", v1, MAX_JITTER);
                return -1;
            }
            i += 1;
        } else if (!strcmp(a, "-seed")) {
            if (cli_parse_int(a, v1, 0, 0x7fffffffL, &n, err) < 0) return -1;
            o->seed = (uint64_t)n;
            o->seed_set = 1;
            i += 1;
        } else if (!strcmp(a, "-rows")) {
            if (cli_parse_int("-rows (Y0)", v1, 0, RGBE_MAX_DIM, &o->row0, err) < 0 ||
                cli_parse_int("-rows (Y1)", v2, 0, RGBE_MAX_DIM, &o->row1, err) < 0)
                return -1;
            o->rows_set = 1;
            i += 2;
        } else if (!strcmp(a, "-pole")) {
            if (parse_num("-pole (A0)", v1, &o->pole0, err) < 0 ||
                parse_num("-pole (A1)", v2, &o->pole1, err) < 0)
                return -1;
            if (!(o->pole0 >= 0 && o->pole0 < o->pole1 && o->pole1 <= 90)) {
                snprintf(err, RGBE_ERRLEN, "-pole: latitudes %s %s must satisfy "
                         "0 <= A0 < A1 <= 90 (degrees)", v1, v2);
                return -1;
            }
            o->pole = 1;
            i += 2;
        } else if (!strcmp(a, "-fa")) {
            o->format = OUT_ASCII;
        } else if (!strcmp(a, "-ff")) {
            o->format = OUT_FLOAT;
        } else if (!strcmp(a, "-fd")) {
            o->format = OUT_DOUBLE;
        } else if (!strcmp(a, "-compat")) {
            o->compat = 1;
        } else {
            snprintf(err, RGBE_ERRLEN, "unknown option or argument '%.100s'", a);
            return -1;
        }
    }
    if (o->width < 0 || o->height < 0) {
        snprintf(err, RGBE_ERRLEN, "%s is required (picture size)",
                 o->width < 0 ? "-x W" : "-y H");
        return -1;
    }
    if ((long long)o->width * o->height > RGBE_MAX_PIXELS) {
        snprintf(err, RGBE_ERRLEN, "-x %ld -y %ld: %lld rays is absurd (at most %lld)",
                 o->width, o->height, (long long)o->width * o->height,
                 (long long)RGBE_MAX_PIXELS);
        return -1;
    }
    if (!o->mono && o->height % 2) {
        snprintf(err, RGBE_ERRLEN, "-y %ld: a stereo (over-under) picture needs an even "
                 "height (or -m for mono)", o->height);
        return -1;
    }
    if (o->rows_set) {
        if (!(o->row0 < o->row1 && o->row1 <= o->height)) {
            snprintf(err, RGBE_ERRLEN, "-rows %ld %ld: outside the picture (need "
                     "0 <= Y0 < Y1 <= %ld)", o->row0, o->row1, o->height);
            return -1;
        }
    } else {
        o->row0 = 0;
        o->row1 = o->height;
    }
    if (!(o->ipd >= 0)) {
        snprintf(err, RGBE_ERRLEN, "-ipd %g: the interpupillary distance must be >= 0 (a "
                 "negative one would swap the eyes: the top half is the left eye)", o->ipd);
        return -1;
    }
    if (o->format == OUT_FLOAT && !o->mono && o->ipd > 0) {
        /* single-precision origins: their spacing far from the scene origin must stay well
         * below the eye offset, or the two eyes' rays start from quantised points */
        double r = fabs(o->vp[0]) + fabs(o->vp[1]) + fabs(o->vp[2]) + fabs(o->ex) +
                   fabs(o->ez) + 0.5 * o->ipd;
        double spacing = r * 0x1p-23;
        if (spacing > 0.1 * 0.5 * o->ipd) {
            snprintf(err, RGBE_ERRLEN, "-vp %g %g %g: single-precision rays (-ff) this far from "
                     "the origin are spaced %.3g apart, more than 10%% of the eye offset %g "
                     "(use -fd, or move the scene nearer the origin)", o->vp[0], o->vp[1],
                     o->vp[2], spacing, 0.5 * o->ipd);
            return -1;
        }
    }
    if (o->compat && o->pole) {
        snprintf(err, RGBE_ERRLEN, "-pole: not available with -compat (the cal files "
                 "have no pole merge)");
        return -1;
    }
    if (o->compat && o->seed_set) {
        snprintf(err, RGBE_ERRLEN, "-seed: not available with -compat (the cal's rand() "
                 "jitter has no seed)");
        return -1;
    }
    if (o->mono && o->pole) {
        snprintf(err, RGBE_ERRLEN, "-pole: a mono picture has no eye offset to fade");
        return -1;
    }
    return 0;
}

/* --------------------------------------------------------------- output */

static int write_row(FILE *out, int format, const ray *rays, long n, void *buf)
{
    if (format == OUT_ASCII) {
        for (long i = 0; i < n; i++) {
            const ray *r = &rays[i];
            if (fprintf(out, "%.9g\t%.9g\t%.9g\t%.9g\t%.9g\t%.9g\n", r->org[0], r->org[1],
                        r->org[2], r->dir[0], r->dir[1], r->dir[2]) < 0)
                return -1;
        }
        return 0;
    }
    if (format == OUT_FLOAT) {
        float *f = buf;
        for (long i = 0; i < n; i++)
            for (int k = 0; k < 3; k++) {
                f[6 * i + k] = (float)rays[i].org[k];
                f[6 * i + 3 + k] = (float)rays[i].dir[k];
            }
        return fwrite(f, sizeof *f * 6, (size_t)n, out) == (size_t)n ? 0 : -1;
    }
    double *d = buf;
    for (long i = 0; i < n; i++)
        for (int k = 0; k < 3; k++) {
            d[6 * i + k] = rays[i].org[k];
            d[6 * i + 3 + k] = rays[i].dir[k];
        }
    return fwrite(d, sizeof *d * 6, (size_t)n, out) == (size_t)n ? 0 : -1;
}

int main(int argc, char **argv)
{
    options o;
    char err[RGBE_ERRLEN];
    if (parse_options(argc, argv, &o, err) < 0) {
        fprintf(stderr, PROG ": %s\n%s", err, usage);
        return 2;
    }
    size_t w = (size_t)o.width;  /* ≤ 2^20: these products cannot overflow */
    ray *rays = malloc(w * sizeof *rays);
    void *buf = malloc(w * 6 * sizeof(double));
    if (!rays || !buf) {
        fprintf(stderr, PROG ": out of memory for one row of %zu rays\n", w);
        return 1;
    }
    trig_cache tc = {malloc(w * sizeof(double)), malloc(w * sizeof(double))};
    if (!tc.saz || !tc.caz) {
        fprintf(stderr, PROG ": out of memory for one row of %zu rays\n", w);
        return 1;
    }
    for (long col = 0; col < o.width; col++) {
        double az, alt;
        pixel_angles(&o, 0, col, &az, &alt);  /* unjittered: az depends on col only */
        tc.saz[col] = sin(az);
        tc.caz[col] = cos(az);
    }
    static char obuf[1 << 16];
    setvbuf(stdout, obuf, _IOFBF, sizeof obuf);
    int rc = 0;
    for (long row = o.row0; row < o.row1 && rc == 0; row++) {
        make_row(&o, &tc, row, rays);
        if (write_row(stdout, o.format, rays, o.width, buf) < 0) {
            fprintf(stderr, PROG ": write error on stdout at row %ld: %s\n", row,
                    strerror(errno));
            rc = 1;
        }
    }
    if (rc == 0 && fflush(stdout) != 0) {
        fprintf(stderr, PROG ": write error on stdout: %s\n", strerror(errno));
        rc = 1;
    }
    free(rays);
    free(buf);
    free(tc.saz);
    free(tc.caz);
    return rc;
}
