/* devtone — tone-map a Radiance picture to a display device's gamut, writing TIFF.
 *
 *   devtone [-h] [-s] [-c] [-l] [-b] [-g γ] [-d Ld] [-u Lm] [-z]
 *           [-p xr yr xg yg xb yb xw yw] [-compat] [-w] [-stack K] [-16] [-threads N]
 *           in.hdr|- out.tif
 *
 * The operator is normtiff's (RADIANCE_SPEC.md §C): histogram adjustment after Ward
 * Larson, Rushmeier and Piatko (1997), optionally with human contrast sensitivity
 * (the threshold-vs-intensity function) and mesopic colour, and a von Kries white
 * adaptation into the display primaries.  The flags are read left to right with
 * normtiff's meaning: -h sets the flags to contrast sensitivity + mesopic colour (an
 * assignment: it undoes an earlier -s -c -l -b; normtiff's glare, acuity and foveal
 * bits are set and dropped, as normtiff drops them); -s, -c, -l, -b toggle contrast
 * sensitivity, mesopic colour, linear mapping, grey output.
 *
 * What normtiff (Radiance 6.0a) does beyond the spec, found by running it:
 *   - the cumulative histogram used is the one the last clipping pass started from;
 *   - histogram bins are valued at their centres (mean brightness, Lw of the ceiling);
 *   - a linear mapping without contrast sensitivity takes the brightest pixel to Ld_max,
 *     and every linear mapping has a quadratic toe: display luminance L' below 2 Ld_min
 *     becomes L'^2 / (4 Ld_min) + Ld_min (C¹ at 2 Ld_min); it is not clipped at Ld_max,
 *     each channel clips at 255 instead;
 *   - a pixel's brightness is taken from its 8-bit luminance ls = (Σ clfb·m) >> 12 as
 *     round(256 ln((ls + .5)/256)) + round(256 ln2 (E − 128)) + round(256 ln(179/EXPOSURE)),
 *     and channel c's chroma index is clfb_c·m_c / ls;
 *   - the mesopic blend weight is linear in luminance, 0 at 5.62e-3 and 256 at 5.62 cd/m²,
 *     capped at 255 up to the mesopic limit (inferred: see MESBLENDHI);
 *   - the cumulative histogram fractions are single precision (-compat rounds them);
 *   - the colour matrix (-p, PRIMARIES=) is applied in 16.16 fixed point: entries rounded
 *     to multiples of 2^-16, products summed exactly, the sum floored (measured: 4500–7100
 *     probe pixels a matrix row, each within 2e-3 of an integer, bound every entry to an
 *     interval holding exactly one multiple of 2^-16, the nearest to the exact entry);
 *     its results are signed, truncated toward zero: an out-of-gamut colour's negative
 *     channels count in ls and in the mesopic grey and clip to 0 only for the chroma;
 *   - -b converts no colour: the luminance is the input's own (Y for XYZE), whatever -p;
 *   - XYZE input (FORMAT=32-bit_rle_xyze) is luminance in cd/m² directly: its brightness
 *     has round(256 ln(1/EXPOSURE)) where RGB has round(256 ln(179/EXPOSURE)).
 * Where -compat still differs (measured: tests/test_devtone.py states the bounds):
 *   - a linear mapping's brightest brightness: normtiff's display luminance there lands
 *     1–3 ulps below Ld_max in 4–11 % of linear mappings (measured on 17000 probe
 *     pictures; its rounding follows the EXPOSURE's at the ulp level, not the brightness
 *     alone, and no formula of ours reproduces it), so its top lumap entry is 4095 where
 *     the exact value, ours, is 4096: at most one level, on the brightest pixels only
 *     (about 1 in 300 random low-dynamic-range pictures shows it). Every other lumap
 *     entry agreed on all 17000.
 *
 * Two arithmetics:
 *   default   the operator in floating point: one mapping for the whole picture (so both
 *             eyes of an over-under stereo panorama get the same curve), optional
 *             solid-angle weighting of the histogram (-w, per panel with -stack K), 8- or
 *             16-bit output.  8-bit RGB goes through a single-precision kernel (AVX2 where
 *             the CPU has it, the same bits in portable C otherwise; error bound 0.05 of a
 *             level, see "the single-precision kernel"); -b and -16 through double
 *             precision (tabled ln and gamma, 6e-7; 16 bits evaluate the mapping exactly).
 *   -compat   normtiff's fixed-point arithmetic (12-bit luminance map, integer colour
 *             divisors, 8-bit gamma table), so the 8-bit pixels equal normtiff's.
 * Internal switches, for the tests: -exact (double precision and libm for every pixel:
 * the reference the kernel is checked against), -portable (the kernel without AVX2).
 *
 * Memory: the histogram needs the whole picture before the first pixel can be mapped, so
 * the picture is read once and held in its compact RGBE form (4 bytes a pixel, the
 * smallest exact representation; less than normtiff's 5), in 16 MiB blocks allocated as
 * the rows arrive (a header's claimed size costs nothing until its rows exist), and every
 * pixel is mapped from it.  This works for a pipe on stdin (no rewinding) and never
 * writes a byte of output before the input is known good.  The first pass runs on worker threads while the rows
 * are read (with -threads 1 the reading thread counts each block of 16 rows while it is
 * still in the cache); the second maps 1 MiB chunks of rows on the workers while this
 * thread writes the previous chunk.  Histograms are integers (-w weights in fixed point),
 * so the output does not depend on the number of threads.
 *
 * Output: TIFF through libtiff, written to a temporary file beside the output and renamed
 * onto it only on success.  The command line goes into TIFFTAG_IMAGEDESCRIPTION, the
 * tool's name into TIFFTAG_SOFTWARE.
 */
#ifndef _GNU_SOURCE
#define _GNU_SOURCE  /* O_TMPFILE: an output file without a name until it is complete */
#endif
#include "cli.h"
#include "rgbe.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <tiffio.h>
#include <unistd.h>

#define PROG "devtone"
#define LN2 0.69314718055994530942
#define PI 3.14159265358979323846
#define MAX_THREADS 16

/* ------------------------------------------------------------------ constants */

#define BRTSCALE   256          /* brightness units: B = 256 ln(L / cd m^-2) */
#define MINBRT     (-16 * 256)  /* histogram floor: L = e^-16 = 1.1e-7 cd/m² */
#define NOBRT      INT32_MIN    /* a pixel below the floor (black) */
#define HISTEP     16           /* histogram bin width in brightness units */
#define LUMAPRES   4096         /* compat: 12-bit luminance map */
#define GAMTSZ     4096         /* compat: gamma table size */
#define MESUPPER   5.64         /* cd/m²: above, photopic colour */
#define MESLOWER   5.63e-3      /* cd/m²: below, scotopic grey */
#define MESBLENDHI 5.62         /* compat: the blend weight runs linearly in luminance from */
#define MESBLENDLO 5.62e-3      /* 0 at MESBLENDLO to 256 at MESBLENDHI, at most 255 below
                                   MESUPPER: inferred from normtiff's output on 4e4 mesopic
                                   pixels (each one's output admits a range of weights) */
#define DEF_GAMMA  2.2
#define DEF_LDYN   100.0
#define DEF_LMAX   100.0
#define MIN_GAMMA  0.75
#define MIN_LDYN   2.0
#define MIN_LMAX   1.0

static const double STD_PRIMS[8] = {0.640, 0.330, 0.290, 0.600, 0.150, 0.060,
                                    1.0 / 3.0, 1.0 / 3.0};
static const double XYZ_PRIMS[8] = {1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0 / 3.0, 1.0 / 3.0};

/* ------------------------------------------------------------------ options */

typedef struct {
    int hcontr, mesopic, linear, bw;  /* normtiff's flags after left-to-right parsing */
    double gamma, ldyn, lmax;         /* -g, -d, -u */
    int lzw;                          /* -z */
    int has_prims;                    /* -p */
    double prims[8];
    int compat, weight, stack, bits16;
    int exact, portable;              /* internal, for tests: libm per pixel; no AVX2 */
    int threads;                      /* -threads */
    const char *in, *out;
} options;

typedef struct {
    char msg[RGBE_ERRLEN];
} errbuf;

static void die(const char *msg)
{
    fprintf(stderr, PROG ": %s\n", msg);
    exit(1);
}

static void usage(FILE *fp)
{
    fprintf(fp,
        "usage: " PROG " [-h] [-s] [-c] [-l] [-b] [-g gamma] [-d Ld] [-u Lm] [-z]\n"
        "               [-p xr yr xg yg xb yb xw yw] [-compat] [-w] [-stack K] [-16]\n"
        "               [-threads N]\n"
        "               in.hdr|- out.tif\n"
        "  -h        human visual response: contrast sensitivity and mesopic colour\n"
        "  -s -c     toggle contrast sensitivity (so -h -s turns it off) / mesopic colour\n"
        "  -l -b     toggle linear mapping / grey (MINISBLACK) output; grey output is the\n"
        "            input's luminance, no colour conversion (whatever -p)\n"
        "  -g gamma  display gamma (2.2); below %.2f it is taken as 2.2, as normtiff does\n"
        "  -d Ld     display dynamic range Lmax/Lmin (100); below %.0f it is taken as 100\n"
        "  -u Lm     display maximum luminance in cd/m2 (100); below %.0f it is taken as 100\n"
        "  -z        LZW compression\n"
        "  -p ...    display primaries and white (CIE x y); also written as TIFF tags\n"
        "  -compat   normtiff's fixed-point arithmetic: 8-bit pixels equal normtiff's\n"
        "  -w        weight the histogram by solid angle (cos latitude) of an equirect\n"
        "  -stack K  with -w: the picture is K equirect panels stacked vertically (1;\n"
        "            2 for an over-under stereo panorama)\n"
        "  -16       16-bit samples (default mode only)\n"
        "  -threads N  worker threads (default: the online CPUs, at most %d); the output\n"
        "            does not depend on N\n"
        "Input: RGBE (luminance 179 lm/W x Y / EXPOSURE) or XYZE (Y / EXPOSURE, in cd/m2,\n"
        "as ra_xyze writes it); PRIMARIES= in the header gives the input's colour space.\n",
        MIN_GAMMA, MIN_LDYN, MIN_LMAX, MAX_THREADS);
}

/* Reads one number argument of option `opt`; fails with a message naming both. */
static int number_arg(int argc, char **argv, int *i, const char *opt, double *out, errbuf *e)
{
    if (*i + 1 >= argc) {
        snprintf(e->msg, sizeof e->msg, "%s: missing value", opt);
        return -1;
    }
    ++*i;
    return cli_parse_double(opt, argv[*i], out, e->msg);
}

static int parse_options(int argc, char **argv, options *o, errbuf *e)
{
    memset(o, 0, sizeof *o);
    o->gamma = DEF_GAMMA;
    o->ldyn = DEF_LDYN;
    o->lmax = DEF_LMAX;
    o->stack = 1;
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    o->threads = ncpu < 1 ? 1 : ncpu > MAX_THREADS ? MAX_THREADS : (int)ncpu;
    int seen_h = 0, i;
    for (i = 1; i < argc && argv[i][0] == '-' && argv[i][1]; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "-h")) {  /* normtiff assigns: earlier -s -c -l -b are undone */
            o->hcontr = o->mesopic = 1;
            o->linear = o->bw = 0;
            seen_h = 1;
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
        } else if (!strcmp(a, "-g") || !strcmp(a, "-d") || !strcmp(a, "-u")) {
            double v;
            if (number_arg(argc, argv, &i, a, &v, e) < 0) return -1;
            double *dst = a[1] == 'g' ? &o->gamma : a[1] == 'd' ? &o->ldyn : &o->lmax;
            double lo = a[1] == 'g' ? MIN_GAMMA : a[1] == 'd' ? MIN_LDYN : MIN_LMAX;
            double def = a[1] == 'g' ? DEF_GAMMA : a[1] == 'd' ? DEF_LDYN : DEF_LMAX;
            if (v < lo) {
                fprintf(stderr, PROG ": note: %s %g is below %g: using %g, as normtiff does\n",
                        a, v, lo, def);
                v = def;
            }
            *dst = v;
        } else if (!strcmp(a, "-p")) {
            for (int k = 0; k < 8; k++)
                if (number_arg(argc, argv, &i, "-p", &o->prims[k], e) < 0) {
                    if (i >= argc - 1 || i < argc)
                        snprintf(e->msg, sizeof e->msg,
                                 "-p: needs 8 numbers (xr yr xg yg xb yb xw yw); number %d: "
                                 "%s", k + 1, i < argc ? argv[i] : "missing");
                    return -1;
                }
            o->has_prims = 1;
        } else if (!strcmp(a, "-compat")) {
            o->compat = 1;
        } else if (!strcmp(a, "-exact")) {  /* internal: the reference for the kernel */
            o->exact = 1;
        } else if (!strcmp(a, "-portable")) {  /* internal: the kernel without AVX2 */
            o->portable = 1;
        } else if (!strcmp(a, "-w")) {
            o->weight = 1;
        } else if (!strcmp(a, "-stack")) {
            long k;
            if (i + 1 >= argc) {
                snprintf(e->msg, sizeof e->msg, "-stack: missing value");
                return -1;
            }
            if (cli_parse_int("-stack", argv[++i], 1, 64, &k, e->msg) < 0) return -1;
            o->stack = (int)k;
        } else if (!strcmp(a, "-threads")) {
            long k;
            if (i + 1 >= argc) {
                snprintf(e->msg, sizeof e->msg, "-threads: missing value");
                return -1;
            }
            if (cli_parse_int("-threads", argv[++i], 1, MAX_THREADS, &k, e->msg) < 0) return -1;
            o->threads = (int)k;
        } else if (!strcmp(a, "-16")) {
            o->bits16 = 1;
        } else if (!strcmp(a, "-help") || !strcmp(a, "--help")) {
            usage(stdout);
            exit(0);
        } else {
            snprintf(e->msg, sizeof e->msg, "unknown option '%s' (" PROG " -help lists them)", a);
            return -1;
        }
    }
    if (seen_h && !o->hcontr)  /* normtiff says nothing; the paper used -h -s */
        fprintf(stderr, PROG ": note: -s after -h turns human contrast sensitivity off "
                        "(histogram adjustment with mesopic colour only)\n");
    if (argc - i != 2) {
        snprintf(e->msg, sizeof e->msg, "expected an input picture and an output TIFF, got %d "
                 "file argument%s (" PROG " -help)", argc - i, argc - i == 1 ? "" : "s");
        return -1;
    }
    o->in = argv[i];
    o->out = argv[i + 1];
    if (o->compat && (o->weight || o->bits16)) {
        snprintf(e->msg, sizeof e->msg, "-compat reproduces normtiff: it takes neither -w nor "
                 "-16");
        return -1;
    }
    return 0;
}

