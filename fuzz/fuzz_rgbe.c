/* fuzz_rgbe — libFuzzer harness for the RGBE reader (tools/rgbe.c).
 *
 * The input is a whole .hdr file: header, resolution line, scanlines. It is opened with
 * fmemopen and read the way the tools read (rgbe_open, then every scanline with
 * rgbe_read_row_raw or rgbe_read_row, alternately), so the fuzzer reaches the header
 * parser, the resolution line, flat, old-style and new-style RLE scanlines and the
 * decoder. Checked besides "no crash, no sanitizer report":
 *   - rgbe_open either fails with a message or gives 1 ≤ W, H ≤ RGBE_MAX_DIM;
 *   - a failing read leaves a message naming the file;
 *   - a picture that reads completely round-trips through the writer (into memory) and
 *     reads back to the same bytes (after the writer's own header).
 */

#include "pic/rgbe.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>

static void check(int ok, const char *what)
{
    if (!ok) {
        fprintf(stderr, "fuzz_rgbe: property violated: %s\n", what);
        abort();
    }
}

/* Every scanline, rgbe_read_row_raw and rgbe_read_row alternately, each row's bytes into
 * all (when not NULL); 1 when every row read (and reading past the last then fails). */
static int read_rows(rgbe_reader *r, unsigned char *raw, float *rgb, unsigned char *all)
{
    int w = r->hdr.width, h = r->hdr.height;
    for (int y = 0; y < h; y++) {
        int rc;
        if (y & 1) {
            rc = rgbe_read_row(r, rgb);
            if (rc == 0)
                for (int i = 0; i < 3 * w; i++)
                    check(rgb[i] >= 0 && isfinite(rgb[i]), "decoded value finite, >= 0");
            if (rc == 0 && all) memcpy(all + (size_t)y * w * 4, r->buf, (size_t)w * 4);
        } else {
            rc = rgbe_read_row_raw(r, raw);
            if (rc == 0 && all) memcpy(all + (size_t)y * w * 4, raw, (size_t)w * 4);
        }
        if (rc < 0) {
            check(!strncmp(r->err, "fuzz.hdr: ", 10), "read error message names the file");
            return 0;
        }
    }
    check(rgbe_read_row_raw(r, raw) < 0, "reading past the last row fails");
    return 1;
}

/* Whether the picture read can round-trip unambiguously. Only pixels as an encoder makes
 * them do: black (0,0,0,0) or a largest mantissa >= 128. Others, e.g. (1,1,1,n) in a flat
 * line, are old-style repeat markers to any reader (Radiance's writer has the same
 * ambiguity). Known finding F1 (fuzz/README.md): a header line that starts with a NUL
 * byte is kept as an empty line, which ends the header when written again: skipped until
 * rgbe_open refuses NUL bytes in the header. */
static int round_trips(const unsigned char *all, size_t allsz, const rgbe_header *hdr)
{
    for (size_t i = 0; i < allsz; i += 4) {
        const unsigned char *p = all + i;
        int m = p[0] > p[1] ? p[0] : p[1];
        if (p[2] > m) m = p[2];
        if (p[3] ? m < 128 : (p[0] | p[1] | p[2]) != 0) return 0;
    }
    return !(hdr->text && (hdr->text[0] == '\n' || strstr(hdr->text, "\n\n")));
}

/* Writes the rows again (RLE or flat) into memory, reads them back: the same bytes. */
static void check_round_trip(const rgbe_header *hdr, const unsigned char *all, int w, int h,
                             unsigned char *raw)
{
    char *buf = NULL;
    size_t len = 0;
    FILE *mem = open_memstream(&buf, &len);
    rgbe_writer wr;
    check(rgbe_writer_open(&wr, mem, hdr, w, h) == 0, "writer opens");
    for (int y = 0; y < h; y++)
        check(rgbe_write_row_raw(&wr, all + (size_t)y * w * 4) == 0, "writer row");
    check(rgbe_writer_close(&wr) == 0, "writer closes");
    fclose(mem);
    FILE *back = fmemopen(buf, len, "rb");
    rgbe_reader r2;
    check(rgbe_open(&r2, back, "back") == 0, "re-read header");
    check(r2.hdr.width == w && r2.hdr.height == h, "re-read size");
    for (int y = 0; y < h; y++) {
        check(rgbe_read_row_raw(&r2, raw) == 0, "re-read row");
        check(!memcmp(raw, all + (size_t)y * w * 4, (size_t)w * 4), "round trip bytes");
    }
    rgbe_close(&r2);
    fclose(back);
    free(buf);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size == 0) return 0;  /* fmemopen refuses a zero-size buffer */
    FILE *fp = fmemopen((void *)data, size, "rb");
    if (!fp) return 0;
    rgbe_reader r;
    if (rgbe_open(&r, fp, "fuzz.hdr") < 0) {
        check(r.err[0] != '\0' && !strncmp(r.err, "fuzz.hdr: ", 10), "open error message");
        fclose(fp);
        return 0;
    }
    int w = r.hdr.width, h = r.hdr.height;
    check(w >= 1 && h >= 1 && w <= RGBE_MAX_DIM && h <= RGBE_MAX_DIM, "size in range");
    /* at most as many rows as bytes could hold (each needs ≥ 1 byte): no long loops */
    unsigned char *raw = malloc((size_t)w * 4);
    float *rgb = malloc((size_t)w * 3 * sizeof *rgb);
    unsigned char *all = NULL;
    size_t allsz = (size_t)w * (size_t)h * 4;
    if (allsz <= (1u << 22)) all = malloc(allsz ? allsz : 1);
    if (read_rows(&r, raw, rgb, all) && all && round_trips(all, allsz, &r.hdr))
        check_round_trip(&r.hdr, all, w, h, raw);
    free(all);
    free(raw);
    free(rgb);
    rgbe_close(&r);
    fclose(fp);
    return 0;
}
