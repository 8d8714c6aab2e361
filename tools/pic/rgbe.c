/* rgbe.c — Radiance picture reader and writer; the format is described in rgbe.h. */
#include "pic/rgbe.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

const double RGBE_STD_PRIMS[8] = {0.640, 0.330, 0.290, 0.600, 0.150, 0.060,
                                  1.0 / 3.0, 1.0 / 3.0};
const double RGBE_XYZ_PRIMS[8] = {1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0 / 3.0, 1.0 / 3.0};

#define MIN_RLE_WIDTH 8       /* readers: narrower lines are always flat */
#define MIN_RLE_WRITE 17      /* writers: narrower lines are written flat */
#define MAX_RLE_WIDTH 0x7fff
#define MINRUN 4

static void seterr(char *err, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, ERRLEN, fmt, ap);
    va_end(ap);
}

/* ---------------------------------------------------------------- pixels */

void rgbe_from_float(double r, double g, double b, unsigned char out[4])
{
    double m = r > g ? r : g;
    if (b > m) m = b;
    if (!(m > 1e-32)) {  /* also catches NaN */
        out[0] = out[1] = out[2] = out[3] = 0;
        return;
    }
    int e = 0;
    double f = isfinite(m) ? frexp(m, &e) : 0.0;
    if (!isfinite(m) || e + 128 > 255) {  /* beyond the largest representable value: clamp */
        out[0] = out[1] = out[2] = 255;
        out[3] = 255;
        return;
    }
    double s = f * 256.0 / m;
    out[0] = r > 0 ? (unsigned char)(r * s) : 0;
    out[1] = g > 0 ? (unsigned char)(g * s) : 0;
    out[2] = b > 0 ? (unsigned char)(b * s) : 0;
    out[3] = (unsigned char)(e + 128);
}

void rgbe_to_float(const unsigned char in[4], float out[3])
{
    if (in[3] == 0) {
        out[0] = out[1] = out[2] = 0.0f;
        return;
    }
    double f = ldexp(1.0, (int)in[3] - 136);
    out[0] = (float)((in[0] + 0.5) * f);
    out[1] = (float)((in[1] + 0.5) * f);
    out[2] = (float)((in[2] + 0.5) * f);
}

double rgbe_luminance(const float rgb[3], double exposure)
{
    return RGBE_WHITE_EFFICACY *
           (RGBE_LUM_R * rgb[0] + RGBE_LUM_G * rgb[1] + RGBE_LUM_B * rgb[2]) / exposure;
}

/* ---------------------------------------------------------------- header */

int rgbe_header_add(rgbe_header *h, const char *line)
{
    size_t n = strlen(line);
    if (n > RGBE_MAX_HEADER || h->len + n + 2 > RGBE_MAX_HEADER) return -1;
    if (h->len + n + 2 > h->cap) {
        size_t cap = h->cap ? h->cap : 256;
        while (cap < h->len + n + 2) cap *= 2;
        char *t = realloc(h->text, cap);
        if (!t) return -1;
        h->text = t;
        h->cap = cap;
    }
    memcpy(h->text + h->len, line, n);
    h->len += n;
    if (n == 0 || line[n - 1] != '\n') h->text[h->len++] = '\n';
    h->text[h->len] = '\0';
    return 0;
}

int rgbe_header_add_args(rgbe_header *h, int argc, char *const argv[])
{
    size_t n = 1;
    for (int i = 0; i < argc; i++) n += strlen(argv[i]) + 1;
    if (n > RGBE_MAX_HEADER) return -1;
    char *line = malloc(n);
    if (!line) return -1;
    size_t k = 0;
    for (int i = 0; i < argc; i++) {
        if (i) line[k++] = ' ';
        for (const char *p = argv[i]; *p; p++)  /* a newline would end the header line */
            line[k++] = (*p == '\n' || *p == '\r') ? ' ' : *p;
    }
    line[k] = '\0';
    int rc = rgbe_header_add(h, line);
    free(line);
    return rc;
}