/* ------------------------------------------------------------------ colour */

typedef struct {
    double a[3][3];
} mat3;

static mat3 mat_mul(const mat3 *a, const mat3 *b)
{
    mat3 t;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            t.a[i][j] = a->a[i][0] * b->a[0][j] + a->a[i][1] * b->a[1][j] +
                        a->a[i][2] * b->a[2][j];
    return t;
}

static int mat_inv(mat3 *r, const mat3 *mm)
{
    const double (*m)[3] = mm->a;
    double d = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
               m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
               m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    if (!(fabs(d) > 1e-12)) return -1;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            int i1 = (j + 1) % 3, i2 = (j + 2) % 3, j1 = (i + 1) % 3, j2 = (i + 2) % 3;
            r->a[i][j] = (m[i1][j1] * m[i2][j2] - m[i1][j2] * m[i2][j1]) / d;
        }
    return 0;
}

/* Checks that xr yr xg yg xb yb form a triangle and xw yw lies inside it. */
static int check_primaries(const double p[8], const char *what, errbuf *e)
{
    for (int k = 0; k < 8; k++)
        if (!isfinite(p[k]) || p[k] < 0 || p[k] > 1) {
            snprintf(e->msg, sizeof e->msg, "%s: chromaticity %d is %g, outside [0, 1]", what,
                     k + 1, p[k]);
            return -1;
        }
    double ax = p[0], ay = p[1], bx = p[2], by = p[3], cx = p[4], cy = p[5];
    double area = (bx - ax) * (cy - ay) - (cx - ax) * (by - ay);
    if (!(fabs(area) > 1e-6)) {
        snprintf(e->msg, sizeof e->msg, "%s: primaries (%g %g) (%g %g) (%g %g) do not form a "
                 "triangle", what, ax, ay, bx, by, cx, cy);
        return -1;
    }
    double wx = p[6], wy = p[7];
    double l1 = ((bx - wx) * (cy - wy) - (cx - wx) * (by - wy)) / area;
    double l2 = ((cx - wx) * (ay - wy) - (ax - wx) * (cy - wy)) / area;
    double l3 = 1 - l1 - l2;
    if (!(l1 > 0 && l2 > 0 && l3 > 0) || !(wy > 0)) {
        snprintf(e->msg, sizeof e->msg, "%s: white point (%g %g) is not inside the triangle of "
                 "the primaries", what, wx, wy);
        return -1;
    }
    return 0;
}

/* RGB → XYZ for primaries p, normalised so that RGB (1,1,1) is the white with Y = 1. */
static int rgb2xyz(mat3 *m, const double p[8])
{
    mat3 c, ci;
    for (int k = 0; k < 3; k++) {
        double x = p[2 * k], y = p[2 * k + 1];
        if (!(y > 0)) return -1;
        c.a[0][k] = x / y;
        c.a[1][k] = 1.0;
        c.a[2][k] = (1 - x - y) / y;
    }
    if (!(p[7] > 0) || mat_inv(&ci, &c) < 0) return -1;
    double w[3] = {p[6] / p[7], 1.0, (1 - p[6] - p[7]) / p[7]};
    for (int k = 0; k < 3; k++) {
        double s = ci.a[k][0] * w[0] + ci.a[k][1] * w[1] + ci.a[k][2] * w[2];
        for (int i = 0; i < 3; i++) m->a[i][k] = c.a[i][k] * s;
    }
    return 0;
}

static const mat3 VK = {{{1.2694, -0.0988, -0.1706},
                         {-0.8364, 1.8006, 0.0357},
                         {0.0297, -0.0315, 1.0018}}};
static const mat3 IVK = {{{0.8156, 0.0472, 0.1372},
                          {0.3791, 0.5769, 0.0440},
                          {-0.0123, 0.0167, 0.9955}}};

typedef struct {
    int need;        /* input and display primaries differ: apply m */
    mat3 m;          /* input RGB → display RGB */
    double clf[3];   /* display RGB → Y (luminance weights) */
    double efficacy; /* cd/m² per unit of Y: 179 for RGB input, 1 for XYZ (as normtiff) */
} colour_space;

/* As normtiff: with -b (grey output) no colour conversion at all, the luminance is the
 * input's own (the Y row of its RGB → XYZ; Y itself for XYZ input), whatever -p says;
 * XYZE pixels are taken as luminance in cd/m² directly (no 179 lm/W), divided by the
 * EXPOSURE product as RGB is. */
static int setup_colour(colour_space *cs, const double in[8], int in_xyz, const double out[8],
                        int bw, errbuf *e)
{
    cs->efficacy = in_xyz ? 1.0 : RGBE_WHITE_EFFICACY;
    mat3 in2xyz = {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}}, out2xyz, xyz2out;
    if (!in_xyz && rgb2xyz(&in2xyz, in) < 0) {
        snprintf(e->msg, sizeof e->msg, "the input's primaries (%g %g, %g %g, %g %g) are "
                 "degenerate", in[0], in[1], in[2], in[3], in[4], in[5]);
        return -1;
    }
    if (rgb2xyz(&out2xyz, out) < 0 || mat_inv(&xyz2out, &out2xyz) < 0) {
        snprintf(e->msg, sizeof e->msg, "the display primaries (%g %g, %g %g, %g %g) are "
                 "degenerate", out[0], out[1], out[2], out[3], out[4], out[5]);
        return -1;
    }
    for (int k = 0; k < 3; k++) cs->clf[k] = out2xyz.a[1][k];
    if (bw) {
        for (int k = 0; k < 3; k++) cs->clf[k] = in2xyz.a[1][k];
        cs->need = 0;
        memset(&cs->m, 0, sizeof cs->m);
        for (int k = 0; k < 3; k++) cs->m.a[k][k] = 1.0;
        return 0;
    }
    cs->need = 0;
    for (int k = 0; k < 8; k++)
        if (!(in[k] < out[k] + 1e-5 && out[k] < in[k] + 1e-5)) cs->need = 1;
    if (!cs->need) {
        memset(&cs->m, 0, sizeof cs->m);
        for (int k = 0; k < 3; k++) cs->m.a[k][k] = 1.0;
        return 0;
    }
    mat3 white;
    memset(&white, 0, sizeof white);
    for (int k = 0; k < 3; k++) white.a[k][k] = 1.0;
    if (!(fabs(in[6] - out[6]) < 1e-4 && fabs(in[7] - out[7]) < 1e-4)) {
        double w1[3] = {in[6] / in[7], 1.0, (1 - in[6] - in[7]) / in[7]};
        double w2[3] = {out[6] / out[7], 1.0, (1 - out[6] - out[7]) / out[7]};
        mat3 d;
        memset(&d, 0, sizeof d);
        for (int k = 0; k < 3; k++) {
            const double *v = VK.a[k];
            double a = v[0] * w1[0] + v[1] * w1[1] + v[2] * w1[2];
            double b = v[0] * w2[0] + v[1] * w2[1] + v[2] * w2[2];
            d.a[k][k] = b / a;
        }
        white = mat_mul(&d, &VK);
        white = mat_mul(&IVK, &white);
    }
    cs->m = mat_mul(&white, &in2xyz);
    cs->m = mat_mul(&xyz2out, &cs->m);
    return 0;
}

/* ------------------------------------------------------------------ contrast sensitivity */

/* Threshold-vs-intensity: the just-noticeable luminance difference at adaptation La. */
static double tvi(double la)
{
    if (la < 1.148e-4) return 1.38e-3;
    double l = log10(la), f;
    if (l < -1.44) f = pow(0.405 * l + 1.6, 2.18) - 2.86;
    else if (l < -0.0184) f = l - 0.395;
    else if (l < 1.9) f = pow(0.249 * l + 0.65, 2.7) - 0.72;
    else f = l - 1.255;
    return pow(10.0, f);
}

/* ------------------------------------------------------------------ the mapping */

/* Histogram state shared by both arithmetics: bins of HISTEP brightness units from the
 * bin holding bmin; weights are pixel counts (compat) or solid-angle weights (-w). */
typedef struct {
    double *h;
    int len;       /* bins */
    int brt0;      /* brightness at the lower edge of bin 0 */
    double bmin, bmax;
    double total;
} histogram;

typedef struct {
    int linear;    /* the mapping is a fixed scale */
    double scale;  /* linear: world → display luminance factor */
    double *cumf;  /* histogram: cumulative fraction at the lower edge of each bin, len+2 */
} mapping;

/* Computes the mapping from the histogram, as normtiff does (RADIANCE_SPEC.md §C).
 * `integral` rounds the clipping ceiling down to whole pixels as the fixed-point code does. */
static int compute_mapping(const histogram *hg, const options *o, int integral, mapping *mp,
                           errbuf *e)
{
    double ldyn = o->ldyn, ldmax = o->lmax, ldmin = ldmax / ldyn, logld = log(ldyn);
    double ldavg = sqrt(ldmax * ldmin);
    double sum = 0, total = 0;
    for (int i = 0; i < hg->len; i++) {
        total += hg->h[i];
        sum += (hg->brt0 + i * HISTEP + 0.5 * HISTEP) * hg->h[i];
    }
    if (!(total > 0)) {
        snprintf(e->msg, sizeof e->msg, "no pixel above the histogram floor");
        return -1;
    }
    double lwavg = exp(sum / total / BRTSCALE);
    mp->cumf = NULL;
    if (o->linear || hg->bmax - hg->bmin < BRTSCALE * logld) goto linear;
    double *h = malloc((size_t)hg->len * sizeof *h);
    double *cumf = malloc(((size_t)hg->len + 2) * sizeof *cumf);
    if (!h || !cumf) {
        free(h);
        free(cumf);
        snprintf(e->msg, sizeof e->msg, "out of memory for a histogram of %d bins", hg->len);
        return -1;
    }
    memcpy(h, hg->h, (size_t)hg->len * sizeof *h);
    double t = total;
    double threshold = integral ? floor(total / 500) + 1 : total / 500 + 1;
    for (;;) {
        double s = 0;
        for (int i = 0; i < hg->len; i++) {
            /* normtiff keeps the cumulative fractions in single precision: -compat rounds
             * them so (it decides ~1 lumap entry in 1e5 that falls next to an integer) */
            cumf[i] = o->compat ? (double)(float)(s / t) : s / t;
            s += h[i];
        }
        cumf[hg->len] = 1.0;
        cumf[hg->len + 1] = 1.0;
        double tr = t * (hg->bmax - hg->bmin) / ((double)hg->len * BRTSCALE * logld);
        double ceiling = integral ? floor(tr + 1.0) : tr + 1.0, trim = 0;
        for (int i = hg->len; i--;) {
            if (o->hcontr) {
                double lw = exp((hg->brt0 + i * HISTEP + 0.5 * HISTEP) / BRTSCALE);
                double ld = ldmin * exp(logld * 0.5 * (cumf[i] + cumf[i + 1]));
                ceiling = tr * (tvi(ld) * lw) / (tvi(lw) * ld) + 1.0;
                if (integral) ceiling = floor(ceiling);
            }
            if (h[i] > ceiling) {
                trim += h[i] - ceiling;
                h[i] = ceiling;
            }
        }
        t -= trim;
        if (t <= threshold) {
            free(h);
            free(cumf);
            goto linear;
        }
        if (!(40 * trim > t)) break;
    }
    /* As in normtiff, the cumulative fractions used are those the last clipping pass
     * started from (the final, small trimming only served to end the iteration). */
    free(h);
    mp->linear = 0;
    mp->cumf = cumf;
    return 0;
linear:
    mp->linear = 1;
    if (o->hcontr) mp->scale = tvi(ldavg) / tvi(lwavg);
    else mp->scale = ldmax / exp(hg->bmax / BRTSCALE);
    return 0;
}

