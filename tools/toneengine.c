/* toneengine.c — the two passes over a picture, on threads (toneengine.h). */
#include "toneengine.h"

#include "fasttab.h"
#include "histadj.h"
#include "normtiff_fixed.h"
#include "tonekernel.h"
#include "tonepass.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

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

static int nomem(const picture *p, char err[CLI_ERRLEN])
{
    snprintf(err, CLI_ERRLEN, "%.200s: out of memory (picture of %d x %d pixels)", p->r.name,
             p->w, p->h);
    return -1;
}

static int black_error(const picture *p, char err[CLI_ERRLEN])
{
    snprintf(err, CLI_ERRLEN, "%.200s: no pixel above the histogram floor (%.3g cd/m2): "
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
            if (!(en->p->prims[k] < COLOUR_STD_PRIMS[k] + 1e-5 &&
                  COLOUR_STD_PRIMS[k] < en->p->prims[k] + 1e-5))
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

static int setup(tone_state *st, const colour_space *cs, char err[CLI_ERRLEN])
{
    engine *en = &st->en;
    const dt_options *o = en->o;
    const picture *p = en->p;
    double bhi;
    if (setup_arithmetic(en, cs, &bhi) < 0) return nomem(p, err);
    if (bhi < MINBRT) return black_error(p, err);
    if (bhi - MINBRT > 16e6) {
        snprintf(err, CLI_ERRLEN, "%.200s: EXPOSURE %g gives an unusable brightness range",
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
static int pass1(tone_state *st, picture *p, char err[CLI_ERRLEN])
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
static int gather_histogram(tone_state *st, char err[CLI_ERRLEN])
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
static int mapping_tables(tone_state *st, char err[CLI_ERRLEN])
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
static int pass2(tone_state *st, tiffout *to, char err[CLI_ERRLEN])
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

int tone_map(const dt_options *o, picture *p, const colour_space *cs, tiffout *to,
             char err[CLI_ERRLEN])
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
