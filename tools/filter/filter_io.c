/*
 * filter_io.c — gaussfilt's input read once or twice, its fast row decoder, and its
 * output picture (filter_io.h).
 */
#include "filter/filter_io.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

void *gf_alloc(size_t n, const char *what, char err[ERRLEN])
{
    void *p = malloc(n ? n : 1);
    if (!p) snprintf(err, ERRLEN, "out of memory for %s (%zu bytes)", what, n);
    return p;
}

/* ------------------------------------------------------------------ decoding */

void gf_decoder_init(gf_decoder *d)
{
    d->scale[0] = 0;
    for (int e = 1; e < 256; e++) d->scale[e] = (float)ldexp(1.0, e - 136);
}

void gf_decode_row(const gf_decoder *d, const unsigned char *raw, float *rgb, int w)
{
    for (int x = 0; x < w; x++) {
        const unsigned char *p = raw + 4 * x;
        if (p[3] == 0) {
            rgb[3 * x] = rgb[3 * x + 1] = rgb[3 * x + 2] = 0;
        } else {
            /* (m + 0.5) has 9 significant bits: the product is exact in float, as the
             * double product rounded to float in rgbe_to_float */
            float f = d->scale[p[3]];
            rgb[3 * x] = ((float)p[0] + 0.5f) * f;
            rgb[3 * x + 1] = ((float)p[1] + 0.5f) * f;
            rgb[3 * x + 2] = ((float)p[2] + 0.5f) * f;
        }
    }
}

/* ------------------------------------------------------------------ source */

int gf_source_open(gf_source *s, FILE *fp, const char *name, char err[ERRLEN])
{
    memset(s, 0, sizeof *s);
    s->fp = fp;
    s->name = name;
    if (rgbe_open(&s->rd, fp, name) < 0) {
        snprintf(err, ERRLEN, "%s", s->rd.err);
        return -1;
    }
    if (rgbe_require_standard(&s->rd) < 0) {
        snprintf(err, ERRLEN, "%s", s->rd.err);
        rgbe_close(&s->rd);
        return -1;
    }
    s->data_start = ftello(fp);  /* −1 on a pipe */
    return 0;
}

int gf_source_read_raw(gf_source *s, unsigned char *raw, char err[ERRLEN])
{
    rgbe_reader *r = s->from_spool ? &s->sprd : &s->rd;
    if (rgbe_read_row_raw(r, raw) == 0) return 0;
    if (s->from_spool) {  /* the spool's own messages name "<spool>" */
        const char *m = s->sprd.err;
        if (!strncmp(m, "<spool>: ", 9)) m += 9;
        snprintf(err, ERRLEN, "%.120s: second pass over the spooled rows: %.340s", s->name,
                 m);
    } else {
        snprintf(err, ERRLEN, "%s", s->rd.err);
    }
    return -1;
}

int gf_source_spool_begin(gf_source *s, char err[ERRLEN])
{
    if (s->data_start >= 0) return 0;
    s->spool = tmpfile();
    if (!s->spool) {
        snprintf(err, ERRLEN, "%s: cannot create a temporary file to spool the input for "
                 "the second pass (%s); give a file or use -1", s->name, strerror(errno));
        return -1;
    }
    if (rgbe_writer_open(&s->spw, s->spool, NULL, s->rd.hdr.width, s->rd.hdr.height) < 0) {
        snprintf(err, ERRLEN, "%s", s->spw.err);
        return -1;
    }
    return 0;
}

int gf_source_spool_row(gf_source *s, int y, const unsigned char *raw, char err[ERRLEN])
{
    if (!s->spool || rgbe_write_row_raw(&s->spw, raw) == 0) return 0;
    snprintf(err, ERRLEN, "spooling row %d to a temporary file: %.400s", y, s->spw.err);
    return -1;
}

int gf_source_rewind(gf_source *s, char err[ERRLEN])
{
    if (s->spool) {
        if (rgbe_writer_close(&s->spw) < 0) {
            snprintf(err, ERRLEN, "%s", s->spw.err);
            return -1;
        }
        rewind(s->spool);
        if (rgbe_open(&s->sprd, s->spool, "<spool>") < 0) {
            snprintf(err, ERRLEN, "%s", s->sprd.err);
            return -1;
        }
        s->from_spool = 1;
        return 0;
    }
    if (fseeko(s->fp, s->data_start, SEEK_SET) != 0) {
        snprintf(err, ERRLEN, "%s: cannot rewind for the second pass (%s)", s->name,
                 strerror(errno));
        return -1;
    }
    s->rd.row = 0;
    return 0;
}

void gf_source_close(gf_source *s)
{
    if (s->from_spool) rgbe_close(&s->sprd);
    s->from_spool = 0;
    free(s->spw.buf);  /* the spool's writer, when its pass ended early */
    s->spw.buf = NULL;
    if (s->spool) fclose(s->spool);
    s->spool = NULL;
    rgbe_close(&s->rd);
}

/* ------------------------------------------------------------------ sink */

int gf_sink_open(gf_sink *k, rgbe_header *h, FILE *out, int argc, char *const argv[],
                 double aspect, int put_exposure, double exposure, int width, int height,
                 char err[ERRLEN])
{
    char line[128];
    memset(k, 0, sizeof *k);
    int rc = rgbe_header_add_args(h, argc, argv);
    if (rc == 0 && (aspect < 0.995 || aspect > 1.005)) {
        snprintf(line, sizeof line, "PIXASPECT=%f", aspect);
        rc = rgbe_header_add(h, line);
    }
    if (rc == 0 && put_exposure) {
        snprintf(line, sizeof line, "EXPOSURE=%.4e", exposure);
        rc = rgbe_header_add(h, line);
    }
    if (rc < 0) {
        snprintf(err, ERRLEN, "out of memory for the header");
        return -1;
    }
    if (rgbe_writer_open(&k->w, out, h, width, height) < 0) {
        snprintf(err, ERRLEN, "%s", k->w.err);
        gf_sink_free(k);
        return -1;
    }
    k->raw = gf_alloc((size_t)width * 4, "an output row", err);
    if (!k->raw) {
        gf_sink_free(k);
        return -1;
    }
    return 0;
}

int gf_sink_close(gf_sink *k, char err[ERRLEN])
{
    if (rgbe_writer_close(&k->w) == 0) return 0;
    snprintf(err, ERRLEN, "%s", k->w.err);
    return -1;
}

void gf_sink_free(gf_sink *k)
{
    free(k->w.buf);  /* NULL after rgbe_writer_close */
    k->w.buf = NULL;
    free(k->raw);
    k->raw = NULL;
}
