/* fuzz_eqrays — libFuzzer harness for eqrays' library: its option parser, and the rays it
 * then makes.
 *
 * Input (fuzzinput.h): argv tokens separated by '\n'. eqray_parse_options must either
 * fail with a message or give a consistent options struct; then, for pictures up to 4096
 * columns, the first and last row of the requested -rows range and of each eye are
 * generated with eqray_make_row, and checked: every number finite, every direction a unit
 * vector, and in the default mode the first row of an eye's band looks above the horizon
 * and its last row below it (no sample lands at the other pole), and the eye offset has
 * the eye's sign.
 */
#include "fuzzinput.h"

#include "rays/eqray.h"

#include <math.h>

static void check(int ok, const char *what, const eqray_options *o, long row)
{
    if (!ok) {
        fprintf(stderr, "fuzz_eqrays: property violated: %s (row %ld of %ld x %ld, j %g, "
                        "compat %d, mono %d)\n", what, row, o->width, o->height, o->jitter,
                o->compat, o->mono);
        abort();
    }
}

static void check_row(const eqray_options *o, const eqray_trig *tc, long row, eqray *rays)
{
    eqray_make_row(o, tc, row, rays);
    long band = o->mono ? o->height : o->height / 2;
    long lr = row % band;
    int left = !o->mono && row < o->height / 2;
    for (long c = 0; c < o->width; c++) {
        const eqray *r = &rays[c];
        for (int k = 0; k < 3; k++)
            check(isfinite(r->org[k]) && isfinite(r->dir[k]), "finite ray", o, row);
        double n = r->dir[0] * r->dir[0] + r->dir[1] * r->dir[1] + r->dir[2] * r->dir[2];
        check(fabs(n - 1) < 1e-12, "unit direction", o, row);
        if (o->compat) continue;
        if (band >= 8 && lr == 0) check(r->dir[2] > 0, "first row of a band looks up", o, row);
        if (band >= 8 && lr == band - 1)
            check(r->dir[2] < 0, "last row of a band looks down", o, row);
        double calt = hypot(r->dir[0], r->dir[1]);
        if (!o->mono && o->ipd > 1e-6 && o->ex == 0 && o->ez == 0 && !o->pole && calt > 1e-3) {
            /* (org − vp) = EY·(−sin az, cos az, 0); (−dy, dx) = calt·(−sin az, cos az) */
            double side = (r->org[0] - o->vp[0]) * -r->dir[1] + (r->org[1] - o->vp[1]) * r->dir[0];
            double want = (left ? 0.5 : -0.5) * o->ipd * calt;
            check(fabs(side - want) <= 1e-9 * (1 + fabs(o->vp[0]) + fabs(o->vp[1])) +
                                           1e-12 * o->ipd,
                  "eye offset of the row's eye", o, row);
        }
    }
}

/* The options the input's argv tokens give: 0, else not a run (help, a usage error —
 * which must say why —, or no memory for the tokens). */
static int options_of(const uint8_t *data, size_t size, eqray_options *o)
{
    fuzz_input in;
    if (!fuzz_input_split(&in, data, size, "eqrays")) return -1;
    char err[ERRLEN] = "";
    int rc = fuzz_said_why(eqray_parse_options(in.argc, in.argv, o, err), err);
    fuzz_input_free(&in);
    return rc;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    eqray_options o;
    if (options_of(data, size, &o) != 0) return 0;
    char err[ERRLEN] = "";
    if (!(o.width >= 2 && o.height >= 2 && o.rows[0] >= 0 && o.rows[0] < o.rows[1] &&
          o.rows[1] <= o.height && (o.mono || o.height % 2 == 0)))
        abort();
    if (o.width <= 4096 && isfinite(o.vp[0]) && fabs(o.vp[0]) < 1e300) {
        eqray *rays = malloc((size_t)o.width * sizeof *rays);
        eqray_trig tc = {NULL, NULL};
        if (rays && eqray_trig_init(&o, &tc, err) == 0) {
            long rows[6] = {o.rows[0], o.rows[1] - 1, 0, o.height - 1, o.height / 2 - 1,
                            o.height / 2};
            for (int k = 0; k < 6; k++)
                if (rows[k] >= 0 && rows[k] < o.height) check_row(&o, &tc, rows[k], rays);
        }
        free(rays);
        eqray_trig_free(&tc);
    }
    return 0;
}
