/*
 * filter.h — gaussfilt's library: its options (pfilt's spelling, docs/DESIGN.md §B) and
 * the two ways of filtering a Radiance picture that it offers.
 *
 *   gf_parse_options   the command line → gf_options (filter_options.c; no printing,
 *                      no exit)
 *   gf_filter          one picture in (any FILE *), the filtered picture out (filter_run.c:
 *                      it opens the input as a source, filter_io.h, and picks the mode)
 *   gf_out_size        the output size along one axis, as pfilt computes it
 *
 * The modes (gaussfilt.c's usage says what each option means):
 *   exact (default)    filter_exact.c: the separable Gaussian / box filter, evaluated at
 *                      the true offsets, double sums, edges renormalised, streamed
 *   -compat            filter_compat.c: pfilt's arithmetic exactly (two-pass exposure,
 *                      quantised kernel table, float sums, pfilt's seam wrap)
 *
 * Contract: every function returns 0 on success and −1 on failure with a message in the
 * caller's err (ERRLEN bytes) naming the file, the place and the bad value; nothing here
 * prints or exits, and everything allocated is freed on every path. Output is written to
 * the stream given; a failure found after the output header leaves that output short of
 * its last row (every input row is read before the last output row is written).
 */
#ifndef RADPANO_FILTER_H
#define RADPANO_FILTER_H

#include <stdio.h>

#include "cli/cli.h"
#include "pic/rgbe.h"


typedef struct {
    double xdiv, ydiv;    /* -x /N: N (0 when an absolute size is given) */
    long   xabs, yabs;    /* -x W: W (0 when a divisor is given or nothing) */
    double rad;           /* Gaussian radius; 0 = box */
    double expo;          /* product of -e factors */
    int    exp_given;
    int    onepass;       /* -1 */
    int    compat;
    int    wrap;
    long   stack;
    const char *input;    /* NULL: stdin */
} gf_options;

/* The option table (cli.h): gaussfilt's usage is printed from it. */
extern const cli_spec gf_spec;

/* Returns 0, 1 for -help / --help, or −1 with a message (a usage error). */
int gf_parse_options(int argc, char *const argv[], gf_options *o, char err[ERRLEN]);

/* Output size along one axis: (int)(n/N + .5) as pfilt, or the absolute size (values
 * above RGBE_MAX_DIM come back as RGBE_MAX_DIM + 1, for the caller to refuse). */
long gf_out_size(long n_in, double div, long abs_);

/* Filters the picture read from in (name: for messages) onto out. argc/argv are recorded
 * in the output header (pfilt's habit). */
int gf_filter(const gf_options *o, FILE *in, const char *name, FILE *out, int argc,
              char *const argv[], char err[ERRLEN]);

#endif
