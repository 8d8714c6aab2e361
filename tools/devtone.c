/* devtone — tone-map a Radiance picture to a display device's gamut, writing TIFF.
 *
 *   devtone [-h] [-s] [-c] [-l] [-b] [-g γ] [-d Ld] [-u Lm] [-z]
 *           [-p xr yr xg yg xb yb xw yw] [-compat] [-w] [-stack K] [-16] in.hdr out.tif
 *
 * The operator is normtiff's (RADIANCE_SPEC.md §C): histogram adjustment after Ward
 * Larson, Rushmeier and Piatko (1997), optionally with human contrast sensitivity
 * (the threshold-vs-intensity function) and mesopic colour, and a von Kries white
 * adaptation into the display primaries.  The flags are read left to right with
 * normtiff's meaning: -h sets contrast sensitivity and mesopic colour (normtiff's
 * glare, acuity and foveal bits are set and dropped, as normtiff drops them); -s, -c,
 * -l, -b toggle contrast sensitivity, mesopic colour, linear mapping, grey output.
 *
 * Two arithmetics:
 *   default   the operator in floating point: one mapping for the whole picture (so both
 *             eyes of an over-under stereo panorama get the same curve), optional
 *             solid-angle weighting of the histogram (-w, -stack K), 8- or 16-bit output.
 *   -compat   normtiff's fixed-point arithmetic (12-bit luminance map, integer colour
 *             divisors, 8-bit gamma table), so the 8-bit pixels equal normtiff's.
 *
 * Memory: the histogram needs the whole picture before the first pixel can be mapped, so
 * the picture is read once and held in its compact RGBE form (4 bytes a pixel, the
 * smallest exact representation), then every pixel is mapped from it.  This also works
 * for a pipe on stdin and never writes a byte of output before the input is known good.
 *
 * Output: TIFF through libtiff, written to a temporary file beside the output and renamed
 * onto it only on success.  The command line goes into TIFFTAG_IMAGEDESCRIPTION, the
 * tool's name into TIFFTAG_SOFTWARE.
 */
#include "rgbe.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <tiffio.h>
#include <unistd.h>

#define PROG "devtone"
#define LN2 0.69314718055994530942
#define PI 3.14159265358979323846

/* ------------------------------------------------------------------ constants */

#define BRTSCALE   256          /* brightness units: B = 256 ln(L / cd m^-2) */
#define MINBRT     (-16 * 256)  /* histogram floor: L = e^-16 = 1.1e-7 cd/m² */
#define NOBRT      INT32_MIN    /* a pixel below the floor (black) */
#define HISTEP     16           /* histogram bin width in brightness units */
#define LUMAPRES   4096         /* compat: 12-bit luminance map */
#define GAMTSZ     4096         /* compat: gamma table size */
#define MESUPPER   5.64         /* cd/m²: above, photopic colour */
#define MESLOWER   5.63e-3      /* cd/m²: below, scotopic grey */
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
        "               in.hdr|- out.tif\n"
        "  -h        human visual response: contrast sensitivity and mesopic colour\n"
        "  -s -c     toggle contrast sensitivity (so -h -s turns it off) / mesopic colour\n"
        "  -l -b     toggle linear mapping / grey (MINISBLACK) output\n"
        "  -g gamma  display gamma (2.2); below %.2f it is taken as 2.2, as normtiff does\n"
        "  -d Ld     display dynamic range Lmax/Lmin (100); below %.0f it is taken as 100\n"
        "  -u Lm     display maximum luminance in cd/m2 (100); below %.0f it is taken as 100\n"
        "  -z        LZW compression\n"
        "  -p ...    display primaries and white (CIE x y); also written as TIFF tags\n"
        "  -compat   normtiff's fixed-point arithmetic: 8-bit pixels equal normtiff's\n"
        "  -w        weight the histogram by solid angle (cos latitude) of an equirect\n"
        "  -stack K  with -w: the picture is K equirect panels stacked vertically (1;\n"
        "            2 for an over-under stereo panorama)\n"
        "  -16       16-bit samples (default mode only)\n",
        MIN_GAMMA, MIN_LDYN, MIN_LMAX);
}

/* Reads one number argument of option `opt`; fails with a message naming both. */
static int number_arg(int argc, char **argv, int *i, const char *opt, double *out, errbuf *e)
{
    if (*i + 1 >= argc) {
        snprintf(e->msg, sizeof e->msg, "%s: missing value", opt);
        return -1;
    }
    ++*i;
    return rgbe_parse_double(opt, argv[*i], out, e->msg);
}