void rgbe_header_free(rgbe_header *h)
{
    free(h->text);
    h->text = NULL;
    h->len = h->cap = 0;
}

/* Reads one header line into buf (NUL-terminated, newline stripped).
 * Returns its length, or −1 at end of file before a newline, −2 if too long. */
static long read_line(FILE *fp, char *buf, size_t size)
{
    size_t n = 0;
    int c;
    while ((c = getc(fp)) != EOF) {
        if (c == '\n') {
            buf[n] = '\0';
            return (long)n;
        }
        if (n + 1 >= size) return -2;
        buf[n++] = (char)c;
    }
    buf[n] = '\0';
    return -1;
}

static int starts(const char *s, const char *prefix)
{
    return strncmp(s, prefix, strlen(prefix)) == 0;
}

/* Parses "-Y H +X W" and the seven other axis orders. */
static int parse_resolution(const char *line, rgbe_header *h, char *err, const char *name)
{
    char s1, a1, s2, a2;
    long n1, n2;
    char extra;
    if (sscanf(line, " %c%c %ld %c%c %ld %c", &s1, &a1, &n1, &s2, &a2, &n2, &extra) != 6 ||
        (s1 != '-' && s1 != '+') || (s2 != '-' && s2 != '+') ||
        !((a1 == 'Y' && a2 == 'X') || (a1 == 'X' && a2 == 'Y'))) {
        seterr(err, "%s: bad resolution line '%.80s' (expected e.g. '-Y 512 +X 1024')", name,
               line);
        return -1;
    }
    if (n1 < 1 || n2 < 1 || n1 > RGBE_MAX_DIM || n2 > RGBE_MAX_DIM ||
        (long long)n1 * n2 > RGBE_MAX_PIXELS) {
        seterr(err, "%s: resolution line '%.80s': size %ld x %ld is out of range (1..%d each)",
               name, line, n1, n2, RGBE_MAX_DIM);
        return -1;
    }
    h->xmajor = (a1 == 'X');
    /* the usual "-Y H +X W" gives scan_neg 0 and pix_neg 0 */
    h->scan_neg = (a1 == 'Y') ? (s1 == '+') : (s1 == '-');
    h->pix_neg = (a2 == 'X') ? (s2 == '-') : (s2 == '+');
    h->height = (int)n1;
    h->width = (int)n2;
    return 0;
}

int rgbe_is_standard(const rgbe_header *h)
{
    return !h->xmajor && !h->scan_neg && !h->pix_neg;
}

int rgbe_require_standard(rgbe_reader *r)
{
    if (rgbe_is_standard(&r->hdr)) return 0;
    seterr(r->err,
           "%s: resolution line orientation is not '-Y H +X W' (rows top to bottom, "
           "columns left to right); rotate or flip it first (e.g. pflip/protate)",
           r->name);
    return -1;
}

/* One header line into line (size bytes): its length, or −1 with a message (read error,
 * end of file, too long, a NUL byte, the header over RGBE_MAX_HEADER in all). */
static long header_line(rgbe_reader *r, char *line, size_t size, int lineno, size_t *total)
{
    long n = read_line(r->fp, line, size);
    if (n == -1) {
        if (ferror(r->fp))
            seterr(r->err, "%s: header line %d: read error (%s)", r->name, lineno,
                   strerror(errno));
        else if (lineno == 1 && line[0] == '\0')
            seterr(r->err, "%s: empty file, not a Radiance picture", r->name);
        else
            seterr(r->err, "%s: header line %d: end of file inside the header", r->name,
                   lineno);
        return -1;
    }
    if (n == -2) {
        seterr(r->err, "%s: header line %d: longer than %zu bytes", r->name, lineno,
               size - 1);
        return -1;
    }
    if (memchr(line, '\0', (size_t)n)) {
        seterr(r->err, "%s: header line %d: contains a NUL byte (not a text header)",
               r->name, lineno);
        return -1;
    }
    *total += (size_t)n + 1;
    if (*total > RGBE_MAX_HEADER) {
        seterr(r->err, "%s: header longer than %d bytes", r->name, RGBE_MAX_HEADER);
        return -1;
    }
    return n;
}

