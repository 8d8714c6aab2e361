/* tonepass.c — the rows of devtone's two passes, per arithmetic (tonepass.h). */
#include "tonepass.h"

#include <math.h>
#include <string.h>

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

void tonepass1_rows(work *wk, const engine *en, int y0, int y1)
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

void *tonepass1(void *arg)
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

void *tonepass2_compat(void *arg)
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

void *tonepass2_kernel(void *arg)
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

void *tonepass2_float(void *arg)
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
