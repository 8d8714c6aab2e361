/* picstore.c — a picture's rows kept as RGBE bytes in blocks (picstore.h). */
#include "pic/picstore.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define PIXBLOCK ((size_t)16 << 20)  /* bytes of stored rows per allocation */

int picstore_open(picture *p, FILE *fp, const char *name, char err[ERRLEN])
{
    memset(p, 0, sizeof *p);
    p->fp = fp;
    if (rgbe_open(&p->r, fp, name) < 0) {
        snprintf(err, ERRLEN, "%s", p->r.err);
        return -1;
    }
    p->open = 1;
    const rgbe_header *h = &p->r.hdr;
    p->w = h->width;
    p->h = h->height;
    p->exposure = h->exposure;
    p->xmajor = h->xmajor;
    p->scan_neg = h->scan_neg;
    p->pix_neg = h->pix_neg;
    p->xyze = h->xyze;
    if (h->xyze) memcpy(p->prims, RGBE_XYZ_PRIMS, sizeof p->prims);
    else if (h->has_primaries) memcpy(p->prims, h->primaries, sizeof p->prims);
    else memcpy(p->prims, RGBE_STD_PRIMS, sizeof p->prims);
    size_t n = (size_t)p->w * (size_t)p->h;
    if (p->w <= 0 || p->h <= 0 || n > SIZE_MAX / 4 || n > (size_t)RGBE_MAX_PIXELS) {
        snprintf(err, ERRLEN, "%.200s: picture size %d x %d is not usable", name,
                 p->w, p->h);
        return -1;
    }
    size_t rowbytes = (size_t)p->w * 4;
    p->rpb = rowbytes >= PIXBLOCK ? 1 : (int)(PIXBLOCK / rowbytes);
    p->nblk = (p->h + p->rpb - 1) / p->rpb;
    p->blk = calloc((size_t)p->nblk, sizeof *p->blk);  /* ≤ 8 bytes per row */
    if (!p->blk) {
        snprintf(err, ERRLEN, "%.200s: out of memory for the row table of %d rows",
                 name, p->h);
        return -1;
    }
    return 0;
}

int picstore_read_row(picture *p, int y, char err[ERRLEN])
{
    int b = y / p->rpb;
    if (!p->blk[b]) {
        int rows = p->h - b * p->rpb < p->rpb ? p->h - b * p->rpb : p->rpb;
        p->blk[b] = malloc((size_t)rows * (size_t)p->w * 4);
        if (!p->blk[b]) {
            snprintf(err, ERRLEN, "%s: out of memory at row %d of %d x %d pixels",
                     p->r.name, y, p->w, p->h);
            return -1;
        }
    }
    if (rgbe_read_row_raw(&p->r, picstore_row(p, y)) < 0) {
        snprintf(err, ERRLEN, "%s", p->r.err);
        return -1;
    }
    return 0;
}

void picstore_close(picture *p)
{
    if (p->open) rgbe_close(&p->r);
    p->open = 0;
    for (int b = 0; p->blk && b < p->nblk; b++) free(p->blk[b]);
    free(p->blk);
    p->blk = NULL;
}