/* Display fraction (before gamma) of brightness b (BRTSCALE units): 0…1 for histogram
 * adjustment; a linear mapping may exceed 1 (normtiff clips each channel afterwards). */
static double display_fraction(const mapping *mp, const histogram *hg, const options *o,
                               double b)
{
    double ldmax = o->lmax, ldmin = ldmax / o->ldyn, d;
    if (b < hg->bmin) b = hg->bmin;
    if (b > hg->bmax) b = hg->bmax;
    if (mp->linear) {
        double ld = mp->scale * exp(b / BRTSCALE);
        if (ld < 2 * ldmin) ld = ld * ld / (4 * ldmin) + ldmin;
        d = (ld - ldmin) / (ldmax - ldmin);
    } else {
        double x = hg->bmax > hg->bmin ? (b - hg->bmin) / (hg->bmax - hg->bmin) * hg->len : 0;
        int j = (int)x;
        if (j > hg->len) j = hg->len;
        x -= j;
        double p = (1 - x) * mp->cumf[j] + x * mp->cumf[j + 1];
        d = (exp(o->ldyn > 0 ? log(o->ldyn) * p : 0) - 1) / (o->ldyn - 1);
    }
    if (!(d > 0)) return 0;
    return d < 1e6 ? d : 1e6;  /* above 1 only in linear mode; channels clip later */
}

/* ------------------------------------------------------------------ the picture */

typedef struct {
    int w, h;               /* pixels per stored row, stored rows */
    unsigned char **blk;    /* RGBE rows in blocks of rpb rows (4·w bytes a row), each block
                               allocated when its first row arrives: memory follows the
                               rows actually read, not the header's claim */
    int rpb, nblk;
    double exposure;
    double prims[8];
    int xmajor, scan_neg, pix_neg;
    int xyze;               /* FORMAT=32-bit_rle_xyze: pixels are CIE XYZ */
    char *iobuf;            /* the input stream's buffer (a file's, not stdin's) */
    rgbe_reader r;          /* open until every row is read */
    FILE *fp;
} picture;

#define IOBUF (1 << 18)
#define PIXBLOCK ((size_t)16 << 20)  /* bytes of stored rows per allocation */

/* Opens the picture, reads its header and allocates its pixels (not read yet). */
static int open_picture(const char *path, picture *p, errbuf *e)
{
    memset(p, 0, sizeof *p);
    FILE *fp = strcmp(path, "-") ? fopen(path, "rb") : stdin;
    const char *name = strcmp(path, "-") ? path : "<stdin>";
    if (!fp) {
        snprintf(e->msg, sizeof e->msg, "cannot open '%.200s': %s", path, strerror(errno));
        return -1;
    }
    p->fp = fp;
    if (fp != stdin && (p->iobuf = malloc(IOBUF)) != NULL)
        setvbuf(fp, p->iobuf, _IOFBF, IOBUF);  /* a read call per 256 KiB, not per page */
    if (rgbe_open(&p->r, fp, name) < 0) {
        snprintf(e->msg, sizeof e->msg, "%s", p->r.err);
        if (fp != stdin) fclose(fp);
        p->fp = NULL;
        return -1;
    }
    const rgbe_header *h = &p->r.hdr;
    p->w = h->width;
    p->h = h->height;
    p->exposure = h->exposure;
    p->xmajor = h->xmajor;
    p->scan_neg = h->scan_neg;
    p->pix_neg = h->pix_neg;
    p->xyze = h->xyze;
    if (h->xyze) memcpy(p->prims, XYZ_PRIMS, sizeof p->prims);
    else if (h->has_primaries) memcpy(p->prims, h->primaries, sizeof p->prims);
    else memcpy(p->prims, STD_PRIMS, sizeof p->prims);
    size_t n = (size_t)p->w * (size_t)p->h;
    if (p->w <= 0 || p->h <= 0 || n > SIZE_MAX / 4 || n > (size_t)RGBE_MAX_PIXELS) {
        snprintf(e->msg, sizeof e->msg, "%.200s: picture size %d x %d is not usable", name,
                 p->w, p->h);
        return -1;
    }
    size_t rowbytes = (size_t)p->w * 4;
    p->rpb = rowbytes >= PIXBLOCK ? 1 : (int)(PIXBLOCK / rowbytes);
    p->nblk = (p->h + p->rpb - 1) / p->rpb;
    p->blk = calloc((size_t)p->nblk, sizeof *p->blk);  /* ≤ 8 bytes per row */
    if (!p->blk) {
        snprintf(e->msg, sizeof e->msg, "%.200s: out of memory for the row table of %d rows",
                 name, p->h);
        return -1;
    }
    return 0;
}

/* Row y of the stored picture (its block must have been read). */
static inline unsigned char *pic_row(const picture *p, int y)
{
    return p->blk[y / p->rpb] + (size_t)(y % p->rpb) * (size_t)p->w * 4;
}

/* Reads row y (rows arrive in order); the first row of a block allocates the block. */
static int read_row(picture *p, int y, errbuf *e)
{
    int b = y / p->rpb;
    if (!p->blk[b]) {
        int rows = p->h - b * p->rpb < p->rpb ? p->h - b * p->rpb : p->rpb;
        p->blk[b] = malloc((size_t)rows * (size_t)p->w * 4);
        if (!p->blk[b]) {
            snprintf(e->msg, sizeof e->msg, "%s: out of memory at row %d of %d x %d pixels",
                     p->r.name, y, p->w, p->h);
            return -1;
        }
    }
    if (rgbe_read_row_raw(&p->r, pic_row(p, y)) < 0) {
        snprintf(e->msg, sizeof e->msg, "%s", p->r.err);
        return -1;
    }
    return 0;
}

static void close_picture(picture *p)
{
    if (p->fp) {
        rgbe_close(&p->r);
        if (p->fp != stdin) fclose(p->fp);
        p->fp = NULL;
    }
    free(p->iobuf);
    p->iobuf = NULL;
    for (int b = 0; p->blk && b < p->nblk; b++) free(p->blk[b]);
    free(p->blk);
    p->blk = NULL;
}

/* ------------------------------------------------------------------ compat arithmetic */

typedef struct {
    int clfb[3];          /* luminance weights × 4096 */
    int cdiv[3];          /* colour divisors */
    unsigned char gamb[GAMTSZ];
    int need;
    int64_t mi[3][3];     /* the colour matrix in 16.16 fixed point, entries rounded */
    int logi[256];        /* round(256 ln((i + .5)/256)) */
    int brte[256];        /* round(256 ln2 (E − 128)) */
    int photofact[2048];  /* mesopic blend weight (0…255) per brightness above meslow */
    int inpsfb;           /* brightness of the input scale factor */
    int mesup, meslow;    /* mesopic limits in brightness */
    uint64_t rls[256];    /* ceil(2^32 / ls): exact division of x < 2^24 by ls */
    uint64_t rcdiv[3];    /* ceil(2^40 / cdiv): exact division of x < 2^21 by cdiv */
} compat_tables;

static int brt_round(double v) { return (int)(v >= 0 ? v + 0.5 : v - 0.5); }

static void compat_setup(compat_tables *t, const colour_space *cs, const options *o,
                         double exposure)
{
    for (int c = 0; c < 3; c++) {
        t->clfb[c] = (int)(4096 * cs->clf[c] + 0.5);
        double d = cs->clf[c] > 0.001 ? cs->clf[c] : 0.001;
        t->cdiv[c] = (int)(4096 * pow(d, 1.0 / o->gamma));
        if (t->cdiv[c] < 1) t->cdiv[c] = 1;  /* normtiff would divide by zero */
        t->rcdiv[c] = ((1ULL << 40) + (uint64_t)t->cdiv[c] - 1) / (uint64_t)t->cdiv[c];
    }
    t->rls[0] = 0;
    for (uint64_t i = 1; i < 256; i++) t->rls[i] = ((1ULL << 32) + i - 1) / i;
    for (int i = 0; i < GAMTSZ; i++)
        t->gamb[i] = (unsigned char)(256 * pow((i + 0.5) / GAMTSZ, 1.0 / o->gamma));
    t->need = cs->need;
    /* normtiff applies the colour matrix in 16.16 fixed point: each entry rounded to a
     * multiple of 2^-16, the mantissas' products summed exactly and the sum floored */
    for (int c = 0; c < 3; c++)
        for (int k = 0; k < 3; k++) t->mi[c][k] = (int64_t)llround(65536.0 * cs->m.a[c][k]);
    for (int i = 0; i < 256; i++) {
        t->logi[i] = brt_round(BRTSCALE * log((i + 0.5) / 256));
        t->brte[i] = brt_round(BRTSCALE * LN2 * (i - 128));
    }
    t->inpsfb = brt_round(BRTSCALE * log(cs->efficacy / exposure));
    t->mesup = brt_round(BRTSCALE * log(MESUPPER));
    t->meslow = brt_round(BRTSCALE * log(MESLOWER));
    for (int i = 0; i < t->mesup - t->meslow && i < 2048; i++) {
        int pf = (int)(256 * (exp((t->meslow + i) / (double)BRTSCALE) - MESBLENDLO) /
                       (MESBLENDHI - MESBLENDLO));
        t->photofact[i] = pf < 0 ? 0 : pf > 255 ? 255 : pf;
    }
}

/* One pixel in normtiff's fixed point: mantissas m (after the colour matrix in 16.16
 * fixed point, floored, and halved with the exponent raised while one exceeds 255),
 * li = Σ clfb·m (clfb = 4096·clf rounded), an 8-bit luminance ls = li >> 12; brightness
 * = round(256 ln((ls + .5)/256)) + round(256 ln2 (E − 128)) + the input scale's
 * brightness. */
static inline int32_t compat_brt(const compat_tables *t, const unsigned char *p, int cm[3],
                                 int *lsp)
{
    if (p[3] == 0) return NOBRT;
    int ex = p[3];
    if (t->need) {
        /* as normtiff: signed results, truncated toward zero; the negative channels of an
         * out-of-gamut colour count in the luminance (and the mesopic grey), and are
         * clipped to 0 only for the chroma (compat_chroma) */
        for (int c = 0; c < 3; c++) {
            int64_t v = t->mi[c][0] * p[0] + t->mi[c][1] * p[1] + t->mi[c][2] * p[2];
            int64_t a = v < 0 ? -v : v;
            int m = a < ((int64_t)4095 << 16) ? (int)(a >> 16) : 4095;
            cm[c] = v < 0 ? -m : m;
        }
        /* as normtiff: a channel pushed past 255 renormalises the pixel (halve, E + 1;
         * negative channels halve rounding down) */
        while ((cm[0] > 255 || cm[1] > 255 || cm[2] > 255) && ex < 255) {
            for (int c = 0; c < 3; c++) cm[c] = cm[c] >= 0 ? cm[c] >> 1 : -((1 - cm[c]) >> 1);
            ex++;
        }
    } else {
        cm[0] = p[0];
        cm[1] = p[1];
        cm[2] = p[2];
    }
    int li = t->clfb[0] * cm[0] + t->clfb[1] * cm[1] + t->clfb[2] * cm[2];
    int ls = li > 0 ? li >> 12 : 0;
    if (ls > 255) ls = 255;
    *lsp = ls;
    int32_t b = t->logi[ls] + t->brte[ex] + t->inpsfb;
    return b < MINBRT ? NOBRT : b;
}

/* The gamma-encoded chroma of a pixel whose brightness b is not NOBRT: mesopic blend
 * toward the scotopic grey (16R + 156G + 84B)/256, then the share of channel c in the
 * luminance, clfb_c·m_c / ls, indexes a 4096-entry gamma table.  cm may hold negative
 * channels (an out-of-gamut colour after the colour matrix): as normtiff, the grey and
 * the blend take them signed (the grey rounded down), a channel still negative after
 * the blend gives 0 and one not blended gives 0, but a negative scotopic grey (below
 * the mesopic range) gives full chroma (255) in every channel. */
static inline void compat_chroma(const compat_tables *t, const options *o, int32_t b, int cm[3],
                                 int ls, unsigned char cs[3])
{
    if (ls == 0) ls = 1;
    if (o->mesopic && b < t->mesup) {
        int sv = 16 * cm[0] + 156 * cm[1] + 84 * cm[2];
        int sl = sv >= 0 ? sv >> 8 : -((255 - sv) >> 8);  /* floor(sv / 256) */
        if (b < t->meslow) {
            if (sl < 0) {
                cs[0] = cs[1] = cs[2] = 255;
                return;
            }
            cm[0] = cm[1] = cm[2] = sl;
        } else {
            if (o->bw) cm[0] = cm[1] = cm[2] = ls;
            int pf = t->photofact[b - t->meslow];
            for (int c = 0; c < 3; c++) {
                int v = sl * (256 - pf) + pf * cm[c];
                cm[c] = v <= 0 ? 0 : v >> 8;
            }
        }
    } else if (o->bw) {
        cm[0] = cm[1] = cm[2] = ls;
    }
    for (int c = 0; c < 3; c++) {
        if (cm[c] < 0) cm[c] = 0;
        uint64_t x = (uint64_t)t->clfb[c] * (uint64_t)cm[c];  /* < 4096·4095 */
        if (x >= (uint64_t)ls << 12) {
            cs[c] = 255;
        } else {
            uint64_t k = (x * t->rls[ls]) >> 32;  /* = x / ls, exactly */
            cs[c] = t->gamb[k];
        }
    }
}

