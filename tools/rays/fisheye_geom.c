/*
 * fisheye_geom.c — eq2fish's geometry (fisheye.h): the view's basis as Radiance sets it
 * for -vta (right = D × up normalised, image up = right × D), a fisheye point's direction
 * and its solid-angle weight, the panorama cell of a direction (eqrays' angles inverted,
 * as radpano/points.py direction_cells does), and the default supersampling.
 * Nothing here allocates.
 */
#include "rays/fisheye.h"

#include <math.h>
#include <stdio.h>

/* sin and cos of deg degrees, exact at the multiples of 90 (a view along +Y gets
 * -vd 0 1 0, not 6.1e-17 1 0). */
static void sincos_deg(double deg, double *s, double *c)
{
    double r = fmod(deg, 360.0);   /* exact */
    if (r < 0) r += 360.0;
    if (r == 0.0 || r == 360.0) *s = 0.0, *c = 1.0;
    else if (r == 90.0) *s = 1.0, *c = 0.0;
    else if (r == 180.0) *s = 0.0, *c = -1.0;
    else if (r == 270.0) *s = -1.0, *c = 0.0;
    else {
        double a = r * (FISH_PI / 180.0);
        *s = sin(a);
        *c = cos(a);
    }
}

static void cross(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

void fish_view_init(fish_view *v, double az_deg, double el_deg)
{
    double sa, ca, se, ce;
    sincos_deg(az_deg, &sa, &ca);
    sincos_deg(el_deg, &se, &ce);
    v->up[0] = v->up[1] = 0.0;
    v->up[2] = 1.0;
    if (fabs(fabs(el_deg) - 90.0) <= FISH_POLE_EPS) {  /* straight up or down: up is +X */
        v->d[0] = v->d[1] = 0.0;
        v->d[2] = el_deg > 0 ? 1.0 : -1.0;
        v->up[0] = 1.0;
        v->up[2] = 0.0;
    } else {
        v->d[0] = ce * ca;
        v->d[1] = ce * sa;
        v->d[2] = se;
    }
    cross(v->d, v->up, v->r);
    double n = sqrt(v->r[0] * v->r[0] + v->r[1] * v->r[1] + v->r[2] * v->r[2]);
    for (int k = 0; k < 3; k++) v->r[k] /= n;
    cross(v->r, v->d, v->u);
}

int fish_direction(const fish_view *v, double u, double vv, double dir[3], double *weight)
{
    double rho = sqrt(u * u + vv * vv);
    if (rho > 1.0) return 0;
    if (rho == 0.0) {
        for (int k = 0; k < 3; k++) dir[k] = v->d[k];
        *weight = 1.0;
        return 1;
    }
    double theta = rho * (FISH_PI / 2), st = sin(theta), ct = cos(theta);
    double a = st * u / rho, b = st * vv / rho;
    for (int k = 0; k < 3; k++) dir[k] = ct * v->d[k] + a * v->r[k] + b * v->u[k];
    *weight = st / theta;
    return 1;
}

int fish_default_ss(int res, int width)
{
    int s = (width + res - 1) / res;   /* ceil(W/N), both positive */
    if (s < 3) s = 3;
    return s > FISH_MAX_SS ? FISH_MAX_SS : s;
}

void fish_cell(const double dir[3], int width, int half, double azimuth_rad, int *row,
               int *col)
{
    double az = atan2(dir[1], dir[0]);
    double alt = atan2(dir[2], sqrt(dir[0] * dir[0] + dir[1] * dir[1]));
    /* pixel centres at integers: c = (W−1)/2 − (az − A)·W/2π and
     * r = half − ½ − (alt/π + ½)·half (radpano/points.py direction_cells) */
    double c = (width - 1) / 2.0 - (az - azimuth_rad) * width / (2 * FISH_PI);
    double r = half - 0.5 - (alt / FISH_PI + 0.5) * half;
    long ci = (long)floor(c + 0.5) % width;   /* |c| < 3W: A within ±360 degrees */
    if (ci < 0) ci += width;
    long ri = (long)floor(r + 0.5);
    if (ri < 0) ri = 0;
    if (ri > half - 1) ri = half - 1;
    *row = (int)ri;
    *col = (int)ci;
}

void fish_view_line(const fish_options *o, const fish_view *v, char *buf, size_t size)
{
    snprintf(buf, size, "VIEW= -vta -vp %.9g %.9g %.9g -vd %.9g %.9g %.9g -vu %.9g %.9g %.9g "
             "-vh 180 -vv 180", o->vp[0], o->vp[1], o->vp[2], v->d[0], v->d[1], v->d[2],
             v->up[0], v->up[1], v->up[2]);
}
