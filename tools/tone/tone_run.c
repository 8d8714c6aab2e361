/*
 * tone_run.c — devtone's run (tone.h): the picture read and held (picstore.h), its two
 * passes on threads, each pass's rows per arithmetic, and the TIFF written (tiffout.h).
 *
 * Pass 1 runs on worker threads while the picture is read (with one thread, the reading
 * thread counts each block of 16 rows while it is still in the cache): each worker its
 * own integer histogram, summed exactly afterwards. Then the mapping (histadj.h) and its
 * table for the chosen arithmetic. Pass 2 maps 1 MiB chunks of rows on the workers while
 * this thread writes the previous chunk. The output does not depend on the number of
 * threads. No byte of output is written before the whole input has been read.
 *
 * Pass 1 counts every pixel into an integer histogram (-w weights in fixed point, so the
 * sums, and so the output, do not depend on the number of threads) and tracks the range
 * of brightness (-compat) or of t = log2 Y (the kernel's, default mode). Pass 2 maps rows
 * into TIFF samples by one of three arithmetics: normtiff's fixed point (-compat), the
 * single-precision kernel (8-bit RGB), or double precision (-b, -16, -exact, and settings
 * outside the kernel's range; tabled ln and gamma unless -exact).
 *
 * An engine is set up once and only read by the workers; each work item is one thread's
 * and writes only its own histogram, bins, range and output rows. tone_map reads every
 * row of the picture and writes every row of the TIFF (finished or aborted by its
 * caller); it frees all it allocated either way. No state outlives the call.
 */
#include "tone/tone.h"

#include "tone/colour.h"
#include "tone/histadj.h"
#include "tone/normtiff_fixed.h"
#include "pic/picstore.h"
#include "pic/rgbe.h"
#include "pic/tiffout.h"
#include "tone/tonekernel.h"

#include <math.h>
#include <pthread.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------------ the engine */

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

/* ------------------------------------------------------------------ each pass's rows */

/* Pass 1, default mode: the kernel's bins of one row, then their counts or weights. */
static void count_row(work *wk, const engine *en, int y, const unsigned char *q)
{
    const picture *p = en->p;
    kernel_row1(&en->kp, en->simd, q, p->w, wk->bins, &wk->tmin, &wk->tmax);
    const int32_t *bins = wk->bins;
    int64_t *h = wk->hist;
    if (!en->roww) {
        for (int x = 0; x < p->w; x++)
            if (bins[x] >= 0) h[bins[x]]++;
    } else if (p->xmajor) {
        for (int x = 0; x < p->w; x++)
            if (bins[x] >= 0) h[bins[x]] += en->roww[x];
    } else {
        int64_t rw = en->roww[y];
        for (int x = 0; x < p->w; x++)
            if (bins[x] >= 0) h[bins[x]] += rw;
    }
}

static void tonepass1_rows(work *wk, const engine *en, int y0, int y1)
{
    const picture *p = en->p;
    int cm[3], ls;
    for (int y = y0; y < y1; y++) {
        const unsigned char *q = picstore_row(p, y);
        if (!en->ct) {
            count_row(wk, en, y, q);
            continue;
        }
        for (int x = 0; x < p->w; x++, q += 4) {
            int32_t ib = compat_brt(en->ct, q, cm, &ls);
            if (ib == NOBRT) continue;
            size_t bin = (size_t)(ib - MINBRT) / HISTEP;
            if (bin >= en->nbins) bin = en->nbins - 1;
            wk->hist[bin]++;
            if (ib < wk->bmin) wk->bmin = ib;
            if (ib > wk->bmax) wk->bmax = ib;
        }
    }
}

static void *tonepass1(void *arg)
{
    work *wk = arg;
    const engine enc = *wk->en;
    const engine *en = &enc;
    const picture *p = en->p;
    feed *fd = wk->feed;
    for (;;) {
        pthread_mutex_lock(&fd->mu);
        int y0 = fd->next, y1 = y0 + FEED_ROWS < p->h ? y0 + FEED_ROWS : p->h;
        if (y0 >= p->h || fd->stop) {
            pthread_mutex_unlock(&fd->mu);
            break;
        }
        fd->next = y1;
        while (fd->ready < y1 && !fd->stop) pthread_cond_wait(&fd->cv, &fd->mu);
        int stop = fd->stop;
        pthread_mutex_unlock(&fd->mu);
        if (stop) break;
        tonepass1_rows(wk, en, y0, y1);
    }
    return NULL;
}