/* ------------------------------------------------------------------ TIFF output */

/* The TIFF is written into a file that has no name (O_TMPFILE, in the output's folder)
 * and linked in under a temporary name, then renamed onto the output, only when complete:
 * a killed devtone (even by SIGKILL) leaves nothing behind. Where the file system has no
 * O_TMPFILE, a named temporary file (mkstemp) beside the output instead: then only
 * SIGKILL can leave it. */
typedef struct {
    TIFF *tif;
    char tmp[4096];
    int fd;      /* the file libtiff writes (closed by TIFFClose) */
    int anon;    /* ≥ 0: the unnamed file's own descriptor (kept open for linkat) */
} tiff_out;

static void tiff_abort(tiff_out *t);

static int open_unnamed(tiff_out *t, const char *out)
{
    t->anon = -1;
#ifdef O_TMPFILE
    char dir[4096];
    const char *slash = strrchr(out, '/');
    if (!slash) {
        strcpy(dir, ".");
    } else if (slash == out) {
        strcpy(dir, "/");
    } else {
        size_t len = (size_t)(slash - out);
        if (len >= sizeof dir) return -1;
        memcpy(dir, out, len);
        dir[len] = '\0';
    }
    if (access("/proc/self/fd", X_OK) != 0) return -1;  /* linkat needs /proc */
    int fd = open(dir, O_TMPFILE | O_RDWR | O_CLOEXEC, 0666);
    if (fd < 0) return -1;
    t->fd = dup(fd);
    if (t->fd < 0) {
        close(fd);
        return -1;
    }
    t->anon = fd;
    return 0;
#else
    (void)out;
    return -1;
#endif
}

static int tiff_open(tiff_out *t, const options *o, const picture *p, const char *cmdline,
                     errbuf *e)
{
    int n = snprintf(t->tmp, sizeof t->tmp, "%s.tmpXXXXXX", o->out);
    if (n < 0 || (size_t)n >= sizeof t->tmp) {
        snprintf(e->msg, sizeof e->msg, "output path too long (%d bytes)", n);
        return -1;
    }
    if (open_unnamed(t, o->out) < 0) {
        t->fd = mkstemp(t->tmp);
        if (t->fd < 0) {
            snprintf(e->msg, sizeof e->msg, "cannot create a temporary file beside '%.200s': %s",
                     o->out, strerror(errno));
            return -1;
        }
    }
    t->tif = TIFFFdOpen(t->fd, t->anon >= 0 ? o->out : t->tmp, "w");
    if (!t->tif) {
        close(t->fd);
        if (t->anon >= 0) close(t->anon);
        else unlink(t->tmp);
        snprintf(e->msg, sizeof e->msg, "libtiff cannot write '%.200s'", t->tmp);
        return -1;
    }
    /* TIFF orientation from the resolution line (rows are written in file order), as
     * normtiff sets it: [x major][scanlines reversed][pixels reversed], rgbe.h's sense */
    static const uint16_t orient[2][2][2] = {
        {{ORIENTATION_TOPLEFT, ORIENTATION_TOPRIGHT}, {ORIENTATION_BOTLEFT, ORIENTATION_BOTRIGHT}},
        {{ORIENTATION_LEFTTOP, ORIENTATION_LEFTBOT}, {ORIENTATION_RIGHTTOP, ORIENTATION_RIGHTBOT}},
    };
    uint16_t orientation = orient[p->xmajor][p->scan_neg][p->pix_neg];
    int spp = o->bw ? 1 : 3, bits = o->bits16 ? 16 : 8;
    /* strips of about 256 KiB: one write call each (libtiff's default, 8 KiB, makes a write
     * and a seek per row of a large picture) */
    size_t rowbytes = (size_t)p->w * spp * (bits / 8);
    uint32_t rps = rowbytes >= (256u << 10) ? 1 : (uint32_t)((256u << 10) / rowbytes);
    int ok = TIFFSetField(t->tif, TIFFTAG_IMAGEWIDTH, (uint32_t)p->w) &&
             TIFFSetField(t->tif, TIFFTAG_IMAGELENGTH, (uint32_t)p->h) &&
             TIFFSetField(t->tif, TIFFTAG_BITSPERSAMPLE, (uint16_t)bits) &&
             TIFFSetField(t->tif, TIFFTAG_SAMPLESPERPIXEL, (uint16_t)spp) &&
             TIFFSetField(t->tif, TIFFTAG_PHOTOMETRIC,
                          o->bw ? PHOTOMETRIC_MINISBLACK : PHOTOMETRIC_RGB) &&
             TIFFSetField(t->tif, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG) &&
             TIFFSetField(t->tif, TIFFTAG_ORIENTATION, orientation) &&
             TIFFSetField(t->tif, TIFFTAG_COMPRESSION, o->lzw ? COMPRESSION_LZW : COMPRESSION_NONE) &&
             TIFFSetField(t->tif, TIFFTAG_XRESOLUTION, 72.0f) &&
             TIFFSetField(t->tif, TIFFTAG_YRESOLUTION, 72.0f) &&
             TIFFSetField(t->tif, TIFFTAG_RESOLUTIONUNIT, RESUNIT_INCH) &&
             TIFFSetField(t->tif, TIFFTAG_SOFTWARE, "radpano devtone") &&
             TIFFSetField(t->tif, TIFFTAG_IMAGEDESCRIPTION, cmdline) &&
             TIFFSetField(t->tif, TIFFTAG_ROWSPERSTRIP, TIFFDefaultStripSize(t->tif, rps));
    if (ok && o->has_prims) {
        float prim[6], white[2];
        for (int k = 0; k < 6; k++) prim[k] = (float)o->prims[k];
        white[0] = (float)o->prims[6];
        white[1] = (float)o->prims[7];
        ok = TIFFSetField(t->tif, TIFFTAG_PRIMARYCHROMATICITIES, prim) &&
             TIFFSetField(t->tif, TIFFTAG_WHITEPOINT, white);
    }
    if (o->lzw && ok && !o->bits16) ok = TIFFSetField(t->tif, TIFFTAG_PREDICTOR, PREDICTOR_NONE);
    if (!ok || TIFFScanlineSize(t->tif) != (tmsize_t)p->w * spp * (bits / 8)) {
        tiff_abort(t);
        snprintf(e->msg, sizeof e->msg, "libtiff refused the TIFF fields for '%.200s'", o->out);
        return -1;
    }
    return 0;
}

static int tiff_row(tiff_out *t, void *row, int y, errbuf *e)
{
    if (TIFFWriteScanline(t->tif, row, (uint32_t)y, 0) < 0) {
        snprintf(e->msg, sizeof e->msg, "cannot write row %d of '%.200s'", y, t->tmp);
        return -1;
    }
    return 0;
}

static int tiff_finish(tiff_out *t, const options *o, errbuf *e)
{
    TIFFClose(t->tif);  /* closes the descriptor too */
    t->tif = NULL;
    if (t->anon >= 0) {  /* give the complete file a (temporary) name */
        char proc[64];
        snprintf(proc, sizeof proc, "/proc/self/fd/%d", t->anon);
        int linked = -1;
        for (int k = 0; k < 100 && linked < 0; k++) {
            snprintf(t->tmp, sizeof t->tmp, "%s.tmp%ld.%d", o->out, (long)getpid(), k);
            linked = linkat(AT_FDCWD, proc, AT_FDCWD, t->tmp, AT_SYMLINK_FOLLOW);
            if (linked < 0 && errno != EEXIST) break;
        }
        int err = errno;
        close(t->anon);
        t->anon = -1;
        if (linked < 0) {
            snprintf(e->msg, sizeof e->msg, "cannot name the output file '%.200s': %s", t->tmp,
                     strerror(err));
            return -1;
        }
    }
    if (rename(t->tmp, o->out) < 0) {
        snprintf(e->msg, sizeof e->msg, "cannot rename '%.200s' to '%.200s': %s", t->tmp, o->out,
                 strerror(errno));
        unlink(t->tmp);
        return -1;
    }
    return 0;
}

static void tiff_abort(tiff_out *t)
{
    if (t->tif) TIFFClose(t->tif);
    t->tif = NULL;
    if (t->anon >= 0) close(t->anon);  /* the unnamed file goes with its last descriptor */
    else unlink(t->tmp);
    t->anon = -1;
}

/* ------------------------------------------------------------------ histogram */

static int hist_alloc(histogram *hg, double bmin, double bmax, errbuf *e)
{
    int i0 = ((int)floor(bmin) - MINBRT) / HISTEP;
    int i1 = ((int)floor(bmax) - MINBRT) / HISTEP;
    hg->brt0 = MINBRT + i0 * HISTEP;
    hg->len = i1 - i0 + 1;
    hg->bmin = bmin;
    hg->bmax = bmax;
    hg->h = calloc((size_t)hg->len, sizeof *hg->h);
    if (!hg->h) {
        snprintf(e->msg, sizeof e->msg, "out of memory for a histogram of %d bins", hg->len);
        return -1;
    }
    return 0;
}

/* Solid-angle weight of stored row/column index v for -w: cos latitude of a panel row. */
static double row_weight(int v, int n, int stack)
{
    int ph = n / stack;
    int r = v % ph;
    return cos(((r + 0.5) / ph - 0.5) * PI);
}

/* ------------------------------------------------------------------ main paths */

static void black_error(const options *o, errbuf *e)
{
    snprintf(e->msg, sizeof e->msg, "%.200s: no pixel above the histogram floor (%.3g cd/m2): "
             "the picture is black", o->in, exp((double)MINBRT / BRTSCALE));
}

/* ------------------------------------------------------------------ float helpers */

#define LNT_BITS 10
#define GAM_OCT  40  /* the gamma table covers 2^-40 … 1; below, pow() */
#define GAM_BITS 8   /* entries per octave: 2^8 (relative error < 6e-7) */

typedef struct {
    double lnt[(1 << LNT_BITS) + 1];  /* ln(1 + i/1024) */
    float gam[(GAM_OCT << GAM_BITS) + 1];  /* (2^e (1 + i/256))^(1/γ), e = −40 … −1, then 1 */
    double pow2[256];                 /* 2^(E − 136): RGBE exponent → scale of m + .5 */
    /* 8-bit output: per cell of (octave, 9 mantissa bits) of v, the code of the cell's
     * lower end and the v at which round(255 v^(1/γ)) steps up inside it (2 if never) */
    unsigned char c8[(GAM_OCT << 9) + 4];  /* + 3: the kernel reads 4 bytes at a time */
    float t8[(GAM_OCT << 9) + 1];
    int fast8;  /* round(255 v^(1/γ)) = 0 for every v ≤ 2^-40 */
    double ig;
} fast_tables;

static void fast_setup(fast_tables *ft, double gamma)
{
    ft->ig = 1.0 / gamma;
    for (int i = 0; i <= 1 << LNT_BITS; i++) ft->lnt[i] = log1p((double)i / (1 << LNT_BITS));
    for (int j = 0; j <= GAM_OCT << GAM_BITS; j++)
        ft->gam[j] = (float)pow(ldexp(1.0 + (double)(j & ((1 << GAM_BITS) - 1)) / (1 << GAM_BITS),
                                      (j >> GAM_BITS) - GAM_OCT), ft->ig);
    for (int e = 0; e < 256; e++) ft->pow2[e] = ldexp(1.0, e - 136);
    for (int j = 0; j <= GAM_OCT << 9; j++) {
        double lo = ldexp(1.0 + (double)(j & 511) / 512, (j >> 9) - GAM_OCT);
        double hi = ldexp(1.0 + (double)((j & 511) + 1) / 512, (j >> 9) - GAM_OCT);
        int k = (int)(255 * pow(lo, ft->ig) + 0.5);
        double t = pow((k + 0.5) / 255, gamma);
        ft->c8[j] = (unsigned char)(k > 255 ? 255 : k);
        ft->t8[j] = k < 255 && t < hi ? (float)t : 2.0f;
    }
    memset(ft->c8 + (GAM_OCT << 9) + 1, 0, 3);
    ft->fast8 = ft->c8[0] == 0 && ft->t8[0] > 0x1p-40;
}

/* round(255 v^(1/γ)) for v ≥ 0 (255 from v = 1 on): one table cell and one comparison
 * (γ ≥ 0.75 puts at most one step of the rounding inside a cell). */
