/*
 * eqray.h — eqrays' library: stereo (or mono) 360° equirectangular rays for rtrace, one
 * per pixel, in rtrace's pixel order (docs/DESIGN.md §D; eqrays.c's header says what
 * the picture and its options mean).
 *
 *   eqray_parse_options  the command line → eqray_options (no printing, no exit)
 *   eqray_geom.c         the geometry: rcalc's rand reproduced in double (-compat), the
 *                        counter-based jitter of the default mode, angles, eye offset,
 *                        a row of rays
 *   eqray_write.c        the rays of rows row0 … row1−1 onto a stream (text, float, double)
 *
 * Contract: functions returning int give 0 on success and −1 with a message in the
 * caller's err (EQRAY_ERRLEN bytes) naming the option or the place and the value;
 * nothing here prints or exits; what a failing call allocated is freed.
 */
#ifndef RADPANO_EQRAY_H
#define RADPANO_EQRAY_H

#include <stdint.h>
#include <stdio.h>

#include "rgbe.h"

#define EQRAY_ERRLEN RGBE_ERRLEN
#define EQRAY_MAX_JITTER 2.0            /* -j P: box width, pixels */

enum { EQRAY_ASCII, EQRAY_FLOAT, EQRAY_DOUBLE };

typedef struct {
    long   width, height;      /* -x, -y (required) */
    int    mono;               /* -m */
    double vp[3];              /* -vp: neck rotation origin */
    double ipd, ex, ez;        /* -ipd, -ex, -ez */
    double az_deg;             /* -az: azimuth of the centre column, degrees (0: +X) */
    double jitter;             /* -j P, box width in pixels */
    uint64_t seed;             /* -seed */
    int    seed_set;
    long   row0, row1;         /* -rows Y0 Y1: rows Y0 … Y1−1 */
    int    rows_set;
    int    pole;               /* -pole given */
    double pole0, pole1;       /* degrees */
    int    format;             /* -fa / -ff / -fd: EQRAY_ASCII / _FLOAT / _DOUBLE */
    int    compat;             /* -compat */
} eqray_options;

typedef struct {
    double org[3], dir[3];
} eqray;

/* Without jitter, azimuth depends on the column only: its sines and cosines per column,
 * computed once (the same values, so still exact). */
typedef struct {
    double *saz, *caz;
} eqray_trig;

/* Returns 0, 1 for -help / --help, or −1 with a message (a usage error). */
int  eqray_parse_options(int argc, char *const argv[], eqray_options *o,
                         char err[EQRAY_ERRLEN]);

/* Angles of pixel (row, col), jittered as the options say. */
void eqray_pixel_angles(const eqray_options *o, long row, long col, double *az, double *alt);
int  eqray_trig_init(const eqray_options *o, eqray_trig *tc, char err[EQRAY_ERRLEN]);
void eqray_trig_free(eqray_trig *tc);
/* The o->width rays of one row into rays. */
void eqray_make_row(const eqray_options *o, const eqray_trig *tc, long row, eqray *rays);

/* Rows o->row0 … o->row1−1 onto out (out_name: for messages), flushed. */
int  eqray_write(const eqray_options *o, FILE *out, const char *out_name,
                 char err[EQRAY_ERRLEN]);

#endif