static void *tonepass2_compat(void *arg)
{
    const work *wk = arg;
    const engine enc = *wk->en;  /* a local copy: the row writes cannot alias it */
    const engine *en = &enc;
    const dt_options oc = *en->o;
    const picture *p = en->p;
    const size_t spp = oc.bw ? 1 : 3;
    for (int y = wk->y0; y < wk->y1; y++) {
        const unsigned char *q = picstore_row(p, y);
        unsigned char *row = wk->out + (size_t)(y - wk->y0) * wk->stride;
        for (int x = 0; x < p->w; x++, q += 4)
            compat_pixel(en->ct, &oc, en->lumap, en->lbmin, en->lbmax, q, row + spp * x);
    }
    return NULL;
}

static void *tonepass2_kernel(void *arg)
{
    const work *wk = arg;
    const engine en = *wk->en;  /* a local copy: the row writes cannot alias it */
    const picture *p = en.p;
    for (int y = wk->y0; y < wk->y1; y++)
        kernel_row2(&en.kp, en.simd, picstore_row(p, y), p->w,
                    wk->out + (size_t)(y - wk->y0) * wk->stride);
    return NULL;
}

/* Float decoding: display RGB of a pixel and its luminance (radiance units); 0 = black. */
static inline double float_decode(const engine *en, const unsigned char *q, double c[3])
{
    if (q[3] == 0) return 0;
    double s = en->ft->pow2[q[3]], r = (q[0] + 0.5) * s, g = (q[1] + 0.5) * s,
           b = (q[2] + 0.5) * s;
    if (en->need) {
        const double (*m)[3] = en->m.a;
        c[0] = m[0][0] * r + m[0][1] * g + m[0][2] * b;
        c[1] = m[1][0] * r + m[1][1] * g + m[1][2] * b;
        c[2] = m[2][0] * r + m[2][1] * g + m[2][2] * b;
    } else {
        c[0] = r;
        c[1] = g;
        c[2] = b;
    }
    double y = en->clf[0] * c[0] + en->clf[1] * c[1] + en->clf[2] * c[2];
    return y > 1e-300 ? y : 0;
}

/* What pass 2's double path keeps in registers for a whole chunk. */
typedef struct {
    int bw, mesopic, bits16, spp;
    double full, dmax;
} float_mode;

/* The display fraction of brightness b: the mapping itself (-exact; 16 bits, where the
 * table's error would show) or its table. */
static inline double float_fraction(const engine *en, const float_mode *fm, double b)
{
    if (en->exact || fm->bits16) return tone_display_fraction(en->mp, en->hg, en->o, b);
    double t = (b - en->dbmin) * DSTEP;
    if (t < 0) t = 0;
    if (t > fm->dmax) t = fm->dmax;
    size_t k = (size_t)t;
    double fr = t - (double)k;
    return en->dl[k] + fr * (en->dl[k + 1] - en->dl[k]);
}

/* Mesopic colour: below MESUPPER cd/m², a blend toward the scotopic grey. */
static inline void float_mesopic(const engine *en, double lum, double c[3])
{
    double lw = lum * en->inpsf;  /* cd/m² */
    if (lw < MESUPPER) {
        double s = (16 * c[0] + 156 * c[1] + 84 * c[2]) / 256;
        double pf = lw < MESLOWER ? 0 : (lw - MESLOWER) / (MESUPPER - MESLOWER);
        for (int k = 0; k < 3; k++) c[k] = s + pf * (c[k] - s);
    }
}