static inline unsigned char gamma8(const fast_tables *ft, double v)
{
    if (ft->fast8) {  /* everything below 2^-40 rounds to 0: clamp instead of branching */
        v = v > 0x1p-40 ? v : 0x1p-40;  /* also NaN */
        v = v < 1 ? v : 0x1.fffffffffffffp-1;
    } else {
        if (!(v > 0)) return 0;
    if (v >= 1) return 255;
        if (v < 0x1p-40) return (unsigned char)(255 * pow(v, ft->ig) + 0.5);
    }
    uint64_t u;
    memcpy(&u, &v, sizeof u);
    int e = (int)((u >> 52) & 0x7ff) - 1023;
    unsigned j = ((unsigned)(e + GAM_OCT) << 9) + (unsigned)((u >> 43) & 511);
    return (unsigned char)(ft->c8[j] + (v >= ft->t8[j]));
}

/* ln x for a normal, finite x > 0: exponent bits + a 1024-entry table of the mantissa's
 * logarithm, linearly interpolated (error < 1.3e-7, i.e. < 4e-5 brightness units). */
static inline double fast_ln(const fast_tables *ft, double x)
{
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    int e = (int)((u >> 52) & 0x7ff) - 1023;
    uint64_t m = u & ((1ULL << 52) - 1);
    unsigned i = (unsigned)(m >> (52 - LNT_BITS));
    double f = (double)(m & ((1ULL << (52 - LNT_BITS)) - 1)) * 0x1p-42;
    return e * LN2 + ft->lnt[i] + f * (ft->lnt[i + 1] - ft->lnt[i]);
}

/* v^(1/γ) for v < 1 (1 above): a table per octave and mantissa, linearly interpolated
 * (relative error < 6e-7, 0.04 of a 16-bit level). */
static inline double fast_gamma(const fast_tables *ft, double v)
{
    if (!(v > 0)) return 0;
    if (v >= 1) return 1;
    if (v < 0x1p-40) return pow(v, ft->ig);
    uint64_t u;
    memcpy(&u, &v, sizeof u);
    int e = (int)((u >> 52) & 0x7ff) - 1023;
    uint64_t m = u & ((1ULL << 52) - 1);
    unsigned j = ((unsigned)(e + GAM_OCT) << GAM_BITS) + (unsigned)(m >> (52 - GAM_BITS));
    double f = (double)(m & ((1ULL << (52 - GAM_BITS)) - 1)) * 0x1p-44;
    return ft->gam[j] + f * ((double)ft->gam[j + 1] - ft->gam[j]);
}

/* ------------------------------------------------------------------ the single-precision kernel
 *
 * The default mode's 8-bit RGB path (the common case: -b and -16 take the double path below)
 * computes every pixel in single precision with two polynomials and two tables, written
 * twice, operation for operation: portable C (fmaf) and AVX2 + FMA, eight pixels at a time,
 * chosen at run time.  IEEE arithmetic makes the two give the same bits, so the output does
 * not depend on the machine's vector unit (tests check it with -portable).
 *
 * Per pixel, with mantissas m (the RGBE bytes) and exponent E:
 *   c = M m + M·½          display RGB up to the factor 2^(E−136) (M: input → display)
 *   y = w·m + w·½          its luminance, w = clf·M (same factor)
 *   t = log2 y + E − 136   log2 of the luminance in radiance units: exponent bits + a
 *                          degree-8 polynomial of the mantissa in [√½, √2) (error < 5e-8)
 * Pass 1 bins x = t·256 ln2/16 + (256 ln(179/EXPOSURE) − MINBRT)/16; pass 2 looks t up in a
 * table of the mapping over [tmin, tmax] (linear interpolation), and
 *   histogram adjustment: the table holds d = (Ld^P − 1)/(Ld − 1) at nodes on the stretched
 *     histogram's bin edges (S = 16 nodes a bin), where the cumulative fraction P has its
 *     kinks; between them P is linear and d a convex exponential of it, so interpolation
 *     errs by ≤ (ln Ld·ΔP)²/8 relative, ΔP being a node's rise, and near P = 0 (d ∝ P) by
 *     ≤ ln Ld·ΔP/2 relative, falling as 1/k at the k-th node;
 *   linear mapping: the table holds d itself, 4 nodes a brightness unit; d is a smooth
 *     exponential (the toe is C¹), whose interpolation error is (Δb/256)²/8·4 < 5e-7.
 * Mesopic colour blends toward the scotopic grey with weight pf(lw), lw = 2^(t + log2
 * inpsf) (polynomial 2^x; both limits are exact kinks, evaluated per pixel); each channel is
 * v = d·c'/y, and its code round(255 v^(1/γ)) comes from fast_tables' c8/t8: the cell of
 * v's exponent and top 9 mantissa bits holds the code at its lower end and the v where the
 * code steps up inside it, so the rounding is exact but for t8's single precision (3e-8).
 *
 * Error, relative, in v (a code moves by 255/γ·v^(1/γ) times it: ≤ 340× for γ ≥ .75):
 *   decoding, matrix, division, pf and products < 5e-7 together; the logarithm: polynomial
 *   5e-8 plus the rounding of t, 6e-8·|t| (|t| < 40): < 3e-6 in log2 Y, which moves the
 *   mapping position by as much (d's slope in log Y is about 1); the node coordinate x is
 *   rounded to its float spacing, ≤ 2^-24·x: 4e-3 of a node at 64k nodes (2e-4 at the
 *   benchmark's 3k), moving P by that fraction of one node's rise, ΔP = Δcumf/16 (after
 *   clipping a bin holds ≤ 1/(16 ln Ld) + 1/40 of the total, 0.04 for Ld = 100; a contrast-
 *   sensitivity ceiling is of the same order, so ΔP ≤ 0.0025): ≤ 1e-5 in P, ≤ ln Ld·1e-5
 *   ≈ 5e-5 in d (where d ∝ P, at the dark end, x is small and so is its rounding); the
 *   interpolation ≤ (4.6·0.0025)²/8 = 2e-5.  In all < 1e-4: ≤ 0.03 of an 8-bit level.  The
 *   exception is the first nodes above the darkest pixel, where d ∝ P is interpolated with
 *   up to ln Ld·ΔP/2 = 6e-3 relative error, but on outputs of a few codes (d ≈ 1e-4):
 *   ≤ 0.05 of a level.  So the codes equal the exact ones except where an exact value lies
 *   within 0.05 of a rounding step; test_kernel_equals_exact counts those against -exact
 *   (0–1e-4 of the samples, one level each).  Settings outside the kernel's range (γ above
 *   4.4, where values below 2^-40 would not all map to 0; Ld ≥ 1e30) and tables above
 *   K_MAXNODES take the double path.
 */
#define K_LOG2_N 9
static const float K_LOG2[K_LOG2_N] = {
    1.442695004e+00f, -7.213473334e-01f, 4.809106099e-01f, -3.607048281e-01f,
    2.879183245e-01f, -2.389203398e-01f, 2.156698590e-01f, -2.074210350e-01f,
    1.261484662e-01f};
#define K_EXP2_N 7
static const float K_EXP2[K_EXP2_N] = {1.0f, 6.931472067e-01f, 2.402265121e-01f,
                                       5.550327214e-02f, 9.618025603e-03f, 1.340043217e-03f,
                                       1.546973198e-04f};
#define K_SUB 16          /* table nodes per stretched histogram bin */
#define K_LINSTEP 4       /* linear mapping: table nodes per brightness unit */
#define K_MAXNODES (1 << 22)
#define K_YTINY 1e-30f    /* y at or below: black (a colour matrix can make it ≤ 0) */
#define K_CODE0 ((127 - GAM_OCT) << 9)  /* float bits >> 14 of 2^-40: cell 0 of c8/t8 */

typedef struct {
    float m[3][3], o[3];  /* c = M m + o */
    float w[3], wo;       /* y = w·m + wo */
    float a1, b1, nb1;    /* histogram bin x = t a1 + b1, below 0 skipped, above nb1 clamped */
    /* pass 2 */
    const float *tab;     /* nodes 0…nd (the last repeated) */
    float sd, so, xmax;   /* node coordinate t·sd + so, clamped to [0, xmax] */
    int mesopic;
    float tl_off, tl_lo, tl_hi, pfa, pfb;
    const unsigned char *c8;  /* fast_tables' 8-bit gamma cells */
    const float *t8;
} kparams;

static inline float k_min(float a, float b) { return a < b ? a : b; }  /* = minps(a, b) */
static inline float k_max(float a, float b) { return a > b ? a : b; }  /* = maxps(a, b) */

static inline float k_bits_float(uint32_t u)
{
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

/* log2 v for a positive normal v: v = 2^k·m, m in [√½, √2), log2 m = z·P(z), z = m − 1 */
static inline float k_log2m(float v, int32_t *k)
{
    uint32_t u;
    memcpy(&u, &v, sizeof u);
    int32_t e = (int32_t)((u + 0x004afb0du) >> 23) - 127;
    float z = k_bits_float(u - ((uint32_t)e << 23)) - 1.0f;
    float p = K_LOG2[K_LOG2_N - 1];
    for (int i = K_LOG2_N - 2; i >= 0; i--) p = fmaf(p, z, K_LOG2[i]);
    *k = e;
    return z * p;
}

/* 2^u for u in [−126, 126] */
static inline float k_exp2(float u)
{
    float n = floorf(u + 0.5f), f = u - n;
    float p = K_EXP2[K_EXP2_N - 1];
    for (int i = K_EXP2_N - 2; i >= 0; i--) p = fmaf(p, f, K_EXP2[i]);
    return p * k_bits_float((uint32_t)((int32_t)n + 127) << 23);
}

/* One pixel's colour, luminance and t; 0 when it is black (not counted, mapped to 0). */
static inline int k_decode(const kparams *kp, const unsigned char *q, float c[3], float *y,
                           float *t)
{
    float m0 = (float)q[0], m1 = (float)q[1], m2 = (float)q[2];
    for (int k = 0; k < 3; k++)
        c[k] = fmaf(kp->m[k][2], m2, fmaf(kp->m[k][1], m1, fmaf(kp->m[k][0], m0, kp->o[k])));
    float yy = fmaf(kp->w[2], m2, fmaf(kp->w[1], m1, fmaf(kp->w[0], m0, kp->wo)));
    if (q[3] == 0 || !(yy > K_YTINY)) return 0;
    int32_t e;
    float lg = k_log2m(yy, &e);
    *y = yy;
    *t = (float)(e + (int32_t)q[3] - 136) + lg;
    return 1;
}

static inline float k_bin(const kparams *kp, float t) { return fmaf(t, kp->a1, kp->b1); }

/* round(255 v^(1/γ)) through fast_tables' c8/t8 (the cell of v's exponent and 9 mantissa
 * bits, one comparison with the cell's step), v clamped to [2^-40, 1): exact up to the
 * threshold's single-precision rounding (3e-8). */
static inline unsigned char k_code(const kparams *kp, float v)
{
    v = k_min(k_max(v, 0x1p-40f), 0x1.fffffep-1f);
    uint32_t u;
    memcpy(&u, &v, sizeof u);
    int32_t j = (int32_t)(u >> 14) - K_CODE0;
    return (unsigned char)(kp->c8[j] + (v >= kp->t8[j]));
}

/* Pass 2 for one pixel: three 8-bit codes. */
static inline void k_pixel(const kparams *kp, const unsigned char *q, unsigned char *out)
{
    float c[3], y, t;
    if (!k_decode(kp, q, c, &y, &t) || !(k_bin(kp, t) >= 0.0f)) {
        out[0] = out[1] = out[2] = 0;
        return;
    }
    float x = k_min(k_max(fmaf(t, kp->sd, kp->so), 0.0f), kp->xmax);
    int32_t i = (int32_t)x;
    float fr = x - (float)i, a = kp->tab[i];
    float d = fmaf(fr, kp->tab[i + 1] - a, a);
    float qd = d / y;
    if (kp->mesopic && t + kp->tl_off < kp->tl_hi) {  /* below MESUPPER: blend */
        float tl = k_max(t + kp->tl_off, kp->tl_lo);
        float pf = k_min(k_max(fmaf(k_exp2(tl), kp->pfa, kp->pfb), 0.0f), 1.0f);
        float s = fmaf(84.0f / 256, c[2], fmaf(156.0f / 256, c[1], 16.0f / 256 * c[0]));
        for (int k = 0; k < 3; k++) c[k] = fmaf(pf, c[k] - s, s);
    }
    for (int k = 0; k < 3; k++) out[k] = k_code(kp, c[k] * qd);
}

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#define K_AVX2 __attribute__((target("avx2,fma")))

K_AVX2 static inline __m256 k8_log2m(__m256 v, __m256i *k)
{
    __m256i u = _mm256_castps_si256(v);
    __m256i e = _mm256_sub_epi32(
        _mm256_srli_epi32(_mm256_add_epi32(u, _mm256_set1_epi32(0x004afb0d)), 23),
        _mm256_set1_epi32(127));
    __m256 z = _mm256_sub_ps(_mm256_castsi256_ps(_mm256_sub_epi32(u, _mm256_slli_epi32(e, 23))),
                             _mm256_set1_ps(1.0f));
    __m256 p = _mm256_set1_ps(K_LOG2[K_LOG2_N - 1]);
    for (int i = K_LOG2_N - 2; i >= 0; i--) p = _mm256_fmadd_ps(p, z, _mm256_set1_ps(K_LOG2[i]));
    *k = e;
    return _mm256_mul_ps(z, p);
}

K_AVX2 static inline __m256 k8_exp2(__m256 u)
{
    __m256 n = _mm256_floor_ps(_mm256_add_ps(u, _mm256_set1_ps(0.5f)));
    __m256 f = _mm256_sub_ps(u, n);
    __m256 p = _mm256_set1_ps(K_EXP2[K_EXP2_N - 1]);
    for (int i = K_EXP2_N - 2; i >= 0; i--) p = _mm256_fmadd_ps(p, f, _mm256_set1_ps(K_EXP2[i]));
    __m256i s = _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvttps_epi32(n), _mm256_set1_epi32(127)),
                                  23);
    return _mm256_mul_ps(p, _mm256_castsi256_ps(s));
}

