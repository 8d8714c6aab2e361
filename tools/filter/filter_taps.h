/*
 * filter_taps.h — the exact 1-D weights of gaussfilt's default filter along one axis.
 *
 * Output i takes inputs start[i] … start[i]+count[i]−1 (in the padded coordinates of the
 * axis: index p stands for input p − pad, wrapped when the axis is periodic) with weights
 * that sum to 1: exp(−ρ²/R²) at the true offsets within |ρ| ≤ 4R (never fewer than the
 * inputs within one input pixel of the centre), or the box's area weights when rad is 0.
 * The horizontal axis keeps its weights in a table (table = 1): w + set[i]·ntaps, one set
 * per column phase (outputs whose windows differ only by whole periods share one, unless
 * an edge cuts the window). The vertical axis keeps none: axis_weights computes a row's
 * weights when it starts.
 *
 * Contract: axis_build returns 0, or −1 with a message in err (and nothing allocated);
 * axis_free frees what axis_build allocated (safe on a zeroed struct).
 */
#ifndef RADPANO_FILTER_TAPS_H
#define RADPANO_FILTER_TAPS_H

#include "filter/filter.h"

typedef struct {
    int     n_in, n_out, ntaps, pad, wrap;
    double  rad;
    int    *start, *count, *set;
    double *w;
} axis_taps;

int  axis_build(axis_taps *a, int n_in, int n_out, double rad, int wrap, int table,
                char err[ERRLEN]);
void axis_free(axis_taps *a);
/* Input index range [lo, hi] of output i (clipped to the input if clip is set). */
void axis_range(const axis_taps *a, int i, int clip, long *lo, long *hi);
/* The normalised weights of output i over axis_range(a, i, clip), into w. */
void axis_weights(const axis_taps *a, int i, int clip, double *w);

#endif