/* One pixel's samples at px (spp of them, 1 or 2 bytes each). */
static inline void float_pixel(const engine *en, const float_mode *fm,
                               const unsigned char *q, unsigned char *px)
{
    const fast_tables *ft = en->ft;
    const int spp = fm->spp;
    double c[3], out[3] = {0, 0, 0};
    double lum = float_decode(en, q, c);
    double b = lum > 0 ? BRTSCALE * ((en->exact ? log(lum) : fast_ln(ft, lum)) +
                                     en->lninpsf) : -HUGE_VAL;
    if (b >= MINBRT) {
        double d = float_fraction(en, fm, b);
        if (fm->bw) c[0] = c[1] = c[2] = lum;
        if (fm->mesopic) float_mesopic(en, lum, c);
        double dl = d / lum;
        if (!fm->bits16 && !en->exact) {
            for (int k = 0; k < spp; k++) px[k] = gamma8(ft, dl * c[k]);
            return;
        }
        for (int k = 0; k < spp; k++) {
            double v = dl * c[k];
            out[k] = !en->exact ? fast_gamma(ft, v) : v > 0 ? (v < 1 ? pow(v, ft->ig) : 1) : 0;
        }
    }
    if (fm->bits16) {
        for (int k = 0; k < spp; k++) {
            uint16_t s16 = (uint16_t)(out[k] * fm->full + 0.5);  /* out in [0, 1] */
            memcpy(px + 2 * k, &s16, 2);
        }
    } else {
        for (int k = 0; k < spp; k++) px[k] = (unsigned char)(out[k] * fm->full + 0.5);
    }
}

static void *tonepass2_float(void *arg)
{
    const work *wk = arg;
    const engine en = *wk->en;  /* a local copy: the row writes cannot alias it */
    const picture *p = en.p;
    float_mode fm;
    fm.bw = en.o->bw;
    fm.mesopic = en.o->mesopic;
    fm.bits16 = en.o->bits16;
    fm.spp = fm.bw ? 1 : 3;
    fm.full = fm.bits16 ? 65535.0 : 255.0;
    fm.dmax = (double)(en.ndl - 2);
    const size_t step = (size_t)fm.spp * (fm.bits16 ? 2 : 1);
    for (int y = wk->y0; y < wk->y1; y++) {
        const unsigned char *q = picstore_row(p, y);
        unsigned char *row = wk->out + (size_t)(y - wk->y0) * wk->stride;
        for (int x = 0; x < p->w; x++, q += 4) float_pixel(&en, &fm, q, row + step * x);
    }
    return NULL;
}

/* ------------------------------------------------------------------ the two passes */

#define WSCALE (1 << 20)  /* -w: histogram weights in fixed point, so sums are exact */

typedef struct {
    engine en;
    work wk[DT_MAX_THREADS];
    int nt;
    histogram hg;
    mapping mp;
    double bmin, bmax;    /* the brightness range of the picture's pixels */
    float tmin, tmax;     /* default mode: the range of t = log2 Y */
    unsigned char *buf;   /* pass 2: two chunks of TIFF rows */
} tone_state;

static int nomem(const picture *p, char err[ERRLEN])
{
    snprintf(err, ERRLEN, "%.200s: out of memory (picture of %d x %d pixels)", p->r.name,
             p->w, p->h);
    return -1;
}

static int black_error(const picture *p, char err[ERRLEN])
{
    snprintf(err, ERRLEN, "%.200s: no pixel above the histogram floor (%.3g cd/m2): "
             "the picture is black", p->r.name, exp((double)MINBRT / BRTSCALE));
    return -1;
}

/* The arithmetic's tables, and *bhi: the highest brightness any pixel can have, to size
 * a full-range histogram. −1: out of memory. */