/* Eight pixels: colour, y, t and the mask of the ones that are not black. */
K_AVX2 static inline __m256 k8_decode(const kparams *kp, const unsigned char *q, __m256 c[3],
                                      __m256 *y, __m256 *t)
{
    __m256i px = _mm256_loadu_si256((const __m256i *)(const void *)q);
    __m256i ff = _mm256_set1_epi32(0xff);
    __m256 m0 = _mm256_cvtepi32_ps(_mm256_and_si256(px, ff));
    __m256 m1 = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(px, 8), ff));
    __m256 m2 = _mm256_cvtepi32_ps(_mm256_and_si256(_mm256_srli_epi32(px, 16), ff));
    __m256i ex = _mm256_srli_epi32(px, 24);
    for (int k = 0; k < 3; k++)
        c[k] = _mm256_fmadd_ps(_mm256_set1_ps(kp->m[k][2]), m2,
               _mm256_fmadd_ps(_mm256_set1_ps(kp->m[k][1]), m1,
               _mm256_fmadd_ps(_mm256_set1_ps(kp->m[k][0]), m0, _mm256_set1_ps(kp->o[k]))));
    __m256 yy = _mm256_fmadd_ps(_mm256_set1_ps(kp->w[2]), m2,
                _mm256_fmadd_ps(_mm256_set1_ps(kp->w[1]), m1,
                _mm256_fmadd_ps(_mm256_set1_ps(kp->w[0]), m0, _mm256_set1_ps(kp->wo))));
    __m256 ok = _mm256_and_ps(
        _mm256_cmp_ps(yy, _mm256_set1_ps(K_YTINY), _CMP_GT_OQ),
        _mm256_castsi256_ps(_mm256_xor_si256(_mm256_cmpeq_epi32(ex, _mm256_setzero_si256()),
                                             _mm256_set1_epi32(-1))));
    yy = _mm256_blendv_ps(_mm256_set1_ps(1.0f), yy, ok);  /* black lanes: harmless values */
    __m256i e;
    __m256 lg = k8_log2m(yy, &e);
    *y = yy;
    *t = _mm256_add_ps(_mm256_cvtepi32_ps(_mm256_sub_epi32(_mm256_add_epi32(e, ex),
                                                           _mm256_set1_epi32(136))), lg);
    return ok;
}

K_AVX2 static inline __m256i k8_code(const kparams *kp, __m256 v)
{
    v = _mm256_min_ps(_mm256_max_ps(v, _mm256_set1_ps(0x1p-40f)),
                      _mm256_set1_ps(0x1.fffffep-1f));
    __m256i j = _mm256_sub_epi32(_mm256_srli_epi32(_mm256_castps_si256(v), 14),
                                 _mm256_set1_epi32(K_CODE0));
    __m256i c = _mm256_and_si256(_mm256_i32gather_epi32((const int *)(const void *)kp->c8, j, 1),
                                 _mm256_set1_epi32(0xff));
    __m256 t = _mm256_i32gather_ps(kp->t8, j, 4);
    /* v ≥ t: the mask is −1, so subtract it */
    return _mm256_sub_epi32(c, _mm256_castps_si256(_mm256_cmp_ps(v, t, _CMP_GE_OQ)));
}

K_AVX2 static void k8_row2(const kparams *kp, const unsigned char *q, int n, unsigned char *out)
{
    int x = 0;
    float vb[3][64];  /* blocks of up to 64 pixels in two loops: short chains overlap */
    while (x + 8 <= n) {
    int nb = (n - x) / 8 < 8 ? (n - x) / 8 : 8;
    for (int jb = 0; jb < nb; jb++, q += 32) {
        __m256 c[3], y, t;
        __m256 ok = k8_decode(kp, q, c, &y, &t);
        ok = _mm256_and_ps(ok, _mm256_cmp_ps(_mm256_fmadd_ps(t, _mm256_set1_ps(kp->a1),
                                                             _mm256_set1_ps(kp->b1)),
                                             _mm256_setzero_ps(), _CMP_GE_OQ));
        __m256 xx = _mm256_min_ps(_mm256_max_ps(_mm256_fmadd_ps(t, _mm256_set1_ps(kp->sd),
                                                                _mm256_set1_ps(kp->so)),
                                                _mm256_setzero_ps()), _mm256_set1_ps(kp->xmax));
        __m256i i = _mm256_cvttps_epi32(xx);
        __m256 fr = _mm256_sub_ps(xx, _mm256_cvtepi32_ps(i));
        __m256 a = _mm256_i32gather_ps(kp->tab, i, 4);
        __m256 b = _mm256_i32gather_ps(kp->tab + 1, i, 4);
        __m256 d = _mm256_fmadd_ps(fr, _mm256_sub_ps(b, a), a);
        __m256 qd = _mm256_and_ps(_mm256_div_ps(d, y), ok);  /* black: every v is 0 */
        __m256 tl = _mm256_add_ps(t, _mm256_set1_ps(kp->tl_off));
        __m256 dark = _mm256_cmp_ps(tl, _mm256_set1_ps(kp->tl_hi), _CMP_LT_OQ);
        if (kp->mesopic && _mm256_movemask_ps(dark)) {  /* a lane below MESUPPER: blend */
            tl = _mm256_max_ps(tl, _mm256_set1_ps(kp->tl_lo));
            __m256 pf = _mm256_min_ps(_mm256_max_ps(_mm256_fmadd_ps(k8_exp2(tl),
                                                                    _mm256_set1_ps(kp->pfa),
                                                                    _mm256_set1_ps(kp->pfb)),
                                                    _mm256_setzero_ps()), _mm256_set1_ps(1.0f));
            __m256 s = _mm256_fmadd_ps(_mm256_set1_ps(84.0f / 256), c[2],
                       _mm256_fmadd_ps(_mm256_set1_ps(156.0f / 256), c[1],
                                       _mm256_mul_ps(_mm256_set1_ps(16.0f / 256), c[0])));
            for (int k = 0; k < 3; k++)
                c[k] = _mm256_blendv_ps(c[k], _mm256_fmadd_ps(pf, _mm256_sub_ps(c[k], s), s),
                                        dark);
        }
        for (int k = 0; k < 3; k++) _mm256_storeu_ps(vb[k] + 8 * jb, _mm256_mul_ps(c[k], qd));
    }
    for (int jb = 0; jb < nb; jb++, out += 24) {
        __m256i r = k8_code(kp, _mm256_loadu_ps(vb[0] + 8 * jb));
        __m256i g = k8_code(kp, _mm256_loadu_ps(vb[1] + 8 * jb));
        __m256i bl = k8_code(kp, _mm256_loadu_ps(vb[2] + 8 * jb));
        __m256i px = _mm256_or_si256(r, _mm256_or_si256(_mm256_slli_epi32(g, 8),
                                                        _mm256_slli_epi32(bl, 16)));
        px = _mm256_shuffle_epi8(px, _mm256_setr_epi8(0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14,
                                                      -1, -1, -1, -1, 0, 1, 2, 4, 5, 6, 8, 9,
                                                      10, 12, 13, 14, -1, -1, -1, -1));
        unsigned char tmp[32];
        _mm256_storeu_si256((__m256i *)(void *)tmp, px);
        memcpy(out, tmp, 12);
        memcpy(out + 12, tmp + 16, 12);
    }
    x += 8 * nb;
    }
    for (; x < n; x++, q += 4, out += 3) k_pixel(kp, q, out);
}

/* Pass 1, eight pixels at a time: bins (−1: not counted) and the range of t. */
K_AVX2 static void k8_row1(const kparams *kp, const unsigned char *q, int n, int32_t *bins,
                           float *tmin, float *tmax)
{
    __m256 lo = _mm256_set1_ps(*tmin), hi = _mm256_set1_ps(*tmax);
    int x = 0;
    for (; x + 8 <= n; x += 8, q += 32) {
        __m256 c[3], y, t;
        __m256 ok = k8_decode(kp, q, c, &y, &t);
        __m256 xb = _mm256_fmadd_ps(t, _mm256_set1_ps(kp->a1), _mm256_set1_ps(kp->b1));
        ok = _mm256_and_ps(ok, _mm256_cmp_ps(xb, _mm256_setzero_ps(), _CMP_GE_OQ));
        xb = _mm256_min_ps(xb, _mm256_set1_ps(kp->nb1));
        __m256i bi = _mm256_blendv_epi8(_mm256_set1_epi32(-1), _mm256_cvttps_epi32(xb),
                                        _mm256_castps_si256(ok));
        _mm256_storeu_si256((__m256i *)(void *)(bins + x), bi);
        lo = _mm256_min_ps(lo, _mm256_blendv_ps(_mm256_set1_ps(HUGE_VALF), t, ok));
        hi = _mm256_max_ps(hi, _mm256_blendv_ps(_mm256_set1_ps(-HUGE_VALF), t, ok));
    }
    float l[8], h[8];
    _mm256_storeu_ps(l, lo);
    _mm256_storeu_ps(h, hi);
    for (int k = 0; k < 8; k++) {
        *tmin = k_min(*tmin, l[k]);
        *tmax = k_max(*tmax, h[k]);
    }
    for (; x < n; x++, q += 4) {
        float c[3], y, t;
        float xb = 0;
        int ok = k_decode(kp, q, c, &y, &t) && (xb = k_bin(kp, t)) >= 0.0f;
        bins[x] = ok ? (int32_t)k_min(xb, kp->nb1) : -1;
        if (ok) {
            *tmin = k_min(*tmin, t);
            *tmax = k_max(*tmax, t);
        }
    }
}

static int k_have_avx2(void)
{
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}
#else
static int k_have_avx2(void) { return 0; }
#endif

static void k_row1(const kparams *kp, int simd, const unsigned char *q, int n, int32_t *bins,
                   float *tmin, float *tmax)
{
#if defined(__GNUC__) && defined(__x86_64__)
    if (simd) {
        k8_row1(kp, q, n, bins, tmin, tmax);
        return;
    }
#endif
    (void)simd;
    for (int x = 0; x < n; x++, q += 4) {
        float c[3], y, t;
        float xb = 0;
        int ok = k_decode(kp, q, c, &y, &t) && (xb = k_bin(kp, t)) >= 0.0f;
        bins[x] = ok ? (int32_t)k_min(xb, kp->nb1) : -1;
        if (ok) {
            *tmin = k_min(*tmin, t);
            *tmax = k_max(*tmax, t);
        }
    }
}

static void k_row2(const kparams *kp, int simd, const unsigned char *q, int n,
                   unsigned char *out)
{
#if defined(__GNUC__) && defined(__x86_64__)
    if (simd) {
        k8_row2(kp, q, n, out);
        return;
    }
#endif
    (void)simd;
    for (int x = 0; x < n; x++, q += 4, out += 3) k_pixel(kp, q, out);
}

/* ------------------------------------------------------------------ the two passes */

#define WSCALE (1 << 20)  /* -w: histogram weights in fixed point, so sums are exact */
#define DSTEP  4          /* float display-fraction table: entries per brightness unit */

typedef struct {
    const options *o;
    const picture *p;
    /* compat */
    compat_tables *ct;
    int *lumap;
    int32_t lbmin, lbmax;
    /* float */
    fast_tables *ft;
    mat3 m;
    int need;
    double clf[3], inpsf, lninpsf;
    int64_t *roww;        /* -w: fixed-point weight of each visual row */
    double *dl;           /* display fraction at bmin + k / DSTEP */
    size_t ndl;
    double dbmin;
    kparams kp;           /* the single-precision kernel: pass 1, and pass 2 when `kernel` */
    int kernel, simd, exact;
    float *ktab;          /* the kernel's table (kp.tab) */
    const mapping *mp;    /* -exact: the mapping itself */
    const histogram *hg;
    /* both */
    size_t nbins;         /* full-range histogram: bin i holds MINBRT + 16 i … + 16 */
} engine;

/* Rows handed from the reading thread to the first-pass workers, in blocks. */
#define FEED_ROWS 16
typedef struct {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int ready;   /* rows read so far */
    int next;    /* first row of the next block to hand out */
    int stop;    /* reading failed */
} feed;

typedef struct {
    const engine *en;
    int y0, y1;           /* stored rows */
    int64_t *hist;        /* pass 1 */
    int32_t *bins;        /* pass 1, default mode: one row's bins */
    feed *feed;
    double bmin, bmax;
    float tmin, tmax;     /* pass 1, default mode: the range of t */
    unsigned char *out;   /* pass 2: rows y0…y1−1 of TIFF samples */
    size_t stride;
} work;

