/* fasttab.c — the tables of the double-precision path's ln and gamma (fasttab.h). */
#include "fasttab.h"

void fasttab_setup(fast_tables *ft, double gamma)
{
    ft->ig = 1.0 / gamma;
    for (int i = 0; i <= 1 << LNT_BITS; i++) ft->lnt[i] = log1p((double)i / (1 << LNT_BITS));
    for (int j = 0; j <= GAM_OCT << GAM_BITS; j++)
        ft->gam[j] = (float)pow(ldexp(1.0 + (double)(j & ((1 << GAM_BITS) - 1)) / (1 << GAM_BITS),
                                      (j >> GAM_BITS) - GAM_OCT), ft->ig);
    for (int e = 0; e < 256; e++) ft->pow2[e] = ldexp(1.0, e - 136);
    for (int j = 0; j <= GAM_OCT << 9; j++) {
        double lo = ldexp(1.0 + (double)(j & 511) / 512, (j >> 9) - GAM_OCT);
        double hi = ldexp(1.0 + (double)((j & 511) + 1) / 512, (j >> 9) - GAM_OCT);
        int k = (int)(255 * pow(lo, ft->ig) + 0.5);
        double t = pow((k + 0.5) / 255, gamma);
        ft->c8[j] = (unsigned char)(k > 255 ? 255 : k);
        ft->t8[j] = k < 255 && t < hi ? (float)t : 2.0f;
    }
    memset(ft->c8 + (GAM_OCT << 9) + 1, 0, 3);
    ft->fast8 = ft->c8[0] == 0 && ft->t8[0] > 0x1p-40;
}
