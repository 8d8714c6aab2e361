/*
 * tonepass.h — the per-row work of devtone's two passes, shared by the engine's threads.
 *
 * Pass 1 counts every pixel into an integer histogram (-w weights in fixed point, so the
 * sums, and so the output, do not depend on the number of threads) and tracks the range
 * of brightness (-compat) or of t = log2 Y (the kernel's, default mode). Pass 2 maps rows
 * into TIFF samples by one of three arithmetics: normtiff's fixed point (-compat), the
 * single-precision kernel (8-bit RGB), or double precision (-b, -16, -exact, and settings
 * outside the kernel's range; tabled ln and gamma unless -exact).
 *
 * Contract: an engine is set up by toneengine.c and only read here; each work item is
 * one thread's, and writes only its own histogram, bins, range and output rows. The
 * thread functions take a work item and return NULL; none fails, prints or exits.
 */
#ifndef RADPANO_TONEPASS_H
#define RADPANO_TONEPASS_H

#include "colour.h"
#include "devtone_options.h"
#include "fasttab.h"
#include "histadj.h"
#include "normtiff_fixed.h"
#include "picstore.h"
#include "tonekernel.h"

#include <pthread.h>
#include <stddef.h>
#include <stdint.h>

#define FEED_ROWS 16      /* rows handed from the reading thread to pass 1, a block */

typedef struct {
    const dt_options *o;
    const picture *p;
    /* compat */
    compat_tables *ct;
    int *lumap;
    int32_t lbmin, lbmax;
    /* float */
    fast_tables *ft;
    mat3 m;
    int need;
    double clf[3], inpsf, lninpsf;
    int64_t *roww;        /* -w: fixed-point weight of each visual row */
    double *dl;           /* display fraction at bmin + k / DSTEP */
    size_t ndl;
    double dbmin;
    kparams kp;           /* the single-precision kernel: pass 1, and pass 2 when `kernel` */
    int kernel, simd, exact;
    float *ktab;          /* the kernel's table (kp.tab) */
    const mapping *mp;    /* -exact: the mapping itself */
    const histogram *hg;
    /* both */
    size_t nbins;         /* full-range histogram: bin i holds MINBRT + 16 i … + 16 */
} engine;

/* Rows handed from the reading thread to the first-pass workers, in blocks. */
typedef struct {
    pthread_mutex_t mu;
    pthread_cond_t cv;
    int ready;   /* rows read so far */
    int next;    /* first row of the next block to hand out */
    int stop;    /* reading failed */
} feed;

typedef struct {
    const engine *en;
    int y0, y1;           /* stored rows */
    int64_t *hist;        /* pass 1 */
    int32_t *bins;        /* pass 1, default mode: one row's bins */
    feed *feed;
    double bmin, bmax;
    float tmin, tmax;     /* pass 1, default mode: the range of t */
    unsigned char *out;   /* pass 2: rows y0…y1−1 of TIFF samples */
    size_t stride;
} work;

#define DSTEP  4          /* float display-fraction table: entries per brightness unit */

/* Pass 1 over stored rows y0…y1−1 (already read) into wk's histogram and range. */
void tonepass1_rows(work *wk, const engine *en, int y0, int y1);
/* A pass-1 worker: takes blocks of rows from wk->feed as they are read. */
void *tonepass1(void *arg);
/* Pass-2 workers over rows wk->y0…y1−1. */
void *tonepass2_compat(void *arg);
void *tonepass2_kernel(void *arg);
void *tonepass2_float(void *arg);

#endif
