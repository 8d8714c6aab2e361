/*
 * fisheye_run.c — eq2fish's fisheye (fisheye.h): every output pixel whose centre lies
 * inside the circle is the mean of its S × S stratified subsamples, each the value of
 * the panorama cell its direction falls in, weighted by its solid angle in the angular
 * parameterisation (sin θ/θ per unit image area); subsamples beyond the circle (ρ > 1)
 * do not count. A pixel whose centre lies outside is black. Sums in double; the mean is
 * divided by the panorama's EXPOSURE product (true radiance out), RGBE-encoded and
 * written one run-length encoded scanline at a time.
 */
#include "rays/fisheye.h"

#include <stdlib.h>
#include <string.h>

/* The value of the panorama cell direction dir falls in, weight w, into sum and wsum. */
static void add_cell(const fish_pano *p, const double dir[3], double azimuth_rad, double w,
                     double sum[3], double *wsum)
{
    int r, c;
    fish_cell(dir, p->width, p->half, azimuth_rad, &r, &c);
    const float *q = p->rows[r] + 3 * (size_t)c;
    sum[0] += w * q[0];
    sum[1] += w * q[1];
    sum[2] += w * q[2];
    *wsum += w;
}

/* Output pixel (x, y) of an n-pixel fisheye, s × s subsamples, into rgb (stored units):
 * subsample (i, j) at the centre ((i + ½)/s, (j + ½)/s) of its stratum of the pixel. */
static void fish_pixel(const fish_view *v, const fish_pano *p, double azimuth_rad, int n,
                       int s, int x, int y, double rgb[3])
{
    double dir[3], w;
    rgb[0] = rgb[1] = rgb[2] = 0.0;
    if (!fish_direction(v, 2.0 * (x + 0.5) / n - 1.0, 1.0 - 2.0 * (y + 0.5) / n, dir, &w))
        return;                                  /* the centre beyond 90 degrees: black */
    double sum[3] = {0.0, 0.0, 0.0}, wsum = 0.0;
    for (int j = 0; j < s; j++) {
        for (int i = 0; i < s; i++) {
            double u = 2.0 * (x + (i + 0.5) / s) / n - 1.0;
            double vv = 1.0 - 2.0 * (y + (j + 0.5) / s) / n;
            if (!fish_direction(v, u, vv, dir, &w)) continue;
            add_cell(p, dir, azimuth_rad, w, sum, &wsum);
        }
    }
    /* never 0: when the centre is inside, so is the subsample nearest it on the side
     * toward the circle's centre */
    if (wsum > 0.0)
        for (int k = 0; k < 3; k++) rgb[k] = sum[k] / wsum;
}

/* The output header: the panorama's provenance, the command line, the view. */
static int make_header(rgbe_header *h, const fish_options *o, const fish_pano *p,
                       const fish_view *v, int argc, char *const argv[], char err[ERRLEN])
{
    char view[512];
    memset(h, 0, sizeof *h);
    h->xyze = p->prov.xyze;
    fish_view_line(o, v, view, sizeof view);
    if ((p->prov.len && rgbe_header_add(h, p->prov.text) < 0) ||
        rgbe_header_add_args(h, argc, argv) < 0 || rgbe_header_add(h, view) < 0) {
        snprintf(err, ERRLEN, "out of memory for the output header (or it is longer than "
                 "%d bytes)", RGBE_MAX_HEADER);
        rgbe_header_free(h);
        return -1;
    }
    return 0;
}

int fish_render(const fish_options *o, const fish_pano *p, FILE *out, int argc,
                char *const argv[], char err[ERRLEN])
{
    fish_view v;
    fish_view_init(&v, o->az_deg, o->el_deg);
    const int n = o->res, s = o->ss_set ? o->ss : fish_default_ss(o->res, p->width);
    const double azimuth_rad = o->azimuth_deg * (FISH_PI / 180.0);
    const double scale = 1.0 / p->exposure;
    rgbe_header h;
    if (make_header(&h, o, p, &v, argc, argv, err) < 0) return -1;
    unsigned char *px = malloc((size_t)n * 4);
    if (!px) {
        snprintf(err, ERRLEN, "out of memory for an output scanline of %d pixels", n);
        rgbe_header_free(&h);
        return -1;
    }
    rgbe_writer w;
    int rc = rgbe_writer_open(&w, out, &h, n, n);
    for (int y = 0; y < n && rc == 0; y++) {
        for (int x = 0; x < n; x++) {
            double rgb[3];
            fish_pixel(&v, p, azimuth_rad, n, s, x, y, rgb);
            rgbe_from_float(rgb[0] * scale, rgb[1] * scale, rgb[2] * scale, px + 4 * x);
        }
        rc = rgbe_write_row_raw(&w, px);
    }
    if (rc < 0) {
        snprintf(err, ERRLEN, "stdout: %.480s", w.err);   /* before close words its own */
        if (w.buf) rgbe_writer_close(&w);
    } else if ((rc = rgbe_writer_close(&w)) < 0) {
        snprintf(err, ERRLEN, "stdout: %.480s", w.err);
    }
    free(px);
    rgbe_header_free(&h);
    return rc;
}