/* Float decoding: display RGB of a pixel and its luminance (radiance units); 0 = black. */
static inline double float_pixel(const engine *en, const unsigned char *q, double c[3])
{
    if (q[3] == 0) return 0;
    double s = en->ft->pow2[q[3]], r = (q[0] + 0.5) * s, g = (q[1] + 0.5) * s,
           b = (q[2] + 0.5) * s;
    if (en->need) {
        const double (*m)[3] = en->m.a;
        c[0] = m[0][0] * r + m[0][1] * g + m[0][2] * b;
        c[1] = m[1][0] * r + m[1][1] * g + m[1][2] * b;
        c[2] = m[2][0] * r + m[2][1] * g + m[2][2] * b;
    } else {
        c[0] = r;
        c[1] = g;
        c[2] = b;
    }
    double y = en->clf[0] * c[0] + en->clf[1] * c[1] + en->clf[2] * c[2];
    return y > 1e-300 ? y : 0;
}

/* Pass 1 over stored rows y0…y1−1: the worker's histogram and brightness range. */
static void pass1_rows(work *wk, const engine *en, int y0, int y1)
{
    const picture *p = en->p;
    int cm[3], ls;
    for (int y = y0; y < y1; y++) {
        const unsigned char *q = pic_row(p, y);
        if (!en->ct) {  /* default mode: the kernel's bins, then the counts */
            k_row1(&en->kp, en->simd, q, p->w, wk->bins, &wk->tmin, &wk->tmax);
            const int32_t *bins = wk->bins;
            int64_t *h = wk->hist;
            if (!en->roww) {
                for (int x = 0; x < p->w; x++)
                    if (bins[x] >= 0) h[bins[x]]++;
            } else if (p->xmajor) {
                for (int x = 0; x < p->w; x++)
                    if (bins[x] >= 0) h[bins[x]] += en->roww[x];
            } else {
                int64_t rw = en->roww[y];
                for (int x = 0; x < p->w; x++)
                    if (bins[x] >= 0) h[bins[x]] += rw;
            }
            continue;
        }
        for (int x = 0; x < p->w; x++, q += 4) {
            int32_t ib = compat_brt(en->ct, q, cm, &ls);
            if (ib == NOBRT) continue;
            size_t bin = (size_t)(ib - MINBRT) / HISTEP;
            if (bin >= en->nbins) bin = en->nbins - 1;
            wk->hist[bin]++;
            if (ib < wk->bmin) wk->bmin = ib;
            if (ib > wk->bmax) wk->bmax = ib;
        }
    }
}

/* A pass-1 worker: takes blocks of rows as the reading thread makes them ready. */
static void *pass1(void *arg)
{
    work *wk = arg;
    const engine enc = *wk->en;
    const engine *en = &enc;
    const picture *p = en->p;
    feed *fd = wk->feed;
    for (;;) {
        pthread_mutex_lock(&fd->mu);
        int y0 = fd->next, y1 = y0 + FEED_ROWS < p->h ? y0 + FEED_ROWS : p->h;
        if (y0 >= p->h || fd->stop) {
            pthread_mutex_unlock(&fd->mu);
            break;
        }
        fd->next = y1;
        while (fd->ready < y1 && !fd->stop) pthread_cond_wait(&fd->cv, &fd->mu);
        int stop = fd->stop;
        pthread_mutex_unlock(&fd->mu);
        if (stop) break;
        pass1_rows(wk, en, y0, y1);
    }
    return NULL;
}

static void *pass2_compat(void *arg)
{
    const work *wk = arg;
    const engine enc = *wk->en;  /* a local copy: the row writes cannot alias it */
    const engine *en = &enc;
    const compat_tables *t = en->ct;
    const options oc = *en->o, *o = &oc;
    const picture *p = en->p;
    int cm[3], ls;
    unsigned char cs[3];
    for (int y = wk->y0; y < wk->y1; y++) {
        const unsigned char *q = pic_row(p, y);
        unsigned char *row = wk->out + (size_t)(y - wk->y0) * wk->stride;
        for (int x = 0; x < p->w; x++, q += 4) {
            int32_t b = compat_brt(t, q, cm, &ls);
            if (b == NOBRT) {
                if (o->bw) row[x] = 0;
                else row[3 * x] = row[3 * x + 1] = row[3 * x + 2] = 0;
                continue;
            }
            if (b < en->lbmin) b = en->lbmin;  /* cannot happen: pass 1 saw every pixel */
            int lv = en->lumap[(b > en->lbmax ? en->lbmax : b) - en->lbmin];
            if (o->bw) {
                int v = lv >> 4;
                row[x] = (unsigned char)(v > 255 ? 255 : v);
                continue;
            }
            compat_chroma(t, o, b, cm, ls, cs);
            for (int k = 0; k < 3; k++) {
                uint64_t v = (uint64_t)cs[k] * (uint64_t)lv;
                if (v >= 256 * (uint64_t)t->cdiv[k]) row[3 * x + k] = 255;
                else {
                    v = (v * t->rcdiv[k]) >> 40;  /* = cs·lv / cdiv, exactly */
                    row[3 * x + k] = (unsigned char)(v > 255 ? 255 : v);
                }
            }
        }
    }
    return NULL;
}

static void *pass2_kernel(void *arg)
{
    const work *wk = arg;
    const engine en = *wk->en;  /* a local copy: the row writes cannot alias it */
    const picture *p = en.p;
    for (int y = wk->y0; y < wk->y1; y++)
        k_row2(&en.kp, en.simd, pic_row(p, y), p->w,
               wk->out + (size_t)(y - wk->y0) * wk->stride);
    return NULL;
}

static void *pass2_float(void *arg)
{
    const work *wk = arg;
    const engine en = *wk->en;  /* a local copy: the row writes cannot alias it */
    const picture *p = en.p;
    const fast_tables *ft = en.ft;
    const int bw = en.o->bw, mesopic = en.o->mesopic, bits16 = en.o->bits16, spp = bw ? 1 : 3;
    const int w = p->w;
    const double full = bits16 ? 65535.0 : 255.0, dmax = (double)(en.ndl - 2);
    double c[3];
    for (int y = wk->y0; y < wk->y1; y++) {
        const unsigned char *q = pic_row(p, y);
        unsigned char *row = wk->out + (size_t)(y - wk->y0) * wk->stride;
        for (int x = 0; x < w; x++, q += 4) {
            double out[3] = {0, 0, 0};
            double lum = float_pixel(&en, q, c);
            double b = lum > 0 ? BRTSCALE * ((en.exact ? log(lum) : fast_ln(ft, lum)) +
                                             en.lninpsf) : -HUGE_VAL;
            if (b >= MINBRT) {
                double d;
                if (en.exact || bits16) {  /* the table's error would show in 16 bits */
                    d = display_fraction(en.mp, en.hg, en.o, b);
                } else {
                    double t = (b - en.dbmin) * DSTEP;
                    if (t < 0) t = 0;
                    if (t > dmax) t = dmax;
                    size_t k = (size_t)t;
                    double fr = t - (double)k;
                    d = en.dl[k] + fr * (en.dl[k + 1] - en.dl[k]);
                }
                if (bw) c[0] = c[1] = c[2] = lum;
                if (mesopic) {
                    double lw = lum * en.inpsf;  /* cd/m² */
                    if (lw < MESUPPER) {
                        double s = (16 * c[0] + 156 * c[1] + 84 * c[2]) / 256;
                        double pf = lw < MESLOWER ? 0 : (lw - MESLOWER) / (MESUPPER - MESLOWER);
                        for (int k2 = 0; k2 < 3; k2++) c[k2] = s + pf * (c[k2] - s);
                    }
                }
                double dl = d / lum;
                if (!bits16 && !en.exact) {
                    for (int k2 = 0; k2 < spp; k2++)
                        row[(size_t)x * spp + k2] = gamma8(ft, dl * c[k2]);
                    continue;
                }
                for (int k2 = 0; k2 < spp; k2++) {
                    double v = dl * c[k2];
                    out[k2] = !en.exact ? fast_gamma(ft, v)
                              : v > 0 ? (v < 1 ? pow(v, ft->ig) : 1) : 0;
                }
            }
            if (bits16) {
                for (int k2 = 0; k2 < spp; k2++) {
                    uint16_t s16 = (uint16_t)(out[k2] * full + 0.5);  /* out in [0, 1] */
                    memcpy(row + 2 * ((size_t)x * spp + k2), &s16, 2);
                }
            } else {
                for (int k2 = 0; k2 < spp; k2++)
                    row[(size_t)x * spp + k2] = (unsigned char)(out[k2] * full + 0.5);
            }
        }
    }
    return NULL;
}

/* Starts fn on work items first…n−1 in threads; join_parallel waits for them (and runs
 * here any that could not be started). */
static void start_parallel(void *(*fn)(void *), work *wk, int first, int n, pthread_t *tid,
                           int *started)
{
    for (int i = first; i < n; i++) started[i] = pthread_create(&tid[i], NULL, fn, &wk[i]) == 0;
}

static void join_parallel(void *(*fn)(void *), work *wk, int first, int n, pthread_t *tid,
                          const int *started)
{
    for (int i = first; i < n; i++) {
        if (started[i]) pthread_join(tid[i], NULL);
        else fn(&wk[i]);
    }
}

/* Splits rows y0…y1 over n work items. */
static void split_rows(work *wk, int n, int y0, int y1)
{
    for (int i = 0; i < n; i++) {
        wk[i].y0 = y0 + (int)((int64_t)(y1 - y0) * i / n);
        wk[i].y1 = y0 + (int)((int64_t)(y1 - y0) * (i + 1) / n);
    }
}

/* The kernel's mapping table over t in [tmin, tmax] (see the kernel's comment), and whether
 * pass 2 takes the kernel: 8-bit RGB, not -exact, γ and Ld in its range, a table of at most
 * K_MAXNODES nodes.  −1: out of memory. */
static int kernel_table(engine *en, const mapping *mp, const histogram *hg, const options *o,
                        float tmin, float tmax, float **tabp)
{
    kparams *kp = &en->kp;
    en->kernel = 0;
    if (o->bw || o->bits16 || o->exact || !en->ft->fast8 || !(o->ldyn < 1e30)) return 0;
    double span = (double)tmax - (double)tmin, sd;
    size_t nd;
    if (mp->linear) {
        sd = K_LINSTEP * BRTSCALE * LN2;  /* nodes per unit of t */
        if (span * sd > K_MAXNODES) return 0;
        nd = (size_t)(span * sd) + 2;
    } else {
        if (!(span > 0) || (size_t)hg->len * K_SUB >= K_MAXNODES) return 0;
        nd = (size_t)hg->len * K_SUB + 1;
        sd = (double)hg->len * K_SUB / span;
    }
    float *tab = malloc((nd + 1) * sizeof *tab);
    if (!tab) return -1;
    for (size_t i = 0; i < nd; i++) {
        if (mp->linear) {
            double b = BRTSCALE * (((double)tmin + (double)i / sd) * LN2 + en->lninpsf);
            tab[i] = (float)display_fraction(mp, hg, o, b);
        } else {  /* node i: i/K_SUB of the way along the stretched bins */
            size_t j = i / K_SUB;
            double fr = (double)(i % K_SUB) / K_SUB;
            double pp = (1 - fr) * mp->cumf[j] + fr * mp->cumf[j + 1];
            tab[i] = (float)((exp(log(o->ldyn) * pp) - 1) / (o->ldyn - 1));
        }
    }
    tab[nd] = tab[nd - 1];
    *tabp = tab;
    kp->tab = tab;
    kp->sd = (float)sd;
    kp->so = (float)(-(double)tmin * sd);
    kp->xmax = (float)(nd - 1);
    kp->mesopic = o->mesopic;
    kp->tl_off = (float)log2(en->inpsf);
    kp->tl_lo = (float)(log2(MESLOWER) - 1);
    kp->tl_hi = (float)log2(MESUPPER);
    kp->pfa = (float)(1 / (MESUPPER - MESLOWER));
    kp->pfb = (float)(-MESLOWER / (MESUPPER - MESLOWER));
    kp->c8 = en->ft->c8;
    kp->t8 = en->ft->t8;
    en->kernel = 1;
    return 0;
}

