/*
 * eqray_write.c — eqrays' output (eqray.h): the rays of a range of rows onto a stream,
 * "xorg yorg zorg xdir ydir zdir" as text (%.9g, tab-separated, one ray a line, as rcalc
 * prints) or as native floats / doubles (rtrace -ff / -fd input). One row of rays in
 * memory; a write error names the row.
 */
#include "rays/eqray.h"
#include "common/pixlist.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

static int write_row(FILE *out, int format, const eqray *rays, long n, void *buf)
{
    if (format == EQRAY_ASCII) {
        for (long i = 0; i < n; i++) {
            const eqray *r = &rays[i];
            if (fprintf(out, "%.9g\t%.9g\t%.9g\t%.9g\t%.9g\t%.9g\n", r->org[0], r->org[1],
                        r->org[2], r->dir[0], r->dir[1], r->dir[2]) < 0)
                return -1;
        }
        return 0;
    }
    if (format == EQRAY_FLOAT) {
        float *f = buf;
        for (long i = 0; i < n; i++)
            for (int k = 0; k < 3; k++) {
                f[6 * i + k] = (float)rays[i].org[k];
                f[6 * i + 3 + k] = (float)rays[i].dir[k];
            }
        return fwrite(f, sizeof *f * 6, (size_t)n, out) == (size_t)n ? 0 : -1;
    }
    double *d = buf;
    for (long i = 0; i < n; i++)
        for (int k = 0; k < 3; k++) {
            d[6 * i + k] = rays[i].org[k];
            d[6 * i + 3 + k] = rays[i].dir[k];
        }
    return fwrite(d, sizeof *d * 6, (size_t)n, out) == (size_t)n ? 0 : -1;
}

int eqray_write(const eqray_options *o, FILE *out, const char *out_name,
                char err[ERRLEN])
{
    size_t w = (size_t)o->width;  /* <= 2^20: these products cannot overflow */
    eqray *rays = malloc(w * sizeof *rays);
    void *buf = malloc(w * 6 * sizeof(double));
    eqray_trig tc = {NULL, NULL};
    int rc = 0;
    if (!rays || !buf) {
        snprintf(err, ERRLEN, "out of memory for one row of %zu rays", w);
        rc = -1;
    } else {
        rc = eqray_trig_init(o, &tc, err);
    }
    for (long row = o->rows[0]; row < o->rows[1] && rc == 0; row++) {
        eqray_make_row(o, &tc, row, rays);
        if (write_row(out, o->format, rays, o->width, buf) < 0) {
            snprintf(err, ERRLEN, "write error on %s at row %ld: %s", out_name, row,
                     strerror(errno));
            rc = -1;
        }
    }
    if (rc == 0 && fflush(out) != 0) {
        snprintf(err, ERRLEN, "write error on %s: %s", out_name, strerror(errno));
        rc = -1;
    }
    free(rays);
    free(buf);
    eqray_trig_free(&tc);
    return rc;
}

int eqray_write_list(const eqray_options *o, FILE *list, const char *list_name, FILE *out,
                     const char *out_name, char err[ERRLEN])
{
    pixlist pl;
    pixlist_init(&pl, list, list_name, o->width, o->height, "pixel", "picture");
    double buf[6];
    long row, col;
    int k, rc = 0;
    while (rc == 0 && (k = pixlist_next(&pl, &row, &col, err)) != 0) {
        if (k < 0) {
            rc = -1;
            break;
        }
        if (row < o->rows[0] || row >= o->rows[1]) continue;
        eqray ray;
        eqray_make_ray(o, row, col, &ray);
        if (write_row(out, o->format, &ray, 1, buf) < 0) {
            snprintf(err, ERRLEN, "write error on %s at %s line %ld: %s", out_name,
                     list_name, pl.lineno, strerror(errno));
            rc = -1;
        }
    }
    pixlist_done(&pl);
    if (rc == 0 && fflush(out) != 0) {
        snprintf(err, ERRLEN, "write error on %s: %s", out_name, strerror(errno));
        rc = -1;
    }
    return rc;
}
