/*
 * aa_store.c — stage F's samples (aa.h): pass files (a list and rtrace's samples for it)
 * read record by record into one store over D's grid.
 */
#include "adaptive/aa.h"
#include "common/pixlist.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MAX_STORE_BYTES (1LL << 34)

void aa_store_free(aa_store *s)
{
    free(s->rgbe);
    free(s->present);
    free(s->nrm);
    free(s->dist);
    free(s->mod);
    free(s->mixed);
    memset(s, 0, sizeof *s);
}

int aa_store_init(aa_store *s, const aa_grid *g, char err[ERRLEN])
{
    memset(s, 0, sizeof *s);
    if (g->f < 1 || g->f > AA_MAX_FACTOR) {
        snprintf(err, ERRLEN, "factor %d is out of range (1..%d)", g->f, AA_MAX_FACTOR);
        return -1;
    }
    if (g->W < 1 || g->H < 1 || g->W * g->f > RGBE_MAX_DIM || g->H * g->f > RGBE_MAX_DIM) {
        snprintf(err, ERRLEN, "picture %ld x %ld at factor %d: each side must be 1 .. %d "
                 "subpixels", g->W, g->H, g->f, RGBE_MAX_DIM);
        return -1;
    }
    if (g->K < 1 || g->H % g->K) {
        snprintf(err, ERRLEN, "-stack %d does not divide the picture height %ld", g->K,
                 g->H);
        return -1;
    }
    s->g = *g;
    s->fw = g->W * g->f;
    s->fh = g->H * g->f;
    size_t n = (size_t)g->W * (size_t)g->H, nsub = (size_t)s->fw * (size_t)s->fh;
    double bytes = 4.0 * (double)nsub + 32.0 * (double)n;
    if (bytes > (double)MAX_STORE_BYTES) {
        snprintf(err, ERRLEN, "picture %ld x %ld at factor %d needs %.3g bytes of "
                 "samples (at most %lld)", g->W, g->H, g->f, bytes, MAX_STORE_BYTES);
        return -1;
    }
    s->rgbe = calloc(nsub, 4);
    s->present = calloc(n, sizeof *s->present);
    s->nrm = calloc(n, 3 * sizeof *s->nrm);
    s->dist = calloc(n, sizeof *s->dist);
    s->mod = calloc(n, sizeof *s->mod);
    s->mixed = calloc(n, 1);
    if (!s->rgbe || !s->present || !s->nrm || !s->dist || !s->mod || !s->mixed) {
        snprintf(err, ERRLEN, "out of memory for the samples of %ld x %ld pixels at "
                 "factor %d (%.3g bytes)", g->W, g->H, g->f, bytes);
        aa_store_free(s);
        return -1;
    }
    return 0;
}

/* One sample record: 7 floats and a tab-ended name, hashed. 0, 1 at a clean end of file,
 * or −1 with the reason in why. */
static int read_record(FILE *fp, float v[7], uint64_t *hash, const char **why)
{
    size_t got = fread(v, sizeof(float), 7, fp);
    if (got == 0 && feof(fp)) return 1;
    if (got != 7) {
        *why = ferror(fp) ? "read error" : "truncated (fewer than 7 floats)";
        return -1;
    }
    uint64_t h = 0xcbf29ce484222325ULL;
    for (int n = 0;; n++) {
        int ch = getc(fp);
        if (ch == EOF) {
            *why = ferror(fp) ? "read error" : "truncated (the modifier name has no tab)";
            return -1;
        }
        if (ch == '\t') break;
        if (n >= AA_MAX_MODNAME || ch == '\n' || ch == ' ' || ch == 0) {
            *why = "not a modifier name (too long, or white space or a NUL in it): is it "
                   "rtrace -ff -ovLNm output?";
            return -1;
        }
        h = (h ^ (unsigned char)ch) * 0x100000001b3ULL;
    }
    for (int k = 0; k < 7; k++)
        if (!isfinite(v[k])) {
            *why = "a value is not finite";
            return -1;
        }
    *hash = h;
    return 0;
}

