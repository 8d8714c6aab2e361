/*
 * tiffout.h — devtone's TIFF output, all or nothing.
 *
 * The TIFF is written through libtiff into a file that has no name (O_TMPFILE, in the
 * output's folder) and linked in under a temporary name, then renamed onto the output,
 * only when complete: a killed devtone (even by SIGKILL) leaves nothing behind. Where
 * the file system has no O_TMPFILE, a named temporary file (mkstemp) beside the output
 * instead: then only SIGKILL can leave it. Rows are written in file order; the TIFF
 * orientation tag says what the picture's resolution line said, as normtiff sets it.
 * Nothing time-dependent is written (no DateTime tag).
 *
 * Contract: tiffout_open, tiffout_row and tiffout_finish return 0, or −1 with a message
 * naming the file, the row and the reason in err. After tiffout_open succeeds, exactly
 * one of tiffout_finish (which names the output) and tiffout_abort (which removes every
 * trace) must follow; tiffout_finish cleans up after itself when it fails, and
 * tiffout_open when it does. Nothing prints; no state is shared between outputs.
 */
#ifndef RADPANO_TIFFOUT_H
#define RADPANO_TIFFOUT_H

#include "common/errlen.h"

#include <stdio.h>

#include <tiffio.h>

typedef struct {
    int w, h;
    int grey;                 /* one MINISBLACK sample, else RGB */
    int bits16;               /* 16-bit samples, else 8 */
    int lzw;                  /* LZW compression */
    int xmajor, scan_neg, pix_neg;  /* the resolution line, in rgbe.h's sense */
    const double *prims;      /* NULL, or display primaries + white for the TIFF tags */
    const char *description;  /* TIFFTAG_IMAGEDESCRIPTION */
} tiffout_layout;

typedef struct {
    TIFF *tif;
    const char *out;
    char tmp[4096];
    int fd;      /* the file libtiff writes (closed by TIFFClose) */
    int anon;    /* ≥ 0: the unnamed file's own descriptor (kept open for linkat) */
} tiffout;

int  tiffout_open(tiffout *t, const char *out, const tiffout_layout *l, char err[ERRLEN]);
int  tiffout_row(tiffout *t, void *row, int y, char err[ERRLEN]);
int  tiffout_finish(tiffout *t, char err[ERRLEN]);
void tiffout_abort(tiffout *t);

#endif