/* FORMAT=: 0 with r->hdr.xyze set, or −1 with a message. */
static int format_line(rgbe_reader *r, const char *line, int lineno)
{
    const char *f = line + 7;
    while (*f == ' ' || *f == '\t') f++;
    size_t fl = strlen(f);
    while (fl && (f[fl - 1] == ' ' || f[fl - 1] == '\t')) fl--;
    if (fl == 15 && !strncmp(f, "32-bit_rle_rgbe", 15)) r->hdr.xyze = 0;
    else if (fl == 15 && !strncmp(f, "32-bit_rle_xyze", 15)) r->hdr.xyze = 1;
    else {
        seterr(r->err, "%s: header line %d: unsupported FORMAT '%.60s' (expected "
                       "32-bit_rle_rgbe or 32-bit_rle_xyze)", r->name, lineno, f);
        return -1;
    }
    return 0;
}

/* A positive finite number filling the rest of the line after its key (skip bytes);
 * exact: EXPOSURE= also refuses a range error. 0 with *v, or −1. */
static int positive_value(const char *line, size_t skip, int exact, double *v)
{
    char *end;
    errno = 0;
    double x = strtod(line + skip, &end);
    while (*end == ' ' || *end == '\t') end++;
    if (end == line + skip || *end || (exact && errno) || !(x > 0) || !isfinite(x)) return -1;
    *v = x;
    return 0;
}

/* A header line other than the first and FORMAT=: the fields we read (EXPOSURE,
 * PIXASPECT, PRIMARIES, VIEW), then kept in the header text. 0, or −1 with a message. */
static int field_line(rgbe_reader *r, const char *line, int lineno)
{
    double v;
    if (starts(line, "EXPOSURE=")) {
        if (positive_value(line, 9, 1, &v) < 0) {
            seterr(r->err, "%s: header line %d: bad exposure '%.60s'", r->name, lineno, line);
            return -1;
        }
        r->hdr.exposure *= v;
    } else if (starts(line, "PIXASPECT=")) {
        if (positive_value(line, 10, 0, &v) < 0) {
            seterr(r->err, "%s: header line %d: bad pixel aspect '%.60s'", r->name, lineno,
                   line);
            return -1;
        }
        r->hdr.pixaspect *= v;
    } else if (starts(line, "PRIMARIES=")) {
        double *p = r->hdr.primaries;
        char extra;
        if (sscanf(line + 10, "%lf %lf %lf %lf %lf %lf %lf %lf %c", &p[0], &p[1], &p[2],
                   &p[3], &p[4], &p[5], &p[6], &p[7], &extra) != 8) {
            seterr(r->err, "%s: header line %d: bad primaries '%.80s' (expected 8 "
                           "numbers)", r->name, lineno, line);
            return -1;
        }
        r->hdr.has_primaries = 1;
    } else if (starts(line, "VIEW=")) {
        r->hdr.has_view = 1;
    }
    if (rgbe_header_add(&r->hdr, line) < 0) {
        seterr(r->err, "%s: out of memory for the header", r->name);
        return -1;
    }
    return 0;
}

