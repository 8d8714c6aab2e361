/*
 * histadj.h — the tone operator: histogram adjustment after Ward Larson, Rushmeier and
 * Piatko (1997), as normtiff computes it (docs/DESIGN.md §C), with optional human
 * contrast sensitivity (the threshold-vs-intensity function) and mesopic limits.
 *
 * Brightness is B = 256 ln(L / cd m^-2) (BRTSCALE units); the histogram has bins of
 * HISTEP brightness units from the bin holding the darkest pixel. What normtiff does
 * beyond the spec, and this reproduces: the cumulative histogram used is the one the
 * last clipping pass started from; bins are valued at their centres; a linear mapping
 * without contrast sensitivity takes the brightest pixel to Ld_max, and every linear
 * mapping has a quadratic toe (display luminance L' below 2 Ld_min becomes
 * L'^2 / (4 Ld_min) + Ld_min), unclipped at Ld_max; -compat keeps the cumulative
 * fractions in single precision.
 *
 * Contract: functions returning int give 0, or −1 with a message in err; the histogram
 * and mapping own their arrays (free h and cumf). Nothing prints; no state is kept.
 */
#ifndef RADPANO_HISTADJ_H
#define RADPANO_HISTADJ_H

#include "common/errlen.h"

#include <stdio.h>
#include "tone/tone.h"

#include <stdint.h>

#define LN2 0.69314718055994530942
#define BRTSCALE   256          /* brightness units: B = 256 ln(L / cd m^-2) */
#define MINBRT     (-16 * 256)  /* histogram floor: L = e^-16 = 1.1e-7 cd/m² */
#define NOBRT      INT32_MIN    /* a pixel below the floor (black) */
#define HISTEP     16           /* histogram bin width in brightness units */
#define MESUPPER   5.64         /* cd/m²: above, photopic colour */
#define MESLOWER   5.63e-3      /* cd/m²: below, scotopic grey */

/* Bins of HISTEP brightness units from the bin holding bmin; weights are pixel counts
 * (compat) or solid-angle weights (-w). */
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

/* An empty histogram covering brightnesses bmin…bmax. */
int tone_hist_alloc(histogram *hg, double bmin, double bmax, char err[ERRLEN]);

/* The mapping from the histogram, as normtiff does. `integral` rounds the clipping
 * ceiling down to whole pixels as the fixed-point code does. */
int tone_compute_mapping(const histogram *hg, const dt_options *o, int integral,
                         mapping *mp, char err[ERRLEN]);

/* Display fraction (before gamma) of brightness b: 0…1 for histogram adjustment; a linear
 * mapping may exceed 1 (normtiff clips each channel afterwards). */
double tone_display_fraction(const mapping *mp, const histogram *hg, const dt_options *o,
                             double b);

/* Solid-angle weight of stored row/column index v (of n, in `stack` panels) for -w:
 * cos latitude of a panel row. */
double tone_row_weight(int v, int n, int stack);

#endif