static int parse_options(int argc, char **argv, options *o, errbuf *e)
{
    memset(o, 0, sizeof *o);
    o->gamma = DEF_GAMMA;
    o->ldyn = DEF_LDYN;
    o->lmax = DEF_LMAX;
    o->stack = 1;
    int seen_h = 0, i;
    for (i = 1; i < argc && argv[i][0] == '-' && argv[i][1]; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "-h")) {
            o->hcontr = o->mesopic = 1;
            seen_h = 1;
        } else if (!strcmp(a, "-s")) {
            o->hcontr = !o->hcontr;
            if (seen_h && !o->hcontr)
                fprintf(stderr, PROG ": note: -s after -h turns human contrast sensitivity "
                                "off (histogram adjustment with mesopic colour only)\n");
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
        } else if (!strcmp(a, "-w")) {
            o->weight = 1;
        } else if (!strcmp(a, "-stack")) {
            long k;
            if (i + 1 >= argc) {
                snprintf(e->msg, sizeof e->msg, "-stack: missing value");
                return -1;
            }
            if (rgbe_parse_int("-stack", argv[++i], 1, 64, &k, e->msg) < 0) return -1;
            o->stack = (int)k;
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
    int need;      /* input and display primaries differ: apply m */
    mat3 m;        /* input RGB → display RGB */
    double clf[3]; /* display RGB → Y (luminance weights) */
} colour_space;

