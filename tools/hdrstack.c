/* hdrstack — stack Radiance pictures of equal width top to bottom (row tiles → picture).
 *
 *   hdrstack tile0.hdr tile1.hdr ... > picture.hdr
 *
 * The output's header is the first tile's (its provenance lines, EXPOSURE and all) plus
 * this command line; its resolution line is "-Y (sum of heights) +X W". Every input's
 * header is read and checked (same width, same EXPOSURE product, same FORMAT, usual
 * orientation) before anything is written; scanlines are then copied one at a time, so
 * memory is one scanline whatever the picture's size. Pixels are copied bit for bit.
 *
 * SOURCE_DATE_EPOCH (reproducible builds' convention: seconds since 1970, UTC), when set,
 * replaces the dates rtrace wrote (CAPDATE=, GMT=, the clock's) with that time in UTC, so
 * that two renders of the same scene give the same bytes (the workflow sets it).
 */
#include "cli.h"
#include "rgbe.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static void die(const char *msg)
{
    fprintf(stderr, "hdrstack: %s\n", msg);
    exit(1);
}

/* The header's CAPDATE= and GMT= lines with SOURCE_DATE_EPOCH's time (when it is set). */
static void fix_dates(rgbe_header *h)
{
    const char *env = getenv("SOURCE_DATE_EPOCH");
    if (!env) return;
    char *end;
    errno = 0;
    long long t = strtoll(env, &end, 10);
    if (!*env || *end || errno || t < 0 || t > 253402300799LL)  /* up to 9999-12-31 */
        die("SOURCE_DATE_EPOCH must be a number of seconds from 0 to 253402300799");
    time_t tt = (time_t)t;
    struct tm tm;
    char date[32];
    if (!gmtime_r(&tt, &tm) || !strftime(date, sizeof date, "%Y:%m:%d %H:%M:%S", &tm))
        die("SOURCE_DATE_EPOCH: no date for that time");
    rgbe_header out = *h;
    out.text = NULL;
    out.len = out.cap = 0;
    char line[64];
    for (const char *p = h->text ? h->text : ""; *p;) {
        const char *nl = strchr(p, '\n');
        size_t n = nl ? (size_t)(nl - p + 1) : strlen(p);
        int rc;
        if (!strncmp(p, "CAPDATE=", 8) || !strncmp(p, "GMT=", 4)) {
            snprintf(line, sizeof line, "%s %s", p[0] == 'C' ? "CAPDATE=" : "GMT=", date);
            rc = rgbe_header_add(&out, line);
        } else {
            char *copy = strndup(p, n);
            if (!copy) die("out of memory for the header");
            rc = rgbe_header_add(&out, copy);
            free(copy);
        }
        if (rc < 0) die("out of memory for the header");
        p += n;
    }
    rgbe_header_free(h);
    *h = out;
}

int main(int argc, char **argv)
{
    if (argc < 2 || argv[1][0] == '-') {
        fprintf(stderr, "usage: hdrstack tile0.hdr [tile1.hdr ...] > picture.hdr\n");
        return 2;
    }
    int n = argc - 1;
    rgbe_reader *r = calloc((size_t)n, sizeof *r);
    FILE **fp = calloc((size_t)n, sizeof *fp);
    if (!r || !fp) die("out of memory");
    long long total = 0;
    char msg[RGBE_ERRLEN + 256];
    for (int i = 0; i < n; i++) {
        fp[i] = fopen(argv[i + 1], "rb");
        if (!fp[i]) {
            snprintf(msg, sizeof msg, "cannot open tile %d '%s'", i, argv[i + 1]);
            die(msg);
        }
        if (rgbe_open(&r[i], fp[i], argv[i + 1]) < 0) die(r[i].err);
        if (rgbe_require_standard(&r[i]) < 0) die(r[i].err);
        if (i > 0) {
            const rgbe_header *a = &r[0].hdr, *b = &r[i].hdr;
            if (b->width != a->width) {
                snprintf(msg, sizeof msg, "%s: width %d differs from the first tile's %d",
                         argv[i + 1], b->width, a->width);
                die(msg);
            }
            if (b->xyze != a->xyze || fabs(b->exposure / a->exposure - 1) > 1e-9) {
                snprintf(msg, sizeof msg, "%s: FORMAT or EXPOSURE (%g) differs from the "
                         "first tile's (%g)", argv[i + 1], b->exposure, a->exposure);
                die(msg);
            }
        }
        total += r[i].hdr.height;
    }
    if (total > RGBE_MAX_DIM) {
        snprintf(msg, sizeof msg, "stacked height %lld exceeds %d", total, RGBE_MAX_DIM);
        die(msg);
    }
    int w = r[0].hdr.width;
    unsigned char *row = malloc((size_t)w * 4);
    if (!row) die("out of memory");
    fix_dates(&r[0].hdr);
    if (rgbe_header_add_args(&r[0].hdr, argc, argv) < 0) die("out of memory for the header");
    rgbe_writer wr;
    if (rgbe_writer_open(&wr, stdout, &r[0].hdr, w, (int)total) < 0) die(wr.err);
    for (int i = 0; i < n; i++) {
        for (int y = 0; y < r[i].hdr.height; y++) {
            if (rgbe_read_row_raw(&r[i], row) < 0) die(r[i].err);
            if (rgbe_write_row_raw(&wr, row) < 0) die(wr.err);
        }
        rgbe_close(&r[i]);
        fclose(fp[i]);
    }
    if (rgbe_writer_close(&wr) < 0) die(wr.err);
    free(row);
    free(r);
    free(fp);
    return 0;
}
