/*
 * eqray.h — eqrays' library: stereo (or mono) 360° equirectangular rays for rtrace, one
 * per pixel, in rtrace's pixel order (docs/DESIGN.md §D; cmd/eqrays.c's header says what
 * the picture and its options mean).
 *
 *   eqray_options.c      eqray_parse_options: the command line → eqray_options (no
 *                        printing, no exit)
 *   eqray_geom.c         the geometry: rcalc's rand reproduced in double (-compat), the
 *                        counter-based jitter of the default mode, angles, eye offset,
 *                        a row of rays
 *   eqray_write.c        the rays of rows rows[0] … rows[1]−1 onto a stream (text, float, double),
 *                        or of a listed subset of the picture's pixels (-list)
 *
 * Contract: functions returning int give 0 on success and −1 with a message in the
 * caller's err (ERRLEN bytes) naming the option or the place and the value;
 * nothing here prints or exits; what a failing call allocated is freed.
 */
#ifndef RADPANO_EQRAY_H
#define RADPANO_EQRAY_H

#include <stdint.h>
#include <stdio.h>

#include "cli/cli.h"
#include "pic/rgbe.h"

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
    long   seed_arg;           /* -seed as given (0 … 2^31 − 1) */
    int    seed_set;
    long   rows[2];            /* -rows Y0 Y1: rows Y0 … Y1−1 */
    int    rows_set;
    int    pole;               /* -pole given */
    double pole_deg[2];        /* -pole A0 A1, degrees */
    int    format;             /* -fa / -ff / -fd: EQRAY_ASCII / _FLOAT / _DOUBLE */
    int    compat;             /* -compat */
    const char *list;          /* -list FILE: only the pixels it lists ("row col" lines,
                                * strictly increasing in rtrace's pixel order) */
} eqray_options;

typedef struct {
    double org[3], dir[3];
} eqray;

/* Without jitter, azimuth depends on the column only: its sines and cosines per column,
 * computed once (the same values, so still exact). */
typedef struct {
    double *saz, *caz;
} eqray_trig;

/* The option table (cli.h): eqrays' usage is printed from it. */
extern const cli_spec eqray_spec;

/* Returns 0, 1 for -help / --help, or −1 with a message (a usage error). */
int  eqray_parse_options(int argc, char *const argv[], eqray_options *o,
                         char err[ERRLEN]);

/* Angles of pixel (row, col), jittered as the options say. */
void eqray_pixel_angles(const eqray_options *o, long row, long col, double *az, double *alt);
int  eqray_trig_init(const eqray_options *o, eqray_trig *tc, char err[ERRLEN]);
void eqray_trig_free(eqray_trig *tc);
/* The o->width rays of one row into rays. */
void eqray_make_row(const eqray_options *o, const eqray_trig *tc, long row, eqray *rays);
/* The ray of one pixel: the same bits as that pixel's ray in eqray_make_row. */
void eqray_make_ray(const eqray_options *o, long row, long col, eqray *ray);

/* Rows o->rows[0] … o->rows[1]−1 onto out (out_name: for messages), flushed. */
int  eqray_write(const eqray_options *o, FILE *out, const char *out_name,
                 char err[ERRLEN]);
/* The rays of the pixels listed on list (list_name: for messages) whose rows lie in
 * o->rows[0] … o->rows[1]−1, in the list's order, onto out, flushed. Every line is "row col"
 * inside the picture, and the pixels strictly increase in rtrace's order (row-major), so
 * -rows tiles of one list concatenate to exactly the whole list's rays; a bad line is an
 * error naming its number and text. */
int  eqray_write_list(const eqray_options *o, FILE *list, const char *list_name, FILE *out,
                      const char *out_name, char err[ERRLEN]);

#endif
