/*
 * rgbe.h — reading and writing Radiance pictures (.hdr, RGBE / XYZE).
 *
 * The format (docs/DESIGN.md §A):
 *
 *   #?RADIANCE                      first line: magic ("#?" + program name)
 *   any header lines                one per line, '\n'-terminated; kept verbatim
 *   EXPOSURE=1.2340e+00             several multiply; stored value = true value × product
 *   PRIMARIES=xr yr xg yg xb yb xw yw
 *   PIXASPECT=1                     several multiply
 *   FORMAT=32-bit_rle_rgbe          or 32-bit_rle_xyze; required here
 *   <empty line>                    end of header
 *   -Y H +X W                       resolution line (other axis orders are parsed too)
 *   scanlines                       H of them, W pixels each, 4 bytes a pixel
 *
 * A pixel is (R, G, B, E): E = 0 is black, else channel = (m + 0.5) · 2^(E − 136).
 * A scanline is stored flat (4·W bytes), as "new-style" run-length encoding
 * (bytes 2, 2, W>>8, W&255, then each component's W bytes in runs: count n ≤ 128
 * is followed by n literal bytes, n > 128 by one byte repeated n − 128 times), or
 * flat with "old-style" repeats (pixel 1,1,1,n repeats the previous pixel n << s
 * times, s growing by 8 with each consecutive repeat pixel).
 *
 * Errors: every function returns 0 on success and −1 on failure, with a message
 * naming the file, the place and the bad value in the struct's `err`. Nothing
 * here exits or prints. No state is shared between readers or writers.
 */
#ifndef RADPANO_RGBE_H
#define RADPANO_RGBE_H

#include "common/errlen.h"

#include <stddef.h>
#include <stdio.h>

/* Sizes beyond these are refused before any allocation. */
#define RGBE_MAX_DIM    (1 << 20)          /* pixels along one axis */
#define RGBE_MAX_PIXELS (1LL << 34)        /* W × H */
#define RGBE_MAX_HEADER (1 << 20)          /* bytes of header text */

/* Radiance's default primaries (a picture without PRIMARIES=, and the usual display),
 * and an XYZE picture's; xr yr xg yg xb yb xw yw. */
extern const double RGBE_STD_PRIMS[8];
extern const double RGBE_XYZ_PRIMS[8];

/* Luminance weights for Radiance's default primaries, and its efficacy. */
#define RGBE_WHITE_EFFICACY 179.0
#define RGBE_LUM_R 0.265105820
#define RGBE_LUM_G 0.670105820
#define RGBE_LUM_B 0.064788360

typedef struct {
    char  *text;          /* kept header lines (no magic, no FORMAT), '\n'-terminated */
    size_t len, cap;
    double exposure;      /* product of EXPOSURE= values (1 when none) */
    double pixaspect;     /* product of PIXASPECT= values (1 when none) */
    int    has_primaries;
    double primaries[8];  /* xr yr xg yg xb yb xw yw */
    int    xyze;          /* FORMAT is 32-bit_rle_xyze */
    int    has_view;      /* a VIEW= line is present */
    /* resolution line */
    int    width, height; /* pixels per scanline, number of scanlines (after axis order) */
    int    xmajor;        /* 1: scanlines run along Y (e.g. "+X W -Y H") */
    int    scan_neg;      /* scanlines are read in decreasing order of their axis */
    int    pix_neg;       /* pixels within a scanline run in decreasing order */
} rgbe_header;

typedef struct {
    FILE         *fp;
    const char   *name;   /* for messages; not owned */
    rgbe_header   hdr;
    unsigned char *buf;   /* 4·width bytes */
    int           row;    /* next scanline to read, 0-based, in file order */
    char          err[ERRLEN];
} rgbe_reader;

typedef struct {
    FILE          *fp;
    int            width, height;
    int            row;
    int            flat;  /* write flat scanlines */
    unsigned char *buf;   /* 4·width bytes */
    char           err[ERRLEN];
} rgbe_writer;

/* Reading. rgbe_open reads the header and resolution line and allocates one row. */
int  rgbe_open(rgbe_reader *r, FILE *fp, const char *name);
/* The resolution line is the usual "-Y H +X W" (rows top to bottom). */
int  rgbe_is_standard(const rgbe_header *h);
/* Fails (with a message) unless the resolution line is the usual one. */
int  rgbe_require_standard(rgbe_reader *r);
int  rgbe_read_row_raw(rgbe_reader *r, unsigned char *rgbe);  /* 4·W bytes */
int  rgbe_read_row(rgbe_reader *r, float *rgb);                /* 3·W floats */
void rgbe_close(rgbe_reader *r);  /* frees; does not fclose */

/* Header text helpers. */
int  rgbe_header_add(rgbe_header *h, const char *line);       /* appends line + '\n' */
int  rgbe_header_add_args(rgbe_header *h, int argc, char *const argv[]);
void rgbe_header_free(rgbe_header *h);

/* Writing. The header written is: magic, h->text, FORMAT, empty line, "-Y H +X W". */
/* A failed open frees what it allocated (rgbe_writer_close on it is harmless). */
int  rgbe_writer_open(rgbe_writer *w, FILE *fp, const rgbe_header *h, int width, int height);
int  rgbe_write_row_raw(rgbe_writer *w, const unsigned char *rgbe);
int  rgbe_write_row(rgbe_writer *w, const float *rgb);
int  rgbe_writer_close(rgbe_writer *w);  /* checks all rows were written, flushes */

/* Pixel conversions (exact Radiance arithmetic). */
void rgbe_from_float(double r, double g, double b, unsigned char out[4]);
void rgbe_to_float(const unsigned char in[4], float out[3]);

/* Luminance in cd/m² of a decoded pixel in a picture with this EXPOSURE product. */
double rgbe_luminance(const float rgb[3], double exposure);

#endif
