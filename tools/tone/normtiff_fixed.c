/* normtiff_fixed.c — the tables of normtiff's fixed-point arithmetic (normtiff_fixed.h). */
#include "tone/normtiff_fixed.h"

#include <math.h>
#include <stdlib.h>

#define MESBLENDHI 5.62         /* the blend weight runs linearly in luminance from */
#define MESBLENDLO 5.62e-3      /* 0 at MESBLENDLO to 256 at MESBLENDHI (normtiff_fixed.h) */
#define LUMAPMAX   65535        /* normtiff's luminance map holds 16-bit entries */

static int brt_round(double v) { return (int)(v >= 0 ? v + 0.5 : v - 0.5); }

void compat_setup(compat_tables *t, const colour_space *cs, const dt_options *o,
                  double exposure, int std_input)
{
    for (int c = 0; c < 3; c++) {
        t->clfb[c] = (int)(4096 * cs->clf[c] + 0.5);
        double d = cs->clf[c] > 0.001 ? cs->clf[c] : 0.001;
        t->cdiv[c] = (int)(4096 * pow(d, 1.0 / o->gamma));
        if (t->cdiv[c] < 1) t->cdiv[c] = 1;  /* normtiff would divide by zero */
        t->rcdiv[c] = ((1ULL << 40) + (uint64_t)t->cdiv[c] - 1) / (uint64_t)t->cdiv[c];
    }
    t->rls[0] = 0;
    for (uint64_t i = 1; i < 256; i++) t->rls[i] = ((1ULL << 32) + i - 1) / i;
    for (int i = 0; i < GAMTSZ; i++)
        t->gamb[i] = (unsigned char)(256 * pow((i + 0.5) / GAMTSZ, 1.0 / o->gamma));
    t->need = cs->need;
    /* normtiff applies the colour matrix in 16.16 fixed point: each entry rounded to a
     * multiple of 2^-16, the mantissas' products summed exactly and the sum floored */
    for (int c = 0; c < 3; c++)
        for (int k = 0; k < 3; k++) t->mi[c][k] = (int64_t)llround(65536.0 * cs->m.a[c][k]);
    for (int i = 0; i < 256; i++) {
        t->logi[i] = brt_round(BRTSCALE * log((i + 0.5) / 256));
        t->brte[i] = brt_round(BRTSCALE * LN2 * (i - 128));
    }
    t->inpsf = cs->efficacy / exposure;
    if (std_input && t->inpsf < 179 + 1e-5 && 179 < t->inpsf + 1e-5) t->inpsf = 179;
    t->inpsfb = brt_round(BRTSCALE * log(t->inpsf));
    t->mesup = brt_round(BRTSCALE * log(MESUPPER));
    t->meslow = brt_round(BRTSCALE * log(MESLOWER));
    for (int i = 0; i < t->mesup - t->meslow && i < 2048; i++) {
        double pf = 256 * (exp((t->meslow + i) / (double)BRTSCALE) - MESBLENDLO) /
                    (MESBLENDHI - MESBLENDLO);
        /* above 255 (only code 442): undefined in normtiff, the build decides */
        t->photofact[i] = pf >= 256 ? o->mes442 : pf > 0 ? (int)pf : 0;
    }
}

/* A linear mapping's display fraction of brightness b, in normtiff's order of
 * operations (normtiff_fixed.h); em = (inpsf·t)/Ld_max. */
static double linear_fraction(double em, double inpsf, const dt_options *o, double b)
{
    double d = (em / inpsf) * exp(b / BRTSCALE);
    double mind = 1.0 / o->ldyn;
    d = d >= 2 * mind ? d - mind : d * d / (4 * mind);
    return d / (1 - mind);
}

int compat_lumap(const compat_tables *t, const mapping *mp, const histogram *hg,
                 const dt_options *o, double bmin, double bmax, int **lumap)
{
    int32_t lbmin = (int32_t)bmin, lbmax = (int32_t)bmax;
    size_t nl = (size_t)(lbmax - lbmin) + 1;
    int *lm = malloc(nl * sizeof *lm);
    if (!lm) return -1;
    double em = (t->inpsf * mp->scale) / o->lmax;
    for (size_t i = 0; i < nl; i++) {
        double d;
        if (mp->linear) {
            d = linear_fraction(em, t->inpsf, o, bmin + (double)i);
        } else {  /* normtiff's interpolation of the cumulative histogram */
            double x = bmax > bmin ? (double)i / (bmax - bmin) * hg->len : 0;
            int j = (int)x;
            x -= j;
            double pp = (1 - x) * mp->cumf[j] + x * mp->cumf[j + 1];
            double ldmin = o->lmax / o->ldyn;
            double ld = ldmin * exp(log(o->ldyn) * pp);
            d = (ld - ldmin) / (o->lmax - ldmin);
        }
        double v = d > 0 ? LUMAPRES * pow(d, 1.0 / o->gamma) : 0;
        lm[i] = v < LUMAPMAX ? (int)v : LUMAPMAX;
    }
    *lumap = lm;
    return 0;
}
