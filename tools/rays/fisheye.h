/*
 * fisheye.h — eq2fish's library: an over-under stereo equirectangular panorama resampled
 * into a 180-degree angular fisheye (Radiance's -vta -vh 180 -vv 180), conserving
 * luminance (cmd/eq2fish.c's header says what the command does and why).
 *
 *   fisheye_options.c    fish_parse_options: the command line → fish_options (no
 *                        printing, no exit)
 *   fisheye_geom.c       the geometry: the view's basis, a fisheye point's direction and
 *                        its solid-angle weight, the panorama cell a direction falls in
 *   fisheye_pano.c       the panorama read and checked: one eye's half (or both averaged)
 *                        held as float RGB, the header's provenance kept
 *   fisheye_run.c        the fisheye: each output pixel the weighted mean of its
 *                        subsamples' cells, written as an RLE RGBE picture
 *
 * The panorama (docs/DESIGN.md §D, radpano/points.py direction_cells): each eye's half
 * has half = H/2 rows and W columns; pixel (r, c) is centred on azimuth
 * az = 2π((W−1)/2 − c)/W + A (counter-clockwise from +X, Z up) and altitude
 * alt = ((half − 0.5 − r)/half − 0.5)·π, and covers [az ± π/W] × [alt ± π/(2 half)].
 *
 * The fisheye: N × N pixels, x to the right, y from the top row; u = 2(x + ½)/N − 1,
 * v = 1 − 2(y + ½)/N, ρ = √(u² + v²), θ = ρ·π/2 from the view direction D, and the
 * direction cos θ·D + sin θ·(u/ρ·R + v/ρ·U), R = normalize(D × up), U = R × D. The
 * solid angle of an area du dv there is (π/2)²·(sin θ/θ) du dv.
 *
 * Contract: functions returning int give 0 on success and −1 with a message in the
 * caller's err (ERRLEN bytes) naming the option or the file, the place and the value;
 * nothing here prints or exits; what a failing call allocated is freed. No state is
 * shared between calls.
 */
#ifndef RADPANO_FISHEYE_H
#define RADPANO_FISHEYE_H

#include "cli/cli.h"
#include "pic/rgbe.h"

#include <stdio.h>

#define FISH_PI 3.14159265358979323846

#define FISH_MIN_RES 16           /* -res N */
#define FISH_MAX_RES 8192
#define FISH_MAX_SS  64           /* -ss S */
#define FISH_POLE_EPS 1e-6        /* |EL| this near 90 degrees looks straight up or down */

enum { FISH_LEFT, FISH_RIGHT, FISH_MEAN };   /* -eye */

typedef struct {
    int    eye;                /* -eye left|right|mean */
    double az_deg, el_deg;     /* -az AZ -el EL: the view direction, degrees */
    double azimuth_deg;        /* -azimuth A: the panorama's centre column faces A */
    int    res;                /* -res N */
    int    ss;                 /* -ss S; with ss_set 0, chosen from the sizes */
    int    ss_set;
    double vp[3];              /* -vp X Y Z: recorded in VIEW= only */
    const char *input;         /* NULL: stdin */
} fish_options;

/* The option table (cli.h): eq2fish's usage is printed from it. */
extern const cli_spec fish_spec;

/* Returns 0, 1 for -help / --help, or −1 with a message (a usage error). */
int fish_parse_options(int argc, char *const argv[], fish_options *o, char err[ERRLEN]);

/* ------------------------------------------------------------------ geometry */

typedef struct {
    double d[3];       /* view direction D */
    double up[3];      /* the up vector: +Z, or +X when the view is within FISH_POLE_EPS
                        * degrees of straight up or down */
    double r[3], u[3]; /* the image's right and up vectors */
} fish_view;

/* D = (cos EL cos AZ, cos EL sin AZ, sin EL), the degrees' multiples of 90 exact. */
void fish_view_init(fish_view *v, double az_deg, double el_deg);

/* The direction of fisheye point (u, v) and its solid-angle weight sin θ/θ (1 at the
 * centre): 1, or 0 (nothing stored) when ρ > 1, outside the fisheye. */
int fish_direction(const fish_view *v, double u, double vv, double dir[3], double *weight);

/* The default subsamples per axis for an N-pixel fisheye of a W-wide panorama: the
 * spacing (π/N)/S at the fisheye's centre at most half an input pixel (π/W), and at
 * least 3 × 3: S = max(3, ceil(W/N)), at most FISH_MAX_SS. */
int fish_default_ss(int res, int width);

/* The panorama cell (row within the half, column) holding direction dir (unit length
 * not needed): the row clamped to 0 … half−1, the column wrapped to 0 … width−1;
 * azimuth_rad is -azimuth in radians. */
void fish_cell(const double dir[3], int width, int half, double azimuth_rad, int *row,
               int *col);

/* ------------------------------------------------------------------ the panorama */

typedef struct {
    int     width, half;   /* each eye: half rows of width pixels */
    float **rows;          /* half rows of 3·width floats, as stored (× EXPOSURE) */
    double  exposure;      /* the product of the input's EXPOSURE lines */
    rgbe_header prov;      /* the input's header lines less EXPOSURE, VIEW, PIXASPECT;
                            * its format (xyze) */
} fish_pano;

/* Reads a whole picture from in (name: for messages) and keeps the eye's half, or with
 * FISH_MEAN both halves averaged pixel by pixel; every scanline is read and checked.
 * Refused: a resolution line other than "-Y H +X W", an odd height, W ≠ H (each eye
 * W × W/2), a truncated or corrupt picture. fish_pano_free frees it (also after a
 * failed read). */
int  fish_read_pano(fish_pano *p, FILE *in, const char *name, int eye, char err[ERRLEN]);
void fish_pano_free(fish_pano *p);

/* ------------------------------------------------------------------ the fisheye */

/* The fisheye of p onto out (RLE RGBE, true radiance: no EXPOSURE), its header the
 * panorama's provenance, the command line (argc, argv) and the VIEW= line. */
int fish_render(const fish_options *o, const fish_pano *p, FILE *out, int argc,
                char *const argv[], char err[ERRLEN]);

/* The header's view: "VIEW= -vta -vp X Y Z -vd Dx Dy Dz -vu Ux Uy Uz -vh 180 -vv 180". */
void fish_view_line(const fish_options *o, const fish_view *v, char *buf, size_t size);

#endif