static int setup_colour(colour_space *cs, const double in[8], const double out[8], errbuf *e)
{
    mat3 in2xyz, out2xyz, xyz2out;
    if (rgb2xyz(&in2xyz, in) < 0 || rgb2xyz(&out2xyz, out) < 0 ||
        mat_inv(&xyz2out, &out2xyz) < 0) {
        snprintf(e->msg, sizeof e->msg, "degenerate primaries");
        return -1;
    }
    for (int k = 0; k < 3; k++) cs->clf[k] = out2xyz.a[1][k];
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
        sum += (double)(hg->brt0 + i * HISTEP) * hg->h[i];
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
            cumf[i] = s / t;
            s += h[i];
        }
        cumf[hg->len] = 1.0;
        cumf[hg->len + 1] = 1.0;
        double tr = t * (hg->bmax - hg->bmin) / ((double)hg->len * BRTSCALE * logld);
        double ceiling = integral ? floor(tr + 1.0) : tr + 1.0, trim = 0;
        for (int i = hg->len; i--;) {
            if (o->hcontr) {
                double lw = exp((hg->brt0 + i * HISTEP) / (double)BRTSCALE);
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

/* Display fraction (0…1, before gamma) of brightness b (BRTSCALE units). */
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
    return d < 1 ? d : 1;
}

/* ------------------------------------------------------------------ the picture */

typedef struct {
    int w, h;               /* pixels per stored row, stored rows */
    unsigned char *px;      /* RGBE, w*h*4 */
    double exposure;
    double prims[8];
    int xmajor, scan_neg, pix_neg;
} picture;

static int read_picture(const char *path, picture *p, errbuf *e)
{
    FILE *fp = strcmp(path, "-") ? fopen(path, "rb") : stdin;
    const char *name = strcmp(path, "-") ? path : "<stdin>";
    if (!fp) {
        snprintf(e->msg, sizeof e->msg, "cannot open '%s': %s", path, strerror(errno));
        return -1;
    }
    rgbe_reader r;
    if (rgbe_open(&r, fp, name) < 0) {
        snprintf(e->msg, sizeof e->msg, "%s", r.err);
        if (fp != stdin) fclose(fp);
        return -1;
    }
    p->w = r.hdr.width;
    p->h = r.hdr.height;
    p->exposure = r.hdr.exposure;
    p->xmajor = r.hdr.xmajor;
    p->scan_neg = r.hdr.scan_neg;
    p->pix_neg = r.hdr.pix_neg;
    if (r.hdr.xyze) memcpy(p->prims, XYZ_PRIMS, sizeof p->prims);
    else if (r.hdr.has_primaries) memcpy(p->prims, r.hdr.primaries, sizeof p->prims);
    else memcpy(p->prims, STD_PRIMS, sizeof p->prims);
    size_t n = (size_t)p->w * (size_t)p->h;
    if (p->w <= 0 || p->h <= 0 || n > SIZE_MAX / 4 || n > (size_t)RGBE_MAX_PIXELS) {
        snprintf(e->msg, sizeof e->msg, "%s: picture size %d x %d is not usable", name, p->w,
                 p->h);
        goto fail;
    }
    p->px = malloc(n * 4);
    if (!p->px) {
        snprintf(e->msg, sizeof e->msg, "%s: out of memory for %d x %d pixels", name, p->w, p->h);
        goto fail;
    }
    for (int y = 0; y < p->h; y++)
        if (rgbe_read_row_raw(&r, p->px + (size_t)y * p->w * 4) < 0) {
            snprintf(e->msg, sizeof e->msg, "%s", r.err);
            free(p->px);
            p->px = NULL;
            goto fail;
        }
    rgbe_close(&r);
    if (fp != stdin) fclose(fp);
    return 0;
fail:
    rgbe_close(&r);
    if (fp != stdin) fclose(fp);
    return -1;
}

/* ------------------------------------------------------------------ compat arithmetic */

typedef struct {
    int clfb[3];          /* luminance weights × 4096 */
    int cdiv[3];          /* colour divisors */
    unsigned char gamb[GAMTSZ];
    int need;
    mat3 m;
    int logi[256];        /* round(256 ln((i + .5)/256)) */
    int brte[256];        /* round(256 ln2 (E − 128)) */
    int photofact[2048];  /* mesopic blend weight (0…256) per brightness above meslow */
    int inpsfb;           /* brightness of the input scale factor */
    int mesup, meslow;    /* mesopic limits in brightness */
    int hist_or_bw;
} compat_tables;

static int brt_round(double v) { return (int)(v >= 0 ? v + 0.5 : v - 0.5); }

static void compat_setup(compat_tables *t, const colour_space *cs, const options *o,
                         double exposure)
{
    for (int c = 0; c < 3; c++) {
        t->clfb[c] = (int)(4096 * cs->clf[c] + 0.5);
        double d = cs->clf[c] > 0.001 ? cs->clf[c] : 0.001;
        t->cdiv[c] = (int)(4096 * pow(d, 1.0 / o->gamma));
    }
    for (int i = 0; i < GAMTSZ; i++)
        t->gamb[i] = (unsigned char)(256 * pow((i + 0.5) / GAMTSZ, 1.0 / o->gamma));
    t->need = cs->need;
    t->m = cs->m;
    for (int i = 0; i < 256; i++) {
        t->logi[i] = brt_round(BRTSCALE * log((i + 0.5) / 256));
        t->brte[i] = brt_round(BRTSCALE * LN2 * (i - 128));
    }
    t->inpsfb = brt_round(BRTSCALE * log(RGBE_WHITE_EFFICACY / exposure));
    t->mesup = brt_round(BRTSCALE * log(MESUPPER));
    t->meslow = brt_round(BRTSCALE * log(MESLOWER));
    for (int i = 0; i < t->mesup - t->meslow && i < 2048; i++)
        t->photofact[i] = (int)(256 * (exp((t->meslow + i) / (double)BRTSCALE) - MESLOWER) /
                                (MESUPPER - MESLOWER));
}

/* One pixel's brightness and gamma-encoded chroma (cs) in normtiff's fixed point:
 * mantissas m (after the colour matrix, truncated), li = Σ clfb·m (clfb = 4096·clf
 * rounded), an 8-bit luminance ls = li >> 12; brightness = round(256 ln((ls + .5)/256))
 * + round(256 ln2 (E − 128)) + the input scale's brightness; chroma index of channel c
 * = clfb_c·m_c / ls into a 4096-entry gamma table. */
static int32_t compat_pixel(const compat_tables *t, const options *o, const unsigned char *p,
                            unsigned char cs[3])
{
    if (p[3] == 0) {
        cs[0] = cs[1] = cs[2] = 0;
        return NOBRT;
    }
    int cm[3];
    if (t->need) {
        for (int c = 0; c < 3; c++) {
            double v = t->m.a[c][0] * p[0] + t->m.a[c][1] * p[1] + t->m.a[c][2] * p[2];
            cm[c] = v > 0 ? (int)v : 0;
        }
    } else {
        cm[0] = p[0];
        cm[1] = p[1];
        cm[2] = p[2];
    }
    int li = t->clfb[0] * cm[0] + t->clfb[1] * cm[1] + t->clfb[2] * cm[2];
    int ls = li >> 12;
    if (ls > 255) ls = 255;
    int32_t b = t->logi[ls] + t->brte[p[3]] + t->inpsfb;
    if (b < MINBRT) {
        cs[0] = cs[1] = cs[2] = 0;
        return NOBRT;
    }
    if (ls == 0) ls = 1;
    if (o->mesopic && b < t->mesup) {
        int sl = (16 * cm[0] + 156 * cm[1] + 84 * cm[2]) >> 8;
        if (b < t->meslow) {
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
        int k = t->clfb[c] * cm[c] / ls;
        cs[c] = k >= GAMTSZ ? 255 : t->gamb[k];
    }
    return b;
}

/* ------------------------------------------------------------------ TIFF output */

typedef struct {
    TIFF *tif;
    char tmp[4096];
    int fd;
} tiff_out;

static int tiff_open(tiff_out *t, const options *o, const picture *p, const char *cmdline,
                     errbuf *e)
{
    int n = snprintf(t->tmp, sizeof t->tmp, "%s.tmpXXXXXX", o->out);
    if (n < 0 || (size_t)n >= sizeof t->tmp) {
        snprintf(e->msg, sizeof e->msg, "output path too long (%d bytes)", n);
        return -1;
    }
    t->fd = mkstemp(t->tmp);
    if (t->fd < 0) {
        snprintf(e->msg, sizeof e->msg, "cannot create a temporary file beside '%.200s': %s", o->out,
                 strerror(errno));
        return -1;
    }
    t->tif = TIFFFdOpen(t->fd, t->tmp, "w");
    if (!t->tif) {
        close(t->fd);
        unlink(t->tmp);
        snprintf(e->msg, sizeof e->msg, "libtiff cannot write '%.200s'", t->tmp);
        return -1;
    }
    /* TIFF orientation from the resolution line: rows are written in file order. */
    static const uint16_t orient[2][2][2] = {
        /* ymajor: [scan_neg][pix_neg] */
        {{ORIENTATION_BOTLEFT, ORIENTATION_BOTRIGHT}, {ORIENTATION_TOPLEFT, ORIENTATION_TOPRIGHT}},
        /* xmajor */
        {{ORIENTATION_LEFTBOT, ORIENTATION_LEFTTOP}, {ORIENTATION_RIGHTBOT, ORIENTATION_RIGHTTOP}},
    };
    uint16_t orientation;
    if (!p->xmajor) orientation = orient[0][p->scan_neg][p->pix_neg];
    else orientation = orient[1][p->scan_neg][p->pix_neg];
    int spp = o->bw ? 1 : 3, bits = o->bits16 ? 16 : 8;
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
             TIFFSetField(t->tif, TIFFTAG_ROWSPERSTRIP, TIFFDefaultStripSize(t->tif, 0));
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
        TIFFClose(t->tif);
        unlink(t->tmp);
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
    unlink(t->tmp);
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

static int run_compat(const options *o, const picture *p, const colour_space *cspace,
                      tiff_out *to, errbuf *e)
{
    compat_tables t;
    compat_setup(&t, cspace, o, p->exposure);
    size_t n = (size_t)p->w * p->h;
    int32_t bmin = INT32_MAX, bmax = INT32_MIN;
    unsigned char cs[3];
    for (size_t i = 0; i < n; i++) {
        int32_t b = compat_pixel(&t, o, p->px + 4 * i, cs);
        if (b == NOBRT) continue;
        if (b < bmin) bmin = b;
        if (b > bmax) bmax = b;
    }
    if (bmin > bmax) {
        snprintf(e->msg, sizeof e->msg, "%s: no pixel above the histogram floor (%.3g cd/m2): "
                 "the picture is black", o->in, exp((double)MINBRT / BRTSCALE));
        return -1;
    }
    histogram hg;
    if (hist_alloc(&hg, bmin, bmax, e) < 0) return -1;
    for (size_t i = 0; i < n; i++) {
        int32_t b = compat_pixel(&t, o, p->px + 4 * i, cs);
        if (b != NOBRT) hg.h[(b - MINBRT) / HISTEP - (hg.brt0 - MINBRT) / HISTEP] += 1;
    }
    mapping mp;
    if (compute_mapping(&hg, o, 1, &mp, e) < 0) {
        free(hg.h);
        return -1;
    }
    size_t nl = (size_t)(bmax - bmin) + 1;
    int *lumap = malloc(nl * sizeof *lumap);
    unsigned char *row = malloc((size_t)p->w * 3);
    if (!lumap || !row) {
        free(lumap);
        free(row);
        free(hg.h);
        free(mp.cumf);
        snprintf(e->msg, sizeof e->msg, "out of memory for the luminance map");
        return -1;
    }
    for (size_t i = 0; i < nl; i++) {
        double d;
        if (mp.linear) {
            d = display_fraction(&mp, &hg, o, (double)bmin + (double)i);
        } else {
            double x = bmax > bmin ? (double)i / (double)(bmax - bmin) * hg.len : 0;
            int j = (int)x;
            x -= j;
            double pp = (1 - x) * mp.cumf[j] + x * mp.cumf[j + 1];
            double ldmin = o->lmax / o->ldyn;
            double ld = ldmin * exp(log(o->ldyn) * pp);
            d = (ld - ldmin) / (o->lmax - ldmin);
        }
        lumap[i] = d > 0 ? (int)(LUMAPRES * pow(d, 1.0 / o->gamma)) : 0;
    }
    int rc = 0;
    for (int y = 0; y < p->h && rc == 0; y++) {
        for (int x = 0; x < p->w; x++) {
            const unsigned char *q = p->px + 4 * ((size_t)y * p->w + x);
            int32_t b = compat_pixel(&t, o, q, cs);
            int lv = 0;
            if (b != NOBRT) lv = lumap[(b < bmin ? bmin : b > bmax ? bmax : b) - bmin];
            if (o->bw) {
                int v = lv >> 4;
                row[x] = (unsigned char)(v > 255 ? 255 : v);
            } else {
                for (int c = 0; c < 3; c++) {
                    int v = cs[c] * lv / t.cdiv[c];
                    row[3 * x + c] = (unsigned char)(v > 255 ? 255 : v);
                }
            }
        }
        rc = tiff_row(to, row, y, e);
    }
    free(lumap);
    free(row);
    free(hg.h);
    free(mp.cumf);
    return rc;
}

/* Float path: one pixel's display RGB (after the colour matrix), luminance and brightness. */
typedef struct {
    mat3 m;
    int need;
    double clf[3];
    double inpsf;          /* 179 / EXPOSURE */
    double mesup, meslow;  /* mesopic limits, brightness */
} float_setup;

static double pixel_float(const float_setup *f, const unsigned char *p, double c[3])
{
    if (p[3] == 0) return -HUGE_VAL;
    double s = ldexp(1.0, (int)p[3] - 136), r = (p[0] + 0.5) * s, g = (p[1] + 0.5) * s,
           b = (p[2] + 0.5) * s;
    if (f->need) {
        for (int k = 0; k < 3; k++) c[k] = f->m.a[k][0] * r + f->m.a[k][1] * g + f->m.a[k][2] * b;
    } else {
        c[0] = r;
        c[1] = g;
        c[2] = b;
    }
    double y = f->clf[0] * c[0] + f->clf[1] * c[1] + f->clf[2] * c[2];
    if (!(y > 0)) return -HUGE_VAL;
    return BRTSCALE * log(f->inpsf * y);
}

static int main_path(const options *o, const picture *p, const colour_space *cspace,
                     tiff_out *to, errbuf *e)
{
    float_setup f;
    f.m = cspace->m;
    f.need = cspace->need;
    memcpy(f.clf, cspace->clf, sizeof f.clf);
    f.inpsf = RGBE_WHITE_EFFICACY / p->exposure;
    f.mesup = BRTSCALE * log(MESUPPER);
    f.meslow = BRTSCALE * log(MESLOWER);
    /* -w: weights per visual row (a stored row, or a stored column when x is major) */
    int vn = p->xmajor ? p->w : p->h;
    double *vw = malloc((size_t)vn * sizeof *vw);
    if (!vw) {
        snprintf(e->msg, sizeof e->msg, "out of memory for %d row weights", vn);
        return -1;
    }
    double wsum = 0;
    for (int v = 0; v < vn; v++) wsum += vw[v] = o->weight ? row_weight(v, vn, o->stack) : 1.0;
    for (int v = 0; v < vn; v++) vw[v] *= vn / wsum;
    double bmin = HUGE_VAL, bmax = -HUGE_VAL, c[3];
    for (int y = 0; y < p->h; y++)
        for (int x = 0; x < p->w; x++) {
            double b = pixel_float(&f, p->px + 4 * ((size_t)y * p->w + x), c);
            if (!(b >= MINBRT)) continue;
            if (b < bmin) bmin = b;
            if (b > bmax) bmax = b;
        }
    if (!(bmin <= bmax)) {
        free(vw);
        snprintf(e->msg, sizeof e->msg, "%s: no pixel above the histogram floor (%.3g cd/m2): "
                 "the picture is black", o->in, exp((double)MINBRT / BRTSCALE));
        return -1;
    }
    if (bmax > 1e6) bmax = 1e6;  /* cannot happen with RGBE input; keeps the histogram small */
    histogram hg;
    if (hist_alloc(&hg, bmin, bmax, e) < 0) {
        free(vw);
        return -1;
    }
    int i0 = (hg.brt0 - MINBRT) / HISTEP;
    for (int y = 0; y < p->h; y++)
        for (int x = 0; x < p->w; x++) {
            double b = pixel_float(&f, p->px + 4 * ((size_t)y * p->w + x), c);
            if (!(b >= MINBRT)) continue;
            int bin = (int)floor((b - MINBRT) / HISTEP) - i0;
            if (bin >= hg.len) bin = hg.len - 1;
            hg.h[bin] += vw[p->xmajor ? x : y];
        }
    free(vw);
    mapping mp;
    if (compute_mapping(&hg, o, 0, &mp, e) < 0) {
        free(hg.h);
        return -1;
    }
    int spp = o->bw ? 1 : 3;
    size_t rowbytes = (size_t)p->w * spp * (o->bits16 ? 2 : 1);
    unsigned char *row = malloc(rowbytes);
    if (!row) {
        free(hg.h);
        free(mp.cumf);
        snprintf(e->msg, sizeof e->msg, "out of memory for a row of %d pixels", p->w);
        return -1;
    }
    double ig = 1.0 / o->gamma, full = o->bits16 ? 65535.0 : 255.0;
    int rc = 0;
    for (int y = 0; y < p->h && rc == 0; y++) {
        for (int x = 0; x < p->w; x++) {
            double b = pixel_float(&f, p->px + 4 * ((size_t)y * p->w + x), c), out[3] = {0, 0, 0};
            if (b >= MINBRT) {
                double d = display_fraction(&mp, &hg, o, b);
                double lum = f.clf[0] * c[0] + f.clf[1] * c[1] + f.clf[2] * c[2];
                if (o->bw) c[0] = c[1] = c[2] = lum;
                if (o->mesopic && b < f.mesup) {
                    double s = (16 * c[0] + 156 * c[1] + 84 * c[2]) / 256;
                    double pf = b < f.meslow ? 0 : (b - f.meslow) / (f.mesup - f.meslow);
                    for (int k = 0; k < 3; k++) c[k] = s + pf * (c[k] - s);
                }
                for (int k = 0; k < 3; k++) {
                    double v = c[k] > 0 ? d * c[k] / lum : 0;
                    out[k] = v < 1 ? pow(v, ig) : 1;
                }
            }
            for (int k = 0; k < spp; k++) {
                double v = out[k] * full + 0.5;
                if (!(v >= 0)) v = 0;  /* also NaN */
                if (v > full) v = full;
                if (o->bits16) ((uint16_t *)(void *)row)[(size_t)x * spp + k] = (uint16_t)v;
                else row[(size_t)x * spp + k] = (unsigned char)v;
            }
        }
        rc = tiff_row(to, row, y, e);
    }
    free(row);
    free(hg.h);
    free(mp.cumf);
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
    if (read_picture(o.in, &p, &e) < 0) die(e.msg);
    if (check_primaries(p.prims, "input PRIMARIES", &e) < 0) die(e.msg);
    int vn = p.xmajor ? p.w : p.h;
    if (o.weight && vn % o.stack) {
        fprintf(stderr, PROG ": -stack %d: the picture's %d rows do not split into %d panels\n",
                o.stack, vn, o.stack);
        return 1;
    }
    colour_space cspace;
    if (setup_colour(&cspace, p.prims, o.has_prims ? o.prims : STD_PRIMS, &e) < 0) die(e.msg);
    /* the command line, for the TIFF's ImageDescription */
    rgbe_header args;
    memset(&args, 0, sizeof args);
    if (rgbe_header_add_args(&args, argc, argv) < 0) die("out of memory for the command line");
    if (args.len) args.text[args.len - 1] = '\0';
    tiff_out to;
    if (tiff_open(&to, &o, &p, args.text ? args.text : PROG, &e) < 0) die(e.msg);
    int rc = o.compat ? run_compat(&o, &p, &cspace, &to, &e) : main_path(&o, &p, &cspace, &to, &e);
    if (rc == 0) rc = tiff_finish(&to, &o, &e);
    else tiff_abort(&to);
    rgbe_header_free(&args);
    free(p.px);
    if (rc < 0) die(e.msg);
    return 0;
}