static int setup_arithmetic(engine *en, const colour_space *cs, double *bhi)
{
    const dt_options *o = en->o;
    if (o->compat) {
        compat_tables *ct = malloc(sizeof *ct);
        if (!ct) return -1;
        int std_input = !en->p->xyze && !o->has_prims;
        for (int k = 0; k < 8; k++)  /* normtiff's equality of primaries: within 1e-5 */
            if (!(en->p->prims[k] < RGBE_STD_PRIMS[k] + 1e-5 &&
                  RGBE_STD_PRIMS[k] < en->p->prims[k] + 1e-5))
                std_input = 0;
        compat_setup(ct, cs, o, en->p->exposure, std_input);
        en->ct = ct;
        *bhi = ct->logi[255] + ct->brte[255] + ct->inpsfb;
        return 0;
    }
    fast_tables *ft = malloc(sizeof *ft);
    if (!ft) return -1;
    fasttab_setup(ft, o->gamma);
    en->ft = ft;
    en->m = cs->m;
    en->need = cs->need;
    memcpy(en->clf, cs->clf, sizeof en->clf);
    en->inpsf = cs->efficacy / en->p->exposure;
    en->lninpsf = log(en->inpsf);
    double ymax = 0;
    for (int i = 0; i < 3; i++) {
        double rs = 0;
        for (int j = 0; j < 3; j++) rs += fabs(cs->m.a[i][j]);
        ymax += fabs(cs->clf[i]) * rs;
    }
    *bhi = BRTSCALE * (en->lninpsf + log(ymax > 0 ? ymax : 1) + 128 * LN2) + HISTEP;
    return 0;
}

/* -w: the fixed-point solid-angle weight of each visual row. −1: out of memory. */
static int setup_weights(engine *en)
{
    const picture *p = en->p;
    int vn = p->xmajor ? p->w : p->h;
    en->roww = malloc((size_t)vn * sizeof *en->roww);
    if (!en->roww) return -1;
    double wsum = 0;
    for (int v = 0; v < vn; v++) wsum += tone_row_weight(v, vn, en->o->stack);
    for (int v = 0; v < vn; v++)
        en->roww[v] = llround(tone_row_weight(v, vn, en->o->stack) * vn / wsum * WSCALE);
    return 0;
}

static int setup(tone_state *st, const colour_space *cs, char err[ERRLEN])
{
    engine *en = &st->en;
    const dt_options *o = en->o;
    const picture *p = en->p;
    double bhi;
    if (setup_arithmetic(en, cs, &bhi) < 0) return nomem(p, err);
    if (bhi < MINBRT) return black_error(p, err);
    if (bhi - MINBRT > 16e6) {
        snprintf(err, ERRLEN, "%.200s: EXPOSURE %g gives an unusable brightness range",
                 p->r.name, p->exposure);
        return -1;
    }
    en->nbins = (size_t)((bhi - MINBRT) / HISTEP) + 2;
    if (!o->compat) {  /* the kernel's decoding and binning (pass 1 of the default mode) */
        kernel_decode_setup(&en->kp, cs, en->lninpsf, en->nbins);
        en->simd = !o->portable && kernel_have_avx2();
        en->exact = o->exact;
    }
    if (o->weight && setup_weights(en) < 0) return nomem(p, err);
    for (int i = 0; i < st->nt; i++) {
        work *wk = &st->wk[i];
        wk->en = en;
        wk->bmin = wk->tmin = HUGE_VALF;
        wk->bmax = wk->tmax = -HUGE_VALF;
        wk->hist = calloc(en->nbins, sizeof *wk->hist);
        if (!wk->hist) return nomem(p, err);
        if (!o->compat) {
            wk->bins = malloc((size_t)p->w * sizeof *wk->bins);
            if (!wk->bins) return nomem(p, err);
        }
    }
    return 0;
}

/* Starts fn on work items first…n−1 in threads; join_parallel waits for them (and runs
 * here any that could not be started). */
static void start_parallel(void *(*fn)(void *), work *wk, int first, int n, pthread_t *tid,
                           int *started)
{
    for (int i = first; i < n; i++) started[i] = pthread_create(&tid[i], NULL, fn, &wk[i]) == 0;
}

static void join_parallel(void *(*fn)(void *), work *wk, int first, int n, pthread_t *tid,
                          const int *started)
{
    for (int i = first; i < n; i++) {
        if (started[i]) pthread_join(tid[i], NULL);
        else fn(&wk[i]);
    }
}

/* Pass 1, while the picture is read: this thread reads rows and hands them out in
 * blocks, then helps. */
