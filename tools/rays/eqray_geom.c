/*
 * eqray_geom.c — eqrays' geometry (eqray.h): the pixel's jittered position and angles,
 * the eye offset and the ray, in view360stereo.cal's conventions (docs/DESIGN.md §D):
 * Z up, the image centre faces +X (or -az A degrees), the seam opposite; az = 2π·px/W
 * (+ A·π/180) with px = (W−1)/2 − col;
 * d = (cos az·cos alt, sin az·cos alt, sin alt); origin = vp + EX·d + EY·(−sin az,
 * cos az, 0) + EZ·(−cos az·sin alt, −sin az·sin alt, cos alt).
 * -compat follows the cal files operation by operation (rcalc's rand in double); the
 * default mode jitters by a counter-based hash of (seed, row, col), so any split into
 * row tiles gives the whole picture's rays. Nothing here allocates but eqray_trig_init.
 */
#include "rays/eqray.h"
#include "common/mix64.h"

#include <math.h>
#include <stdlib.h>

#define RCALC_PI 3.14159265358979323846   /* rcalc's PI */

/* ------------------------------------------------------------ jitter sources */

/* rcalc's rand(x) (docs/DESIGN.md §D), in double, step by step. */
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

/* smoothstep fade of the eye offset between |latitude| a0 and a1 (degrees); the same
 * double operations as the cal path's FADE (rcalc: LAT = |alt|*(180/PI), T, 1-T*T*(3-2*T)) */
static double pole_fade(const eqray_options *o, double alt)
{
    double lat = fabs(alt) * (180.0 / RCALC_PI);
    if (lat <= o->pole_deg[0]) return 1.0;
    if (lat >= o->pole_deg[1]) return 0.0;
    double t = (lat - o->pole_deg[0]) / (o->pole_deg[1] - o->pole_deg[0]);
    return 1.0 - t * t * (3.0 - 2.0 * t);
}

/* Pixel position of (row, col) in pixels, jittered: px from the picture centre
 * (azimuth), py from the bottom of the band (altitude). Then the angles. */
void eqray_pixel_angles(const eqray_options *o, long row, long col, double *az, double *alt)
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
        if (o->az_deg != 0)  /* the cal path's AZ0:A*PI/180 added to its azimuth */
            *az = *az + o->az_deg * RCALC_PI / 180;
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
    if (o->az_deg != 0)  /* the centre column faces azimuth -az (0: +X, exactly as before) */
        *az = *az + o->az_deg * RCALC_PI / 180;
}

/* The eye's sideways offset EY of a row (stereo): +IPD/2 left eye, −IPD/2 right eye. */
static double eye_offset(const eqray_options *o, long row, double alt)
{
    if (o->mono) return 0;
    double rr = (double)row, YD = (double)o->height;
    if (o->compat) {  /* the cal's test: row H/2 still gets the left eye */
        double ey = (rr - YD / 2 > 0) ? -0.5 * o->ipd : 0.5 * o->ipd;
        /* the cal path's EY redefined as that times FADE (radpano/poles.py cal_expressions) */
        return o->pole ? ey * pole_fade(o, alt) : ey;
    }
    double ey = (row >= o->height / 2 ? -0.5 : 0.5) * o->ipd;
    if (o->pole) ey *= pole_fade(o, alt);
    return ey;
}

/* Origin and direction from the angles' sines and cosines, in the cal's order. */
static void assemble(const eqray_options *o, double saz, double caz, double salt, double calt,
                     double EY, eqray *r)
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

void eqray_make_row(const eqray_options *o, const eqray_trig *tc, long row, eqray *rays)
{
    if (o->jitter > 0) {
        for (long col = 0; col < o->width; col++) {
            double az, alt;
            eqray_pixel_angles(o, row, col, &az, &alt);
            assemble(o, sin(az), cos(az), sin(alt), cos(alt), eye_offset(o, row, alt),
                     &rays[col]);
        }
        return;
    }
    double az, alt;
    eqray_pixel_angles(o, row, 0, &az, &alt);
    double salt = sin(alt), calt = cos(alt), EY = eye_offset(o, row, alt);
    for (long col = 0; col < o->width; col++)
        assemble(o, tc->saz[col], tc->caz[col], salt, calt, EY, &rays[col]);
}

void eqray_make_ray(const eqray_options *o, long row, long col, eqray *ray)
{
    /* eqray_make_row's arithmetic for one pixel: without jitter its tables hold sin and
     * cos of the same azimuth (that of column col, any row), so the bits agree */
    double az, alt;
    eqray_pixel_angles(o, row, col, &az, &alt);
    assemble(o, sin(az), cos(az), sin(alt), cos(alt), eye_offset(o, row, alt), ray);
}

int eqray_trig_init(const eqray_options *o, eqray_trig *tc, char err[ERRLEN])
{
    size_t w = (size_t)o->width;  /* <= RGBE_MAX_DIM: the product cannot overflow */
    tc->saz = malloc(w * sizeof(double));
    tc->caz = malloc(w * sizeof(double));
    if (!tc->saz || !tc->caz) {
        snprintf(err, ERRLEN, "out of memory for one row of %zu rays", w);
        eqray_trig_free(tc);
        return -1;
    }
    for (long col = 0; col < o->width; col++) {
        double az, alt;
        eqray_pixel_angles(o, 0, col, &az, &alt);  /* unjittered: az depends on col only */
        tc->saz[col] = sin(az);
        tc->caz[col] = cos(az);
    }
    return 0;
}

void eqray_trig_free(eqray_trig *tc)
{
    free(tc->saz);
    free(tc->caz);
    tc->saz = tc->caz = NULL;
}
