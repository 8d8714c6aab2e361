/*
 * tilestack.h — Radiance pictures of equal width stacked top to bottom (row tiles → one
 * picture), hdrstack's work.
 *
 * The output's header is the first tile's (its provenance lines, EXPOSURE and all, with
 * SOURCE_DATE_EPOCH's dates when epoch is given: srcdate.h) plus the command line; its
 * resolution line is "-Y (sum of heights) +X W". Every tile's header is read and checked
 * (same width, same EXPOSURE product, same FORMAT, usual orientation) before anything is
 * written; scanlines are then copied one at a time, bit for bit, so memory is one
 * scanline whatever the picture's size.
 *
 * The tiles are opened, in order, through the caller's functions (a file, stdin, or a
 * piece of memory): open returns NULL on failure; close is called once for every stream
 * open returned.
 *
 * Contract: tilestack_run returns 0, or −1 with a message in err naming the tile (its
 * number or path) and the bad value; nothing here prints or exits; everything it
 * allocated is freed and every stream it opened is closed on every path.
 */
#ifndef RADPANO_TILESTACK_H
#define RADPANO_TILESTACK_H

#include <stdio.h>

#include "pic/rgbe.h"


typedef struct {
    FILE *(*open)(const char *path, void *ctx);
    void  (*close)(FILE *fp, void *ctx);
    void  *ctx;
} tilestack_files;

int tilestack_run(int ntiles, char *const paths[], const tilestack_files *files, FILE *out,
                  const char *epoch, int argc, char *const argv[],
                  char err[ERRLEN]);

#endif