static int pass1(tone_state *st, picture *p, char err[ERRLEN])
{
    feed fd = {PTHREAD_MUTEX_INITIALIZER, PTHREAD_COND_INITIALIZER, 0, 0, 0};
    int nt = st->nt;
    for (int i = 0; i < nt; i++) st->wk[i].feed = &fd;
    pthread_t tid[DT_MAX_THREADS];
    int started[DT_MAX_THREADS] = {0};
    start_parallel(tonepass1, st->wk, 1, nt, tid, started);
    int bad = 0;
    /* hold the stream's lock: getc() then skips the per-byte locking it does once a
     * process has threads */
    flockfile(p->fp);
    for (int y = 0; y < p->h && !bad; y++) {
        bad = picstore_read_row(p, y, err) < 0;
        if (nt == 1 && !bad && ((y + 1) % FEED_ROWS == 0 || y + 1 == p->h)) {
            /* alone: count each block while it is still in the cache */
            int b0 = y / FEED_ROWS * FEED_ROWS;
            tonepass1_rows(&st->wk[0], &st->en, b0, y + 1);
            fd.next = y + 1;
        } else if (bad || (y + 1) % FEED_ROWS == 0 || y + 1 == p->h) {
            pthread_mutex_lock(&fd.mu);
            fd.ready = y + 1;
            fd.stop = bad;
            pthread_cond_broadcast(&fd.cv);
            pthread_mutex_unlock(&fd.mu);
        }
    }
    funlockfile(p->fp);
    if (!bad) tonepass1(&st->wk[0]);
    join_parallel(tonepass1, st->wk, 1, nt, tid, started);
    for (int i = 0; i < nt; i++) st->wk[i].feed = NULL;
    return bad ? -1 : 0;
}

/* The workers' histograms summed into the first one's, and the ranges merged; then the
 * histogram over the bins from the darkest to the brightest pixel. */
static int gather_histogram(tone_state *st, char err[ERRLEN])
{
    engine *en = &st->en;
    const dt_options *o = en->o;
    work *wk = st->wk;
    double bmin = HUGE_VAL, bmax = -HUGE_VAL;
    float tmin = HUGE_VALF, tmax = -HUGE_VALF;
    for (int i = 0; i < st->nt; i++) {
        if (wk[i].bmin < bmin) bmin = wk[i].bmin;
        if (wk[i].bmax > bmax) bmax = wk[i].bmax;
        tmin = k_min(tmin, wk[i].tmin);
        tmax = k_max(tmax, wk[i].tmax);
        if (i)
            for (size_t k = 0; k < en->nbins; k++) wk[0].hist[k] += wk[i].hist[k];
    }
    if (!o->compat && tmin <= tmax) {  /* t = log2 Y → brightness; bins as the kernel's */
        bmin = BRTSCALE * ((double)tmin * LN2 + en->lninpsf);
        bmax = BRTSCALE * ((double)tmax * LN2 + en->lninpsf);
    }
    if (!(bmin <= bmax)) return black_error(en->p, err);
    histogram *hg = &st->hg;
    if (tone_hist_alloc(hg, bmin, bmax, err) < 0) return -1;
    if (!o->compat) {  /* the bins holding the darkest and the brightest pixel */
        int i0 = (int)k_min(k_bin(&en->kp, tmin), en->kp.nb1);
        int i1 = (int)k_min(k_bin(&en->kp, tmax), en->kp.nb1);
        hg->brt0 = MINBRT + i0 * HISTEP;
        hg->len = i1 - i0 + 1;
        free(hg->h);
        hg->h = calloc((size_t)hg->len, sizeof *hg->h);
        if (!hg->h) return nomem(en->p, err);
    }
    size_t i0 = (size_t)(hg->brt0 - MINBRT) / HISTEP;
    double scale = o->weight ? 1.0 / WSCALE : 1.0;
    for (int i = 0; i < hg->len; i++)
        hg->h[i] = i0 + (size_t)i < en->nbins ? (double)wk[0].hist[i0 + (size_t)i] * scale : 0;
    st->bmin = bmin;
    st->bmax = bmax;
    st->tmin = tmin;
    st->tmax = tmax;
    return 0;
}