static int tone_map(const options *o, picture *p, const colour_space *cspace,
                    tiff_out *to, errbuf *e)
{
    engine en;
    memset(&en, 0, sizeof en);
    en.o = o;
    en.p = p;
    compat_tables *ct = NULL;
    fast_tables *ft = NULL;
    work wk[MAX_THREADS];
    int nt = o->threads, rc = -1;
    memset(wk, 0, sizeof wk);
    histogram hg = {0};
    mapping mp = {0};
    unsigned char *buf = NULL;
    /* the highest brightness any pixel can have, to size a full-range histogram */
    double bhi;
    if (o->compat) {
        ct = malloc(sizeof *ct);
        if (!ct) goto nomem;
        compat_setup(ct, cspace, o, p->exposure);
        en.ct = ct;
        bhi = ct->logi[255] + ct->brte[255] + ct->inpsfb;
    } else {
        ft = malloc(sizeof *ft);
        if (!ft) goto nomem;
        fast_setup(ft, o->gamma);
        en.ft = ft;
        en.m = cspace->m;
        en.need = cspace->need;
        memcpy(en.clf, cspace->clf, sizeof en.clf);
        en.inpsf = cspace->efficacy / p->exposure;
        en.lninpsf = log(en.inpsf);
        double ymax = 0;
        for (int i = 0; i < 3; i++) {
            double rs = 0;
            for (int j = 0; j < 3; j++) rs += fabs(cspace->m.a[i][j]);
            ymax += fabs(cspace->clf[i]) * rs;
        }
        bhi = BRTSCALE * (en.lninpsf + log(ymax > 0 ? ymax : 1) + 128 * LN2) + HISTEP;
    }
    if (bhi < MINBRT) {
        black_error(o, e);
        goto done;
    }
    if (bhi - MINBRT > 16e6) {
        snprintf(e->msg, sizeof e->msg, "EXPOSURE %g gives an unusable brightness range",
                 p->exposure);
        goto done;
    }
    en.nbins = (size_t)((bhi - MINBRT) / HISTEP) + 2;
    if (!o->compat) {  /* the kernel's decoding and binning (pass 1 of the default mode) */
        kparams *kp = &en.kp;
        for (int k = 0; k < 3; k++) {
            double os = 0;
            for (int j = 0; j < 3; j++) {
                kp->m[k][j] = (float)cspace->m.a[k][j];
                os += cspace->m.a[k][j];
            }
            kp->o[k] = (float)(0.5 * os);
        }
        double ws = 0;
        for (int j = 0; j < 3; j++) {
            double wj = 0;
            for (int k = 0; k < 3; k++) wj += cspace->clf[k] * cspace->m.a[k][j];
            kp->w[j] = (float)wj;
            ws += wj;
        }
        kp->wo = (float)(0.5 * ws);
        kp->a1 = (float)(BRTSCALE * LN2 / HISTEP);
        kp->b1 = (float)((BRTSCALE * en.lninpsf - MINBRT) / HISTEP);
        kp->nb1 = (float)(en.nbins - 1);
        en.simd = !o->portable && k_have_avx2();
        en.exact = o->exact;
    }
    if (o->weight) {
        int vn = p->xmajor ? p->w : p->h;
        en.roww = malloc((size_t)vn * sizeof *en.roww);
        if (!en.roww) goto nomem;
        double wsum = 0;
        for (int v = 0; v < vn; v++) wsum += row_weight(v, vn, o->stack);
        for (int v = 0; v < vn; v++)
            en.roww[v] = llround(row_weight(v, vn, o->stack) * vn / wsum * WSCALE);
    }
    /* pass 1, while the picture is read: the histogram (each worker its own, summed
     * exactly); this thread reads rows and hands them out in blocks, then helps */
    feed fd = {PTHREAD_MUTEX_INITIALIZER, PTHREAD_COND_INITIALIZER, 0, 0, 0};
    for (int i = 0; i < nt; i++) {
        wk[i].en = &en;
        wk[i].feed = &fd;
        wk[i].bmin = wk[i].tmin = HUGE_VALF;
        wk[i].bmax = wk[i].tmax = -HUGE_VALF;
        wk[i].hist = calloc(en.nbins, sizeof *wk[i].hist);
        if (!wk[i].hist) goto nomem;
        if (!o->compat) {
            wk[i].bins = malloc((size_t)p->w * sizeof *wk[i].bins);
            if (!wk[i].bins) goto nomem;
        }
    }
    {
        pthread_t tid[MAX_THREADS];
        int started[MAX_THREADS] = {0};
        start_parallel(pass1, wk, 1, nt, tid, started);
        int bad = 0;
        /* hold the stream's lock: getc() then skips the per-byte locking it does once a
         * process has threads */
        flockfile(p->fp);
        for (int y = 0; y < p->h && !bad; y++) {
            bad = read_row(p, y, e) < 0;
            if (nt == 1 && !bad && ((y + 1) % FEED_ROWS == 0 || y + 1 == p->h)) {
                /* alone: count each block while it is still in the cache */
                int b0 = y / FEED_ROWS * FEED_ROWS;
                pass1_rows(&wk[0], &en, b0, y + 1);
                fd.next = y + 1;
            } else if (bad || (y + 1) % FEED_ROWS == 0 || y + 1 == p->h) {
                pthread_mutex_lock(&fd.mu);
                fd.ready = y + 1;
                fd.stop = bad;
                pthread_cond_broadcast(&fd.cv);
                pthread_mutex_unlock(&fd.mu);
            }
        }
        funlockfile(p->fp);
        if (!bad) pass1(&wk[0]);
        join_parallel(pass1, wk, 1, nt, tid, started);
        if (bad) goto done;
    }
    double bmin = HUGE_VAL, bmax = -HUGE_VAL;
    float tmin = HUGE_VALF, tmax = -HUGE_VALF;
    for (int i = 0; i < nt; i++) {
        if (wk[i].bmin < bmin) bmin = wk[i].bmin;
        if (wk[i].bmax > bmax) bmax = wk[i].bmax;
        tmin = k_min(tmin, wk[i].tmin);
        tmax = k_max(tmax, wk[i].tmax);
        if (i)
            for (size_t k = 0; k < en.nbins; k++) wk[0].hist[k] += wk[i].hist[k];
    }
    if (!o->compat && tmin <= tmax) {  /* t = log2 Y → brightness; bins as the kernel's */
        bmin = BRTSCALE * ((double)tmin * LN2 + en.lninpsf);
        bmax = BRTSCALE * ((double)tmax * LN2 + en.lninpsf);
    }
    if (!(bmin <= bmax)) {
        black_error(o, e);
        goto done;
    }
    if (hist_alloc(&hg, bmin, bmax, e) < 0) goto done;
    if (!o->compat) {  /* the bins holding the darkest and the brightest pixel */
        int i0 = (int)k_min(k_bin(&en.kp, tmin), en.kp.nb1);
        int i1 = (int)k_min(k_bin(&en.kp, tmax), en.kp.nb1);
        hg.brt0 = MINBRT + i0 * HISTEP;
        hg.len = i1 - i0 + 1;
        free(hg.h);
        hg.h = calloc((size_t)hg.len, sizeof *hg.h);
        if (!hg.h) goto nomem;
    }
    {
        size_t i0 = (size_t)(hg.brt0 - MINBRT) / HISTEP;
        double scale = o->weight ? 1.0 / WSCALE : 1.0;
        for (int i = 0; i < hg.len; i++)
            hg.h[i] = i0 + (size_t)i < en.nbins ? (double)wk[0].hist[i0 + (size_t)i] * scale : 0;
    }
    if (compute_mapping(&hg, o, !o->weight, &mp, e) < 0) goto done;
    /* the mapping as a table over brightness */
    if (o->compat) {
        en.lbmin = (int32_t)bmin;
        en.lbmax = (int32_t)bmax;
        size_t nl = (size_t)(en.lbmax - en.lbmin) + 1;
        en.lumap = malloc(nl * sizeof *en.lumap);
        if (!en.lumap) goto nomem;
        for (size_t i = 0; i < nl; i++) {
            double d;
            if (mp.linear) {
                d = display_fraction(&mp, &hg, o, bmin + (double)i);
            } else {  /* normtiff's interpolation of the cumulative histogram */
                double x = bmax > bmin ? (double)i / (bmax - bmin) * hg.len : 0;
                int j = (int)x;
                x -= j;
                double pp = (1 - x) * mp.cumf[j] + x * mp.cumf[j + 1];
                double ldmin = o->lmax / o->ldyn;
                double ld = ldmin * exp(log(o->ldyn) * pp);
                d = (ld - ldmin) / (o->lmax - ldmin);
            }
            double v = d > 0 ? LUMAPRES * pow(d, 1.0 / o->gamma) : 0;
            en.lumap[i] = v < 1 << 22 ? (int)v : 1 << 22;
        }
    } else if (kernel_table(&en, &mp, &hg, o, tmin, tmax, &en.ktab) < 0) {
        goto nomem;
    } else if (!en.kernel && !en.exact && !o->bits16) {
        en.dbmin = bmin;
        en.ndl = (size_t)((bmax - bmin) * DSTEP) + 3;
        en.dl = malloc(en.ndl * sizeof *en.dl);
        if (!en.dl) goto nomem;
        for (size_t k = 0; k < en.ndl; k++)
            en.dl[k] = display_fraction(&mp, &hg, o, bmin + (double)k / DSTEP);
    }
    /* pass 2: map chunks of rows in parallel; this thread writes chunk k while the
     * workers map chunk k + 1 */
    int spp = o->bw ? 1 : 3;
    size_t stride = (size_t)p->w * spp * (o->bits16 ? 2 : 1);
    int chunk = (int)((1u << 20) / stride);  /* 1 MiB chunks: 2 MiB in all */
    if (chunk < nt) chunk = nt;
    if (chunk > p->h) chunk = p->h;
    buf = malloc(2 * stride * (size_t)chunk);
    if (!buf) goto nomem;
    void *(*fn)(void *) = o->compat ? pass2_compat : en.kernel ? pass2_kernel : pass2_float;
    en.mp = &mp;
    en.hg = &hg;
    pthread_t tid[MAX_THREADS];
    int started[MAX_THREADS] = {0};
    rc = 0;
    for (int k = 0, y0 = 0; y0 < p->h && rc == 0; k++, y0 += chunk) {
        unsigned char *cur = buf + (size_t)(k & 1) * stride * (size_t)chunk;
        int y1 = y0 + chunk < p->h ? y0 + chunk : p->h;
        if (k == 0) {  /* the first chunk: nothing to write meanwhile */
            split_rows(wk, nt, y0, y1);
            for (int i = 0; i < nt; i++) {
                wk[i].stride = stride;
                wk[i].out = cur + (size_t)(wk[i].y0 - y0) * stride;
            }
            start_parallel(fn, wk, 0, nt, tid, started);
            join_parallel(fn, wk, 0, nt, tid, started);
        }
        int n0 = y1, n1 = y1 + chunk < p->h ? y1 + chunk : p->h;  /* the next chunk */
        if (n0 < p->h) {
            unsigned char *nxt = buf + (size_t)((k + 1) & 1) * stride * (size_t)chunk;
            split_rows(wk, nt, n0, n1);
            for (int i = 0; i < nt; i++) {
                wk[i].stride = stride;
                wk[i].out = nxt + (size_t)(wk[i].y0 - n0) * stride;
            }
            start_parallel(fn, wk, 0, nt, tid, started);
        }
        for (int y = y0; y < y1 && rc == 0; y++)
            rc = tiff_row(to, cur + (size_t)(y - y0) * stride, y, e);
        if (n0 < p->h) join_parallel(fn, wk, 0, nt, tid, started);
    }
    goto done;
nomem:
    snprintf(e->msg, sizeof e->msg, "out of memory (picture of %d x %d pixels)", p->w, p->h);
    rc = -1;
done:
    for (int i = 0; i < MAX_THREADS; i++) {
        free(wk[i].hist);
        free(wk[i].bins);
    }
    free(buf);
    free(en.lumap);
    free(en.dl);
    free(en.ktab);
    free(en.roww);
    free(hg.h);
    free(mp.cumf);
    free(ct);
    free(ft);
    return rc;
}

int main(int argc, char **argv)
{
    options o;
    errbuf e;
    if (parse_options(argc, argv, &o, &e) < 0) {
        fprintf(stderr, PROG ": %s\n", e.msg);
        usage(stderr);
        return 2;
    }
    if (o.has_prims && check_primaries(o.prims, "-p", &e) < 0) die(e.msg);
    picture p;
    if (open_picture(o.in, &p, &e) < 0) {
        close_picture(&p);
        die(e.msg);
    }
    if (!p.xyze && check_primaries(p.prims, "input PRIMARIES", &e) < 0) {
        close_picture(&p);
        die(e.msg);
    }
    int vn = p.xmajor ? p.w : p.h;
    if (o.weight && vn % o.stack) {
        fprintf(stderr, PROG ": -stack %d: the picture's %d rows do not split into %d panels\n",
                o.stack, vn, o.stack);
        return 1;
    }
    colour_space cspace;
    if (setup_colour(&cspace, p.prims, p.xyze, o.has_prims ? o.prims : STD_PRIMS, o.bw, &e) < 0)
        die(e.msg);
    /* the command line, for the TIFF's ImageDescription */
    rgbe_header args;
    memset(&args, 0, sizeof args);
    if (rgbe_header_add_args(&args, argc, argv) < 0) die("out of memory for the command line");
    if (args.len) args.text[args.len - 1] = '\0';
    tiff_out to;
    if (tiff_open(&to, &o, &p, args.text ? args.text : PROG, &e) < 0) die(e.msg);
    int rc = tone_map(&o, &p, &cspace, &to, &e);
    if (rc == 0) rc = tiff_finish(&to, &o, &e);
    else tiff_abort(&to);
    rgbe_header_free(&args);
    close_picture(&p);
    if (rc < 0) die(e.msg);
    return 0;
}
