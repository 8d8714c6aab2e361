/*
 * filter_io.h — the streams of gaussfilt's two modes: the input picture, read once or
 * twice (a second time from the start of a regular file, or from a spooled copy of a
 * pipe's rows in a temporary file, never memory), its rows decoded fast, and the output
 * picture with pfilt's header lines.
 *
 * Contract: functions returning int give 0, or −1 with a message in err naming the file
 * (the source's name), the row and the value; nothing here prints or exits. What a
 * failed call allocated is freed; gf_source_close and gf_sink_free free the rest (both
 * are safe on a zeroed struct and after a failure).
 */
#ifndef RADPANO_FILTER_IO_H
#define RADPANO_FILTER_IO_H

#include <stddef.h>
#include <stdio.h>
#include <sys/types.h>

#include "filter/filter.h"

/* malloc(n) (1 byte for 0), or NULL with "out of memory for <what> (n bytes)" in err. */
void *gf_alloc(size_t n, const char *what, char err[ERRLEN]);

/* Decoding table: channel = (m + 0.5) · 2^(E − 136), as rgbe_to_float. */
typedef struct {
    float scale[256];
} gf_decoder;

void gf_decoder_init(gf_decoder *d);
void gf_decode_row(const gf_decoder *d, const unsigned char *raw, float *rgb, int w);

typedef struct {
    FILE        *fp;
    const char  *name;
    rgbe_reader  rd;
    off_t        data_start;  /* −1: not seekable */
    FILE        *spool;       /* copy of the rows for a second pass over a pipe */
    rgbe_writer  spw;
    rgbe_reader  sprd;
    int          from_spool;
} gf_source;

/* Reads the header (usual orientation required) and notes where the rows start. */
int  gf_source_open(gf_source *s, FILE *fp, const char *name, char err[ERRLEN]);
/* The next row's RGBE bytes (4·width). */
int  gf_source_read_raw(gf_source *s, unsigned char *raw, char err[ERRLEN]);
/* For a two-pass read: gf_source_spool_begin before the first row (a temporary file when
 * the input cannot be rewound), gf_source_spool_row after each row of the first pass,
 * gf_source_rewind after its last: the next read is row 0 again. */
int  gf_source_spool_begin(gf_source *s, char err[ERRLEN]);
int  gf_source_spool_row(gf_source *s, int y, const unsigned char *raw, char err[ERRLEN]);
int  gf_source_rewind(gf_source *s, char err[ERRLEN]);
void gf_source_close(gf_source *s);  /* leaves s->fp open */

typedef struct {
    rgbe_writer    w;
    unsigned char *raw;       /* one output row of RGBE bytes */
} gf_sink;

/* Adds argv, PIXASPECT= (outside [0.995, 1.005]) and EXPOSURE= (when put_exposure) to the
 * input's header h, writes it to out, and allocates one output row. */
int  gf_sink_open(gf_sink *k, rgbe_header *h, FILE *out, int argc, char *const argv[],
                  double aspect, int put_exposure, double exposure, int width, int height,
                  char err[ERRLEN]);
int  gf_sink_close(gf_sink *k, char err[ERRLEN]);  /* all rows written, flushed */
void gf_sink_free(gf_sink *k);

/* The two modes, on an open source (filter_exact.c, filter_compat.c; filter_run.c picks). */
int gf_run_exact(const gf_options *o, gf_source *s, FILE *out, int argc, char *const argv[],
                 char err[ERRLEN]);
int gf_run_compat(const gf_options *o, gf_source *s, FILE *out, int argc,
                  char *const argv[], char err[ERRLEN]);

#endif
