/* histadj.c — histogram adjustment: the clipped histogram and the mapping (histadj.h). */
#include "tone/histadj.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

/* Threshold-vs-intensity: the just-noticeable luminance difference at adaptation La. */
static double tvi(double la)
{
    if (la < 1.148e-4) return 1.38e-3;
    double l = log10(la), f;
    if (l < -1.44) f = pow(0.405 * l + 1.6, 2.18) - 2.86;
    else if (l < -0.0184) f = l - 0.395;
    else if (l < 1.9) f = pow(0.249 * l + 0.65, 2.7) - 0.72;
    else f = l - 1.255;
    return pow(10.0, f);
}

int tone_hist_alloc(histogram *hg, double bmin, double bmax, char err[ERRLEN])
{
    int i0 = ((int)floor(bmin) - MINBRT) / HISTEP;
    int i1 = ((int)floor(bmax) - MINBRT) / HISTEP;
    hg->brt0 = MINBRT + i0 * HISTEP;
    hg->len = i1 - i0 + 1;
    hg->bmin = bmin;
    hg->bmax = bmax;
    hg->h = calloc((size_t)hg->len, sizeof *hg->h);
    if (!hg->h) {
        snprintf(err, ERRLEN, "out of memory for a histogram of %d bins", hg->len);
        return -1;
    }
    return 0;
}

double tone_row_weight(int v, int n, int stack)
{
    int ph = n / stack;
    int r = v % ph;
    return cos(((r + 0.5) / ph - 0.5) * PI);
}

/* One clipping pass over h (total weight t): the cumulative fractions it starts from
 * into cumf, then every bin above its ceiling trimmed to it; returns the weight trimmed. */
static double clip_pass(const histogram *hg, const dt_options *o, int integral, double t,
                        double *h, double *cumf)
{
    double ldyn = o->ldyn, ldmax = o->lmax, ldmin = ldmax / ldyn, logld = log(ldyn);
    double s = 0;
    for (int i = 0; i < hg->len; i++) {
        /* normtiff keeps the cumulative fractions in single precision: -compat rounds
         * them so (it decides ~1 lumap entry in 1e5 that falls next to an integer) */
        cumf[i] = o->compat ? (double)(float)(s / t) : s / t;
        s += h[i];
    }
    cumf[hg->len] = 1.0;
    cumf[hg->len + 1] = 1.0;
    double tr = t * (hg->bmax - hg->bmin) / ((double)hg->len * BRTSCALE * logld);
    double ceiling = integral ? floor(tr + 1.0) : tr + 1.0, trim = 0;
    for (int i = hg->len; i--;) {
        if (o->hcontr) {
            double lw = exp((hg->brt0 + i * HISTEP + 0.5 * HISTEP) / BRTSCALE);
            double ld = ldmin * exp(logld * 0.5 * (cumf[i] + cumf[i + 1]));
            ceiling = tr * (tvi(ld) * lw) / (tvi(lw) * ld) + 1.0;
            if (integral) ceiling = floor(ceiling);
        }
        if (h[i] > ceiling) {
            trim += h[i] - ceiling;
            h[i] = ceiling;
        }
    }
    return trim;
}

static int linear_mapping(const histogram *hg, const dt_options *o, double lwavg,
                          mapping *mp)
{
    double ldmax = o->lmax, ldmin = ldmax / o->ldyn, ldavg = sqrt(ldmax * ldmin);
    mp->linear = 1;
    if (o->hcontr) mp->scale = tvi(ldavg) / tvi(lwavg);
    else mp->scale = ldmax / exp(hg->bmax / BRTSCALE);
    return 0;
}

int tone_compute_mapping(const histogram *hg, const dt_options *o, int integral,
                         mapping *mp, char err[ERRLEN])
{
    double sum = 0, total = 0;
    for (int i = 0; i < hg->len; i++) {
        total += hg->h[i];
        sum += (hg->brt0 + i * HISTEP + 0.5 * HISTEP) * hg->h[i];
    }
    if (!(total > 0)) {
        snprintf(err, ERRLEN, "no pixel above the histogram floor");
        return -1;
    }
    double lwavg = exp(sum / total / BRTSCALE);
    mp->cumf = NULL;
    if (o->linear || hg->bmax - hg->bmin < BRTSCALE * log(o->ldyn))
        return linear_mapping(hg, o, lwavg, mp);
    double *h = malloc((size_t)hg->len * sizeof *h);
    double *cumf = malloc(((size_t)hg->len + 2) * sizeof *cumf);
    if (!h || !cumf) {
        free(h);
        free(cumf);
        snprintf(err, ERRLEN, "out of memory for a histogram of %d bins", hg->len);
        return -1;
    }
    memcpy(h, hg->h, (size_t)hg->len * sizeof *h);
    double t = total;
    double threshold = integral ? floor(total / 500) + 1 : total / 500 + 1;
    for (;;) {
        double trim = clip_pass(hg, o, integral, t, h, cumf);
        t -= trim;
        if (t <= threshold) {
            free(h);
            free(cumf);
            return linear_mapping(hg, o, lwavg, mp);
        }
        if (!(40 * trim > t)) break;
    }
    /* As in normtiff, the cumulative fractions used are those the last clipping pass
     * started from (the final, small trimming only served to end the iteration). */
    free(h);
    mp->linear = 0;
    mp->cumf = cumf;
    return 0;
}

double tone_display_fraction(const mapping *mp, const histogram *hg, const dt_options *o,
                             double b)
{
    double ldmax = o->lmax, ldmin = ldmax / o->ldyn, d;
    if (b < hg->bmin) b = hg->bmin;
    if (b > hg->bmax) b = hg->bmax;
    if (mp->linear) {
        double ld = mp->scale * exp(b / BRTSCALE);
        if (ld < 2 * ldmin) ld = ld * ld / (4 * ldmin) + ldmin;
        d = (ld - ldmin) / (ldmax - ldmin);
    } else {
        double x = hg->bmax > hg->bmin ? (b - hg->bmin) / (hg->bmax - hg->bmin) * hg->len : 0;
        int j = (int)x;
        if (j > hg->len) j = hg->len;
        x -= j;
        double p = (1 - x) * mp->cumf[j] + x * mp->cumf[j + 1];
        d = (exp(o->ldyn > 0 ? log(o->ldyn) * p : 0) - 1) / (o->ldyn - 1);
    }
    if (!(d > 0)) return 0;
    return d < 1e6 ? d : 1e6;  /* above 1 only in linear mode; channels clip later */
}