/* Whether the geometry of a sample differs from the pixel's first sample's. */
static int geometry_differs(const aa_grid *g, const float *n0, float d0, uint64_t m0,
                            const float *n1, float d1, uint64_t m1)
{
    if (m0 != m1) return 1;
    double dot = (double)n0[0] * n1[0] + (double)n0[1] * n1[1] + (double)n0[2] * n1[2];
    if (dot < g->ncos) return 1;
    double lo = d0 < d1 ? d0 : d1;
    return fabs((double)d0 - d1) > g->zrel * lo;
}

static void put_sample(aa_store *s, long R, long C, const float v[7], uint64_t hash)
{
    int f = s->g.f;
    size_t p = (size_t)(R / f) * (size_t)s->g.W + (size_t)(C / f);
    rgbe_from_float(v[0], v[1], v[2], s->rgbe + 4 * ((size_t)R * (size_t)s->fw + (size_t)C));
    if (!s->present[p]) {
        memcpy(s->nrm + 3 * p, v + 4, 3 * sizeof(float));
        s->dist[p] = v[3];
        s->mod[p] = hash;
    } else if (geometry_differs(&s->g, s->nrm + 3 * p, s->dist[p], s->mod[p], v + 4, v[3],
                                hash)) {
        s->mixed[p] = 1;
    }
    s->present[p] |= (uint16_t)(1u << ((R % f) * f + C % f));
    s->samples++;
}

int aa_store_add(aa_store *s, FILE *list, const char *list_name, FILE *smp,
                 const char *smp_name, char err[ERRLEN])
{
    pixlist pl;
    pixlist_init(&pl, list, list_name, s->fw, s->fh, "subpixel", "grid of D's render");
    long R, C;
    int k, rc = 0;
    while ((k = pixlist_next(&pl, &R, &C, err)) != 0) {
        if (k < 0) {
            rc = -1;
            break;
        }
        const char *why = NULL;
        int f = s->g.f;
        size_t p = (size_t)(R / f) * (size_t)s->g.W + (size_t)(C / f);
        if (s->present[p] >> ((R % f) * f + C % f) & 1) {
            snprintf(err, ERRLEN, "%s line %ld: subpixel %ld %ld was traced before (in an "
                     "earlier pass)", list_name, pl.lineno, R, C);
            rc = -1;
            break;
        }
        float v[7];
        uint64_t hash;
        int got = read_record(smp, v, &hash, &why);
        if (got != 0) {
            snprintf(err, ERRLEN, "%s: record %ld (subpixel %ld %ld of %s): %s", smp_name,
                     pl.lineno, R, C, list_name, got > 0 ? "missing (the file ends early)" : why);
            rc = -1;
            break;
        }
        put_sample(s, R, C, v, hash);
    }
    pixlist_done(&pl);
    if (rc == 0 && getc(smp) != EOF) {
        snprintf(err, ERRLEN, "%s: more records than the %ld subpixels %s lists", smp_name,
                 pl.lineno, list_name);
        rc = -1;
    }
    return rc;
}

double aa_pixel_luminance(const aa_store *s, long r, long c)
{
    int f = s->g.f;
    unsigned mask = s->present[(size_t)r * (size_t)s->g.W + (size_t)c];
    if (!mask) return -1;
    double sum = 0;
    int n = 0;
    for (int k = 0; k < f * f; k++) {
        if (!(mask >> k & 1)) continue;
        long R = r * f + k / f, C = c * f + k % f;
        float rgb[3];
        rgbe_to_float(s->rgbe + 4 * ((size_t)R * (size_t)s->fw + (size_t)C), rgb);
        sum += rgbe_luminance(rgb, 1.0);
        n++;
    }
    return sum / n;
}