/* The header up to its empty line, then the resolution line. 0, or −1 with a message. */
static int read_header(rgbe_reader *r, char *line, size_t size)
{
    int lineno = 0, have_format = 0;
    size_t total = 0;
    for (;;) {
        long n = header_line(r, line, size, ++lineno, &total);
        if (n < 0) return -1;
        if (lineno == 1) {
            if (!starts(line, "#?")) {
                seterr(r->err, "%s: not a Radiance picture (first line '%.40s', expected "
                               "'#?RADIANCE')", r->name, line);
                return -1;
            }
            continue;
        }
        if (n == 0) break;  /* end of header */
        if (starts(line, "FORMAT=")) {
            if (format_line(r, line, lineno) < 0) return -1;
            have_format = 1;
        } else if (field_line(r, line, lineno) < 0) {
            return -1;
        }
    }
    if (!have_format) {
        seterr(r->err, "%s: header has no FORMAT= line (expected FORMAT=32-bit_rle_rgbe)",
               r->name);
        return -1;
    }
    if (read_line(r->fp, line, size) < 0) {
        seterr(r->err, "%s: missing resolution line after the header", r->name);
        return -1;
    }
    return parse_resolution(line, &r->hdr, r->err, r->name);
}

int rgbe_open(rgbe_reader *r, FILE *fp, const char *name)
{
    memset(r, 0, sizeof *r);
    r->fp = fp;
    r->name = name ? name : "<stdin>";
    r->hdr.exposure = 1.0;
    r->hdr.pixaspect = 1.0;
    size_t size = 65536;
    char *line = malloc(size);
    if (!line) {
        seterr(r->err, "%s: out of memory", r->name);
        return -1;
    }
    int rc = read_header(r, line, size);
    free(line);
    if (rc < 0) {
        rgbe_header_free(&r->hdr);
        return -1;
    }
    r->buf = malloc((size_t)r->hdr.width * 4);
    if (!r->buf) {
        seterr(r->err, "%s: out of memory for a scanline of %d pixels", r->name,
               r->hdr.width);
        rgbe_header_free(&r->hdr);
        return -1;
    }
    return 0;
}

void rgbe_close(rgbe_reader *r)
{
    free(r->buf);
    r->buf = NULL;
    rgbe_header_free(&r->hdr);
}

static int eof_error(rgbe_reader *r, const char *what)
{
    if (ferror(r->fp))
        seterr(r->err, "%s: scanline %d: read error (%s)", r->name, r->row, strerror(errno));
    else
        seterr(r->err, "%s: scanline %d: unexpected end of file %s (picture %d x %d)",
               r->name, r->row, what, r->hdr.width, r->hdr.height);
    return -1;
}

/* Flat pixels with old-style repeat pixels; `first` holds 4 bytes already read
 * (or NULL). */
static int read_flat(rgbe_reader *r, unsigned char *out, const unsigned char *first)
{
    int w = r->hdr.width, i = 0, shift = 0;
    while (i < w) {
        unsigned char p[4];
        if (first) {
            memcpy(p, first, 4);
            first = NULL;
        } else if (fread(p, 1, 4, r->fp) != 4) {
            return eof_error(r, "inside a flat scanline");
        }
        if (p[0] == 1 && p[1] == 1 && p[2] == 1) {
            if (i == 0) {
                seterr(r->err, "%s: scanline %d: old-style repeat pixel at column 0 has "
                               "nothing to repeat", r->name, r->row);
                return -1;
            }
            if (shift > 24) {
                seterr(r->err, "%s: scanline %d, column %d: too many consecutive repeat "
                               "pixels", r->name, r->row, i);
                return -1;
            }
            long long cnt = (long long)p[3] << shift;
            if (cnt > w - i) {
                seterr(r->err, "%s: scanline %d, column %d: old-style run of %lld overruns "
                               "the scanline (width %d)", r->name, r->row, i, cnt, w);
                return -1;
            }
            for (long long k = 0; k < cnt; k++, i++) memcpy(out + 4 * i, out + 4 * (i - 1), 4);
            shift += 8;
        } else {
            memcpy(out + 4 * i, p, 4);
            i++;
            shift = 0;
        }
    }
    return 0;
}

/* The scanline readers and writers take the stream's lock once per scanline and then use
 * the unlocked byte functions (a lock per byte costs more than the decoding). */
static int read_row_locked(rgbe_reader *r, unsigned char *out);

