/*
 * fisheye_pano.c — eq2fish's input (fisheye.h): an over-under stereo panorama read whole
 * and checked, one eye's half kept as float RGB (or, for -eye mean, the two halves
 * averaged pixel by pixel: the same pixel of each half looks along the same direction).
 *
 * The size is checked before anything is allocated (the orientation, an even height,
 * W = H), and the rows are allocated one by one as they arrive, so a header's claimed
 * size costs nothing until its scanlines exist. Every scanline is read, those of the
 * other eye decoded and dropped, so a truncated or corrupt file is refused before
 * anything is written. The header's lines are kept for the output's provenance, less
 * EXPOSURE (divided out when the fisheye is written), VIEW and PIXASPECT (the
 * panorama's, not the fisheye's).
 */
#include "rays/fisheye.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

void fish_pano_free(fish_pano *p)
{
    if (p->rows)
        for (int y = 0; y < p->half; y++) free(p->rows[y]);
    free(p->rows);
    p->rows = NULL;
    rgbe_header_free(&p->prov);
}

static int starts(const char *s, size_t n, const char *prefix)
{
    size_t k = strlen(prefix);
    return n >= k && !strncmp(s, prefix, k);
}

/* The input's header lines less EXPOSURE=, VIEW= and PIXASPECT=, into p->prov. */
static int keep_provenance(fish_pano *p, const rgbe_header *h, const char *name,
                           char err[ERRLEN])
{
    p->prov.xyze = h->xyze;
    const char *s = h->text ? h->text : "";
    while (*s) {
        const char *nl = strchr(s, '\n');
        size_t n = nl ? (size_t)(nl - s) : strlen(s);
        if (!starts(s, n, "EXPOSURE=") && !starts(s, n, "VIEW=") &&
            !starts(s, n, "PIXASPECT=")) {
            char *line = malloc(n + 1);
            if (!line) {
                snprintf(err, ERRLEN, "%s: out of memory for the header", name);
                return -1;
            }
            memcpy(line, s, n);
            line[n] = '\0';
            int rc = rgbe_header_add(&p->prov, line);
            free(line);
            if (rc < 0) {
                snprintf(err, ERRLEN, "%s: out of memory for the header", name);
                return -1;
            }
        }
        s += n + (nl != NULL);
    }
    return 0;
}

/* An over-under panorama: "-Y H +X W", H even, W = H. */
static int check_size(const rgbe_reader *r, const char *name, char err[ERRLEN])
{
    const rgbe_header *h = &r->hdr;
    if (!rgbe_is_standard(h)) {
        snprintf(err, ERRLEN, "%s: resolution line orientation is not '-Y H +X W' (rows top "
                 "to bottom, columns left to right); rotate or flip it first (e.g. "
                 "pflip/protate)", name);
        return -1;
    }
    if (h->height % 2) {
        snprintf(err, ERRLEN, "%s: size %d x %d: the height is odd, so this is no over-under "
                 "stereo panorama (each eye W x H/2)", name, h->width, h->height);
        return -1;
    }
    if (h->width != h->height) {
        snprintf(err, ERRLEN, "%s: size %d x %d is not an over-under stereo panorama: each "
                 "eye is W x W/2, so the width must equal the height", name, h->width,
                 h->height);
        return -1;
    }
    return 0;
}

/* Every scanline of r, the wanted ones into p->rows. */
static int read_rows(fish_pano *p, rgbe_reader *r, const char *name, int eye,
                     char err[ERRLEN])
{
    int w = p->width, half = p->half;
    size_t row_bytes = (size_t)w * 3 * sizeof(float);
    float *tmp = NULL;
    if (eye == FISH_MEAN && !(tmp = malloc(row_bytes))) {
        snprintf(err, ERRLEN, "%s: out of memory for a scanline of %d pixels", name, w);
        return -1;
    }
    int rc = 0;
    for (int y = 0; y < 2 * half && rc == 0; y++) {
        int bottom = y >= half, ry = y - bottom * half;
        int keep = eye == FISH_MEAN || (eye == FISH_RIGHT) == bottom;
        if (!keep) {
            if (rgbe_read_row_raw(r, r->buf) < 0) rc = -1;
            continue;
        }
        if (!p->rows[ry] && !(p->rows[ry] = malloc(row_bytes))) {
            snprintf(err, ERRLEN, "%s: out of memory at scanline %d for the eye's %d x %d "
                     "pixels", name, y, w, half);
            free(tmp);
            return -1;
        }
        if (eye == FISH_MEAN && bottom) {
            if (rgbe_read_row(r, tmp) < 0) {
                rc = -1;
                break;
            }
            float *row = p->rows[ry];
            for (size_t k = 0; k < (size_t)w * 3; k++) row[k] = 0.5f * row[k] + 0.5f * tmp[k];
        } else if (rgbe_read_row(r, p->rows[ry]) < 0) {
            rc = -1;
        }
    }
    if (rc < 0) snprintf(err, ERRLEN, "%s", r->err);
    free(tmp);
    return rc;
}

int fish_read_pano(fish_pano *p, FILE *in, const char *name, int eye, char err[ERRLEN])
{
    memset(p, 0, sizeof *p);
    rgbe_reader r;
    if (rgbe_open(&r, in, name) < 0) {
        snprintf(err, ERRLEN, "%s", r.err);
        return -1;
    }
    int rc = check_size(&r, name, err);
    if (rc == 0) {
        p->width = r.hdr.width;
        p->half = r.hdr.height / 2;
        p->exposure = r.hdr.exposure;
        /* the eye's store, checked before the first row is allocated */
        uint64_t bytes = (uint64_t)p->width * (uint64_t)p->half * 3u * sizeof(float);
        if (bytes > SIZE_MAX || (uint64_t)p->half > SIZE_MAX / sizeof(float *)) {
            snprintf(err, ERRLEN, "%s: size %d x %d: the eye's %d x %d float pixels do not "
                     "fit in memory", name, r.hdr.width, r.hdr.height, p->width, p->half);
            rc = -1;
        } else if (!(p->rows = calloc((size_t)p->half, sizeof *p->rows))) {
            snprintf(err, ERRLEN, "%s: out of memory for the eye's %d rows", name, p->half);
            rc = -1;
        }
    }
    if (rc == 0) rc = keep_provenance(p, &r.hdr, name, err);
    if (rc == 0) rc = read_rows(p, &r, name, eye, err);
    rgbe_close(&r);
    if (rc < 0) fish_pano_free(p);
    return rc;
}