/* The mapping as a table over brightness, for the arithmetic pass 2 takes. */
static int mapping_tables(tone_state *st, char err[ERRLEN])
{
    engine *en = &st->en;
    const dt_options *o = en->o;
    const mapping *mp = &st->mp;
    const histogram *hg = &st->hg;
    if (o->compat) {
        en->lbmin = (int32_t)st->bmin;
        en->lbmax = (int32_t)st->bmax;
        if (compat_lumap(en->ct, mp, hg, o, st->bmin, st->bmax, &en->lumap) < 0)
            return nomem(en->p, err);
        return 0;
    }
    int k = kernel_table(&en->kp, mp, hg, o, en->ft, en->inpsf, st->tmin, st->tmax,
                         &en->ktab);
    if (k < 0) return nomem(en->p, err);
    en->kernel = k;
    if (!en->kernel && !en->exact && !o->bits16) {
        en->dbmin = st->bmin;
        en->ndl = (size_t)((st->bmax - st->bmin) * DSTEP) + 3;
        en->dl = malloc(en->ndl * sizeof *en->dl);
        if (!en->dl) return nomem(en->p, err);
        for (size_t i = 0; i < en->ndl; i++)
            en->dl[i] = tone_display_fraction(mp, hg, o, st->bmin + (double)i / DSTEP);
    }
    return 0;
}

/* Splits rows y0…y1 over the workers, whose rows go to `base` (row y0), and starts them. */
static void start_chunk(tone_state *st, void *(*fn)(void *), int y0, int y1,
                        unsigned char *base, size_t stride, pthread_t *tid, int *started)
{
    int n = st->nt;
    for (int i = 0; i < n; i++) {
        work *wk = &st->wk[i];
        wk->y0 = y0 + (int)((int64_t)(y1 - y0) * i / n);
        wk->y1 = y0 + (int)((int64_t)(y1 - y0) * (i + 1) / n);
        wk->stride = stride;
        wk->out = base + (size_t)(wk->y0 - y0) * stride;
    }
    start_parallel(fn, st->wk, 0, n, tid, started);
}

/* Pass 2: map chunks of rows in parallel; this thread writes chunk k while the workers
 * map chunk k + 1. */
static int pass2(tone_state *st, tiffout *to, char err[ERRLEN])
{
    engine *en = &st->en;
    const dt_options *o = en->o;
    const picture *p = en->p;
    int spp = o->bw ? 1 : 3, nt = st->nt;
    size_t stride = (size_t)p->w * spp * (o->bits16 ? 2 : 1);
    int chunk = (int)((1u << 20) / stride);  /* 1 MiB chunks: 2 MiB in all */
    if (chunk < nt) chunk = nt;
    if (chunk > p->h) chunk = p->h;
    st->buf = malloc(2 * stride * (size_t)chunk);
    if (!st->buf) return nomem(p, err);
    void *(*fn)(void *) = o->compat ? tonepass2_compat
                          : en->kernel ? tonepass2_kernel : tonepass2_float;
    en->mp = &st->mp;
    en->hg = &st->hg;
    pthread_t tid[DT_MAX_THREADS];
    int started[DT_MAX_THREADS] = {0};
    int rc = 0;
    for (int k = 0, y0 = 0; y0 < p->h && rc == 0; k++, y0 += chunk) {
        unsigned char *cur = st->buf + (size_t)(k & 1) * stride * (size_t)chunk;
        int y1 = y0 + chunk < p->h ? y0 + chunk : p->h;
        if (k == 0) {  /* the first chunk: nothing to write meanwhile */
            start_chunk(st, fn, y0, y1, cur, stride, tid, started);
            join_parallel(fn, st->wk, 0, nt, tid, started);
        }
        int n0 = y1, n1 = y1 + chunk < p->h ? y1 + chunk : p->h;  /* the next chunk */
        if (n0 < p->h) {
            unsigned char *nxt = st->buf + (size_t)((k + 1) & 1) * stride * (size_t)chunk;
            start_chunk(st, fn, n0, n1, nxt, stride, tid, started);
        }
        for (int y = y0; y < y1 && rc == 0; y++)
            rc = tiffout_row(to, cur + (size_t)(y - y0) * stride, y, err);
        if (n0 < p->h) join_parallel(fn, st->wk, 0, nt, tid, started);
    }
    return rc;
}

