/* picdump.c — rgbecat's four forms of a picture (picdump.h). */
#include "pic/picdump.h"

#include <stdlib.h>
#include <string.h>

static int fail(char *err, const char *msg)
{
    snprintf(err, ERRLEN, "%s", msg);
    return -1;
}

/* Every row of r into *all, grown as rows arrive (capped at the claimed height). */
static int read_all(rgbe_reader *r, unsigned char **all, char *err)
{
    int w = r->hdr.width, h = r->hdr.height;
    size_t rowbytes = (size_t)w * 4, cap = 0;
    for (int y = 0; y < h; y++) {
        if ((size_t)(y + 1) * rowbytes > cap) {
            size_t rows = cap / rowbytes * 2 + 16;
            if (rows > (size_t)h) rows = (size_t)h;
            unsigned char *grown = realloc(*all, rows * rowbytes);
            if (!grown) {
                snprintf(err, ERRLEN, "%s: out of memory at row %d of %d x %d pixels",
                         r->name, y, w, h);
                return -1;
            }
            *all = grown;
            cap = rows * rowbytes;
        }
        if (rgbe_read_row_raw(r, *all + (size_t)y * rowbytes) < 0) return fail(err, r->err);
    }
    return 0;
}

/* The picture of h rows onto out: RGBE bytes (4·w a row) when raw, else float RGB. */
static int write_rows(const void *rows, int raw, long w, long h, int flat, FILE *out,
                      const rgbe_header *hdr, char *err)
{
    rgbe_writer wr;
    if (rgbe_writer_open(&wr, out, hdr, (int)w, (int)h) < 0) {
        free(wr.buf);
        return fail(err, wr.err);
    }
    wr.flat = wr.flat || flat;
    for (long y = 0; y < h; y++) {
        int rc = raw ? rgbe_write_row_raw(&wr, (const unsigned char *)rows + (size_t)y * w * 4)
                     : rgbe_write_row(&wr, (const float *)rows + (size_t)y * w * 3);
        if (rc < 0) {
            free(wr.buf);
            return fail(err, wr.err);
        }
    }
    return rgbe_writer_close(&wr) < 0 ? fail(err, wr.err) : 0;
}

int picdump_copy(rgbe_reader *r, int flat, FILE *out, int argc, char *const argv[],
                 char err[ERRLEN])
{
    if (rgbe_require_standard(r) < 0) return fail(err, r->err);
    unsigned char *all = NULL;
    int rc = read_all(r, &all, err);
    if (rc == 0 && rgbe_header_add_args(&r->hdr, argc, argv) < 0) rc = fail(err, "out of memory");
    if (rc == 0) rc = write_rows(all, 1, r->hdr.width, r->hdr.height, flat, out, &r->hdr, err);
    free(all);
    return rc;
}

int picdump_text(rgbe_reader *r, FILE *out, char err[ERRLEN])
{
    int w = r->hdr.width, h = r->hdr.height;
    float *rgb = malloc((size_t)w * 3 * sizeof *rgb);  /* w <= RGBE_MAX_DIM */
    if (!rgb) return fail(err, "out of memory");
    for (int y = 0; y < h; y++) {
        if (rgbe_read_row(r, rgb) < 0) {
            free(rgb);
            return fail(err, r->err);
        }
        for (int x = 0; x < w; x++)
            fprintf(out, "%.9g %.9g %.9g\n", rgb[3 * x], rgb[3 * x + 1], rgb[3 * x + 2]);
    }
    free(rgb);
    return 0;
}

int picdump_info(rgbe_reader *r, FILE *out, char err[ERRLEN])
{
    const rgbe_header *h = &r->hdr;
    unsigned char *raw = malloc((size_t)h->width * 4);
    if (!raw) return fail(err, "out of memory");
    for (int y = 0; y < h->height; y++)
        if (rgbe_read_row_raw(r, raw) < 0) {
            free(raw);
            return fail(err, r->err);
        }
    free(raw);
    fprintf(out, "%d %d %.9g %d %d", h->width, h->height, h->exposure, h->xyze,
            h->has_primaries);
    for (int k = 0; k < 8 && h->has_primaries; k++) fprintf(out, " %.4f", h->primaries[k]);
    fprintf(out, " %d\n", rgbe_is_standard(h));
    return 0;
}

int picdump_from_floats(FILE *in, long w, long h, int flat, FILE *out, int argc,
                        char *const argv[], char err[ERRLEN])
{
    if (w < 1 || h < 1 || w > RGBE_MAX_DIM || h > RGBE_MAX_DIM) {  /* the product fits */
        snprintf(err, ERRLEN, "-r %ld %ld: sizes must be 1..%d", w, h, RGBE_MAX_DIM);
        return -1;
    }
    rgbe_header hdr;
    memset(&hdr, 0, sizeof hdr);
    if (rgbe_header_add_args(&hdr, argc, argv) < 0) return fail(err, "out of memory");
    size_t n = (size_t)w * (size_t)h * 3;
    float *all = malloc(n * sizeof *all);
    int rc = -1;
    if (!all) {
        fail(err, "out of memory for the whole picture");
    } else {
        size_t got = fread(all, sizeof *all, n, in);
        if (got != n)
            snprintf(err, ERRLEN, "-r %ld %ld: expected %zu floats on stdin, got %zu", w,
                     h, n, got);
        else
            rc = write_rows(all, 0, w, h, flat, out, &hdr, err);
    }
    free(all);
    rgbe_header_free(&hdr);
    return rc;
}
