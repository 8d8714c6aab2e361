/*
 * picstore.h — a Radiance picture held in memory in its compact RGBE form.
 *
 * The histogram needs the whole picture before the first pixel can be mapped, so
 * devtone reads it once and keeps every scanline as its 4·W RGBE bytes (the smallest
 * exact representation), in 16 MiB blocks allocated as the rows arrive: a header's
 * claimed size costs nothing until its rows exist. Works on a pipe (no rewinding).
 *
 * Contract: picstore_open reads the header from an open stream (not closed here) and
 * takes the picture's primaries (PRIMARIES=, XYZ for XYZE, else Radiance's default);
 * picstore_read_row reads the next row, in order. Both return 0, or −1 with a message
 * naming the picture, the row and the value in err. picstore_close frees everything,
 * also after a failed open. No state is shared between pictures.
 */
#ifndef RADPANO_PICSTORE_H
#define RADPANO_PICSTORE_H

#include "common/errlen.h"
#include "pic/rgbe.h"

#include <stdio.h>

typedef struct {
    int w, h;               /* pixels per stored row, stored rows */
    unsigned char **blk;    /* RGBE rows in blocks of rpb rows (4·w bytes a row) */
    int rpb, nblk;
    double exposure;
    double prims[8];
    int xmajor, scan_neg, pix_neg;
    int xyze;               /* FORMAT=32-bit_rle_xyze: pixels are CIE XYZ */
    rgbe_reader r;          /* open until closed; r.name names the picture */
    FILE *fp;               /* not owned */
    int open;
} picture;

int  picstore_open(picture *p, FILE *fp, const char *name, char err[ERRLEN]);
int  picstore_read_row(picture *p, int y, char err[ERRLEN]);
void picstore_close(picture *p);

/* Row y of the stored picture (its block must have been read). */
static inline unsigned char *picstore_row(const picture *p, int y)
{
    return p->blk[y / p->rpb] + (size_t)(y % p->rpb) * (size_t)p->w * 4;
}

#endif