static void tone_free(tone_state *st)
{
    for (int i = 0; i < DT_MAX_THREADS; i++) {
        free(st->wk[i].hist);
        free(st->wk[i].bins);
    }
    free(st->buf);
    free(st->en.lumap);
    free(st->en.dl);
    free(st->en.ktab);
    free(st->en.roww);
    free(st->hg.h);
    free(st->mp.cumf);
    free(st->en.ct);
    free(st->en.ft);
}

/* Every row of p (opened, nothing read yet) mapped into to (opened). */
static int tone_map(const dt_options *o, picture *p, const colour_space *cs, tiffout *to,
                    char err[ERRLEN])
{
    tone_state *st = calloc(1, sizeof *st);
    if (!st) return nomem(p, err);
    st->en.o = o;
    st->en.p = p;
    st->nt = o->threads;
    int rc = setup(st, cs, err);
    if (rc == 0) rc = pass1(st, p, err);
    if (rc == 0) rc = gather_histogram(st, err);
    if (rc == 0) rc = tone_compute_mapping(&st->hg, o, !o->weight, &st->mp, err);
    if (rc == 0) rc = mapping_tables(st, err);
    if (rc == 0) rc = pass2(st, to, err);
    tone_free(st);
    free(st);
    return rc;
}

/* ------------------------------------------------------------------ the run */

/* The picture against the options: its primaries, and -stack's panels. */
static int check_picture(const dt_options *o, const picture *p, char err[ERRLEN])
{
    if (!p->xyze && colour_check_primaries(p->prims, "input PRIMARIES", err) < 0) return -1;
    int vn = p->xmajor ? p->w : p->h;
    if (o->weight && vn % o->stack) {
        snprintf(err, ERRLEN, "-stack %d: the picture's %d rows do not split into %d "
                 "panels", o->stack, vn, o->stack);
        return -1;
    }
    return 0;
}

/* The TIFF, mapped from the open picture, under the output's name only when complete. */
static int write_tiff(const dt_options *o, picture *p, const colour_space *cs,
                      const char *description, char err[ERRLEN])
{
    tiffout_layout l;
    memset(&l, 0, sizeof l);
    l.w = p->w;
    l.h = p->h;
    l.grey = o->bw;
    l.bits16 = o->bits16;
    l.lzw = o->lzw;
    l.xmajor = p->xmajor;
    l.scan_neg = p->scan_neg;
    l.pix_neg = p->pix_neg;
    l.prims = o->has_prims ? o->prims : NULL;
    l.description = description;
    tiffout to;
    if (tiffout_open(&to, o->out, &l, err) < 0) return -1;
    if (tone_map(o, p, cs, &to, err) < 0) {
        tiffout_abort(&to);
        return -1;
    }
    return tiffout_finish(&to, err);
}

int devtone_run(const dt_options *o, FILE *in, const char *name, int argc,
                char *const argv[], char err[ERRLEN])
{
    picture p;
    colour_space cs;
    int rc = picstore_open(&p, in, name, err);
    if (rc == 0) rc = check_picture(o, &p, err);
    if (rc == 0)
        rc = colour_setup(&cs, p.prims, p.xyze, o->has_prims ? o->prims : RGBE_STD_PRIMS,
                          o->bw, err);
    if (rc < 0) {
        picstore_close(&p);
        return -1;
    }
    /* the command line, for the TIFF's ImageDescription */
    rgbe_header args;
    memset(&args, 0, sizeof args);
    if (rgbe_header_add_args(&args, argc, argv) < 0) {
        snprintf(err, ERRLEN, "out of memory for the command line");
        rc = -1;
    } else {
        if (args.len) args.text[args.len - 1] = '\0';
        rc = write_tiff(o, &p, &cs, args.text ? args.text : "devtone", err);
    }
    rgbe_header_free(&args);
    picstore_close(&p);
    return rc;
}