int rgbe_read_row_raw(rgbe_reader *r, unsigned char *out)
{
    flockfile(r->fp);
    int rc = read_row_locked(r, out);
    funlockfile(r->fp);
    return rc;
}

static int read_row_locked(rgbe_reader *r, unsigned char *out)
{
    int w = r->hdr.width;
    if (r->row >= r->hdr.height) {
        seterr(r->err, "%s: read past the last scanline (%d)", r->name, r->hdr.height);
        return -1;
    }
    if (w < MIN_RLE_WIDTH || w > MAX_RLE_WIDTH) {
        if (read_flat(r, out, NULL) < 0) return -1;
        r->row++;
        return 0;
    }
    unsigned char p[4];
    if (fread(p, 1, 4, r->fp) != 4) return eof_error(r, "at the start of a scanline");
    if (p[0] != 2 || p[1] != 2 || (p[2] & 0x80)) {
        if (read_flat(r, out, p) < 0) return -1;
        r->row++;
        return 0;
    }
    int len = (p[2] << 8) | p[3];
    if (len != w) {
        seterr(r->err, "%s: scanline %d: run-length marker gives length %d, picture width "
                       "is %d", r->name, r->row, len, w);
        return -1;
    }
    for (int c = 0; c < 4; c++) {
        int i = 0;
        while (i < w) {
            int n = getc_unlocked(r->fp);
            if (n == EOF) return eof_error(r, "inside a run-length scanline");
            if (n > 128) {
                n -= 128;
                if (n > w - i) {
                    seterr(r->err, "%s: scanline %d, component %d, column %d: run of %d "
                                   "overruns the scanline (width %d)",
                           r->name, r->row, c, i, n, w);
                    return -1;
                }
                int v = getc_unlocked(r->fp);
                if (v == EOF) return eof_error(r, "inside a run-length scanline");
                for (int k = 0; k < n; k++) out[4 * (i + k) + c] = (unsigned char)v;
                i += n;
            } else {
                if (n == 0 || n > w - i) {
                    seterr(r->err, "%s: scanline %d, component %d, column %d: literal count "
                                   "%d %s (width %d)", r->name, r->row, c, i, n,
                           n == 0 ? "is zero" : "overruns the scanline", w);
                    return -1;
                }
                for (int k = 0; k < n; k++) {
                    int v = getc_unlocked(r->fp);
                    if (v == EOF) return eof_error(r, "inside a run-length scanline");
                    out[4 * (i + k) + c] = (unsigned char)v;
                }
                i += n;
            }
        }
    }
    r->row++;
    return 0;
}

int rgbe_read_row(rgbe_reader *r, float *rgb)
{
    if (rgbe_read_row_raw(r, r->buf) < 0) return -1;
    for (int i = 0; i < r->hdr.width; i++) rgbe_to_float(r->buf + 4 * i, rgb + 3 * i);
    return 0;
}

/* ---------------------------------------------------------------- writer */

int rgbe_writer_open(rgbe_writer *w, FILE *fp, const rgbe_header *h, int width, int height)
{
    memset(w, 0, sizeof *w);
    w->fp = fp;
    if (width < 1 || height < 1 || width > RGBE_MAX_DIM || height > RGBE_MAX_DIM) {
        seterr(w->err, "output size %d x %d is out of range (1..%d each)", width, height,
               RGBE_MAX_DIM);
        return -1;
    }
    w->width = width;
    w->height = height;
    w->flat = (width < MIN_RLE_WRITE || width > MAX_RLE_WIDTH);
    w->buf = malloc((size_t)width * 4);
    if (!w->buf) {
        seterr(w->err, "out of memory for an output scanline of %d pixels", width);
        return -1;
    }
    if (fputs("#?RADIANCE\n", fp) == EOF ||
        (h && h->len && fwrite(h->text, 1, h->len, fp) != h->len) ||
        fprintf(fp, "FORMAT=%s\n\n-Y %d +X %d\n",
                h && h->xyze ? "32-bit_rle_xyze" : "32-bit_rle_rgbe", height, width) < 0) {
        seterr(w->err, "write error in the output header (%s)", strerror(errno));
        free(w->buf);     /* a failed open leaves nothing to close */
        w->buf = NULL;
        return -1;
    }
    return 0;
}

