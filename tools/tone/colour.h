/*
 * colour.h — display primaries and the colour matrices devtone maps through.
 *
 * Primaries are eight CIE chromaticities, xr yr xg yg xb yb xw yw. colour_setup builds
 * the input-RGB → display-RGB matrix as normtiff does (docs/DESIGN.md §C): input RGB →
 * XYZ, a von Kries white adaptation where the white points differ, XYZ → display RGB;
 * and the display's luminance weights. With grey output (bw) there is no conversion at
 * all: the luminance is the input's own (Y for XYZ input), whatever the display.
 *
 * Contract: both functions return 0, or −1 with a message naming what (`what`: e.g. "-p")
 * and the bad values in err. Nothing is printed; no state is kept.
 */
#ifndef RADPANO_COLOUR_H
#define RADPANO_COLOUR_H

#include "common/errlen.h"
#include "pic/rgbe.h"

#include <stdio.h>

typedef struct {
    double a[3][3];
} mat3;

typedef struct {
    int need;        /* input and display primaries differ: apply m */
    mat3 m;          /* input RGB → display RGB */
    double clf[3];   /* display RGB → Y (luminance weights) */
    double efficacy; /* cd/m² per unit of Y: 179 for RGB input, 1 for XYZ (as normtiff) */
} colour_space;

/* xr yr xg yg xb yb form a triangle, each chromaticity lies in [0, 1] and the white
 * xw yw lies inside the triangle. */
int colour_check_primaries(const double p[8], const char *what, char err[ERRLEN]);

/* The colour space from primaries `in` (ignored for XYZ input) to display primaries
 * `out`; bw: grey output, no conversion. */
int colour_setup(colour_space *cs, const double in[8], int in_xyz, const double out[8],
                 int bw, char err[ERRLEN]);

#endif
