/* tilestack.c — row tiles stacked into one picture (tilestack.h). */
#include "pic/tilestack.h"

#include "pic/srcdate.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    int n, opened;            /* tiles; streams opened so far */
    rgbe_reader *r;
    FILE **fp;
    const tilestack_files *files;
    unsigned char *row;
    rgbe_writer wr;
} stack;

static void stack_free(stack *s)
{
    for (int i = 0; i < s->opened; i++) {
        if (s->r) rgbe_close(&s->r[i]);
        if (s->fp[i]) s->files->close(s->fp[i], s->files->ctx);
    }
    free(s->r);
    free(s->fp);
    free(s->row);
    free(s->wr.buf);  /* NULL after rgbe_writer_close */
}

/* Opens tile i and checks its header against the first tile's. */
static int stack_open(stack *s, int i, const char *path, char *err)
{
    s->fp[i] = s->files->open(path, s->files->ctx);
    s->opened = i + 1;
    if (!s->fp[i]) {
        snprintf(err, ERRLEN, "cannot open tile %d '%s'", i, path);
        return -1;
    }
    if (rgbe_open(&s->r[i], s->fp[i], path) < 0 || rgbe_require_standard(&s->r[i]) < 0) {
        snprintf(err, ERRLEN, "%s", s->r[i].err);
        return -1;
    }
    if (i == 0) return 0;
    const rgbe_header *a = &s->r[0].hdr, *b = &s->r[i].hdr;
    if (b->width != a->width) {
        snprintf(err, ERRLEN, "%s: width %d differs from the first tile's %d", path,
                 b->width, a->width);
        return -1;
    }
    if (b->xyze != a->xyze || fabs(b->exposure / a->exposure - 1) > 1e-9) {
        snprintf(err, ERRLEN, "%s: FORMAT or EXPOSURE (%g) differs from the first "
                 "tile's (%g)", path, b->exposure, a->exposure);
        return -1;
    }
    return 0;
}

/* The header (first tile's, dates fixed, command line added) and every tile's rows. */
static int stack_copy(stack *s, int total, FILE *out, const char *epoch, int argc,
                      char *const argv[], char *err)
{
    rgbe_header *h = &s->r[0].hdr;
    if (srcdate_apply(h, epoch, err) < 0) return -1;
    if (rgbe_header_add_args(h, argc, argv) < 0) {
        snprintf(err, ERRLEN, "out of memory for the header");
        return -1;
    }
    if (rgbe_writer_open(&s->wr, out, h, h->width, total) < 0) {
        snprintf(err, ERRLEN, "%s", s->wr.err);
        return -1;
    }
    for (int i = 0; i < s->n; i++) {
        for (int y = 0; y < s->r[i].hdr.height; y++) {
            if (rgbe_read_row_raw(&s->r[i], s->row) < 0) {
                snprintf(err, ERRLEN, "%s", s->r[i].err);
                return -1;
            }
            if (rgbe_write_row_raw(&s->wr, s->row) < 0) {
                snprintf(err, ERRLEN, "%s", s->wr.err);
                return -1;
            }
        }
    }
    if (rgbe_writer_close(&s->wr) < 0) {
        snprintf(err, ERRLEN, "%s", s->wr.err);
        return -1;
    }
    return 0;
}

static int stack_all(stack *s, char *const paths[], FILE *out, const char *epoch, int argc,
                     char *const argv[], char *err)
{
    s->r = calloc((size_t)s->n, sizeof *s->r);
    s->fp = calloc((size_t)s->n, sizeof *s->fp);
    if (!s->r || !s->fp) {
        snprintf(err, ERRLEN, "out of memory for %d tiles", s->n);
        return -1;
    }
    long long total = 0;
    for (int i = 0; i < s->n; i++) {
        if (stack_open(s, i, paths[i], err) < 0) return -1;
        total += s->r[i].hdr.height;
    }
    if (total > RGBE_MAX_DIM) {
        snprintf(err, ERRLEN, "stacked height %lld exceeds %d", total, RGBE_MAX_DIM);
        return -1;
    }
    s->row = malloc((size_t)s->r[0].hdr.width * 4);  /* width <= RGBE_MAX_DIM */
    if (!s->row) {
        snprintf(err, ERRLEN, "out of memory for a scanline of %d pixels",
                 s->r[0].hdr.width);
        return -1;
    }
    return stack_copy(s, (int)total, out, epoch, argc, argv, err);
}

int tilestack_run(int ntiles, char *const paths[], const tilestack_files *files, FILE *out,
                  const char *epoch, int argc, char *const argv[],
                  char err[ERRLEN])
{
    if (ntiles < 1) {
        snprintf(err, ERRLEN, "no tiles to stack");
        return -1;
    }
    stack s;
    memset(&s, 0, sizeof s);
    s.n = ntiles;
    s.files = files;
    int rc = stack_all(&s, paths, out, epoch, argc, argv, err);
    stack_free(&s);
    return rc;
}