/* One component (stride 4) of a scanline as runs and literals. */
/* callers hold the stream's lock (rgbe_write_row_raw) */
static int put_component(FILE *fp, const unsigned char *s, int n)
{
    int i = 0;
    while (i < n) {
        /* find the next run of at least MINRUN equal bytes */
        int beg = i, cnt = 0;
        for (; beg < n; beg += cnt) {
            cnt = 1;
            while (cnt < 127 && beg + cnt < n && s[4 * (beg + cnt)] == s[4 * beg]) cnt++;
            if (cnt >= MINRUN) break;
        }
        if (beg >= n) cnt = 0;
        /* a gap of 2..3 equal bytes before the run goes out as a short run */
        if (beg - i > 1 && beg - i < MINRUN) {
            int same = 1;
            for (int k = i + 1; k < beg; k++)
                if (s[4 * k] != s[4 * i]) same = 0;
            if (same) {
                if (putc_unlocked(128 + beg - i, fp) == EOF || putc_unlocked(s[4 * i], fp) == EOF) return -1;
                i = beg;
            }
        }
        while (i < beg) {  /* literals */
            int m = beg - i > 128 ? 128 : beg - i;
            if (putc_unlocked(m, fp) == EOF) return -1;
            for (int k = 0; k < m; k++)
                if (putc_unlocked(s[4 * (i + k)], fp) == EOF) return -1;
            i += m;
        }
        if (cnt >= MINRUN) {
            if (putc_unlocked(128 + cnt, fp) == EOF || putc_unlocked(s[4 * beg], fp) == EOF) return -1;
            i = beg + cnt;
        }
    }
    return 0;
}

static int write_row_locked(rgbe_writer *w, const unsigned char *px);

int rgbe_write_row_raw(rgbe_writer *w, const unsigned char *px)
{
    flockfile(w->fp);
    int rc = write_row_locked(w, px);
    funlockfile(w->fp);
    return rc;
}

static int write_row_locked(rgbe_writer *w, const unsigned char *px)
{
    if (w->row >= w->height) {
        seterr(w->err, "write past the last scanline (%d)", w->height);
        return -1;
    }
    int rc = 0;
    if (w->flat) {
        rc = fwrite(px, 4, (size_t)w->width, w->fp) == (size_t)w->width ? 0 : -1;
    } else {
        if (putc_unlocked(2, w->fp) == EOF || putc_unlocked(2, w->fp) == EOF || putc_unlocked(w->width >> 8, w->fp) == EOF ||
            putc_unlocked(w->width & 255, w->fp) == EOF)
            rc = -1;
        for (int c = 0; c < 4 && rc == 0; c++) rc = put_component(w->fp, px + c, w->width);
    }
    if (rc < 0) {
        seterr(w->err, "scanline %d: write error (%s)", w->row, strerror(errno));
        return -1;
    }
    w->row++;
    return 0;
}

int rgbe_write_row(rgbe_writer *w, const float *rgb)
{
    for (int i = 0; i < w->width; i++)
        rgbe_from_float(rgb[3 * i], rgb[3 * i + 1], rgb[3 * i + 2], w->buf + 4 * i);
    return rgbe_write_row_raw(w, w->buf);
}

int rgbe_writer_close(rgbe_writer *w)
{
    int rc = 0;
    if (w->row != w->height) {
        seterr(w->err, "only %d of %d scanlines were written", w->row, w->height);
        rc = -1;
    } else if (fflush(w->fp) == EOF || ferror(w->fp)) {
        seterr(w->err, "write error on output (%s)", strerror(errno));
        rc = -1;
    }
    free(w->buf);
    w->buf = NULL;
    return rc;
}
