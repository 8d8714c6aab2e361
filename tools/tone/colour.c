/* colour.c — primaries, RGB ↔ XYZ matrices, von Kries white adaptation (colour.h). */
#include "tone/colour.h"

#include "pic/rgbe.h"

#include <math.h>
#include <string.h>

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

static void mat_identity(mat3 *m)
{
    memset(m, 0, sizeof *m);
    for (int k = 0; k < 3; k++) m->a[k][k] = 1.0;
}

int colour_check_primaries(const double p[8], const char *what, char err[ERRLEN])
{
    for (int k = 0; k < 8; k++)
        if (!isfinite(p[k]) || p[k] < 0 || p[k] > 1) {
            snprintf(err, ERRLEN, "%s: chromaticity %d is %g, outside [0, 1]", what,
                     k + 1, p[k]);
            return -1;
        }
    double ax = p[0], ay = p[1], bx = p[2], by = p[3], cx = p[4], cy = p[5];
    double area = (bx - ax) * (cy - ay) - (cx - ax) * (by - ay);
    if (!(fabs(area) > 1e-6)) {
        snprintf(err, ERRLEN, "%s: primaries (%g %g) (%g %g) (%g %g) do not form a "
                 "triangle", what, ax, ay, bx, by, cx, cy);
        return -1;
    }
    double wx = p[6], wy = p[7];
    double l1 = ((bx - wx) * (cy - wy) - (cx - wx) * (by - wy)) / area;
    double l2 = ((cx - wx) * (ay - wy) - (ax - wx) * (cy - wy)) / area;
    double l3 = 1 - l1 - l2;
    if (!(l1 > 0 && l2 > 0 && l3 > 0) || !(wy > 0)) {
        snprintf(err, ERRLEN, "%s: white point (%g %g) is not inside the triangle of "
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

/* XYZ → XYZ: von Kries adaptation from white in[6..7] to out[6..7] (identity when the
 * whites agree). */
static mat3 white_adaptation(const double in[8], const double out[8])
{
    mat3 white;
    mat_identity(&white);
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
    return white;
}

int colour_setup(colour_space *cs, const double in[8], int in_xyz, const double out[8],
                 int bw, char err[ERRLEN])
{
    cs->efficacy = in_xyz ? 1.0 : RGBE_WHITE_EFFICACY;
    mat3 in2xyz = {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}}, out2xyz, xyz2out;
    if (!in_xyz && rgb2xyz(&in2xyz, in) < 0) {
        snprintf(err, ERRLEN, "the input's primaries (%g %g, %g %g, %g %g) are "
                 "degenerate", in[0], in[1], in[2], in[3], in[4], in[5]);
        return -1;
    }
    if (rgb2xyz(&out2xyz, out) < 0 || mat_inv(&xyz2out, &out2xyz) < 0) {
        snprintf(err, ERRLEN, "the display primaries (%g %g, %g %g, %g %g) are "
                 "degenerate", out[0], out[1], out[2], out[3], out[4], out[5]);
        return -1;
    }
    for (int k = 0; k < 3; k++) cs->clf[k] = out2xyz.a[1][k];
    cs->need = 0;
    if (bw) {
        for (int k = 0; k < 3; k++) cs->clf[k] = in2xyz.a[1][k];
    } else {
        for (int k = 0; k < 8; k++)
            if (!(in[k] < out[k] + 1e-5 && out[k] < in[k] + 1e-5)) cs->need = 1;
    }
    if (!cs->need) {
        mat_identity(&cs->m);
        return 0;
    }
    mat3 white = white_adaptation(in, out);
    cs->m = mat_mul(&white, &in2xyz);
    cs->m = mat_mul(&xyz2out, &cs->m);
    return 0;
}
