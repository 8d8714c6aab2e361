/* fuzz_aastore — libFuzzer harness for stage F's pass-file reader (adaptive/aa_store.c)
 * and its command line (aa_mark_parse_options, aa_options.c).
 *
 * Input (fuzzinput.h): aamark's argv tokens separated by '\n', a NUL, then up to 8 pieces
 * separated by "\n--next--\n", opened by the names in0.hdr … in7.hdr: the pass files
 * (LIST SAMPLES pairs) name them, a list as text "R C" lines, its samples as rtrace -ff
 * -ovLNm's records (7 native floats and a tab-ended modifier name); any other name is a
 * missing file. A usage error must carry a message. Otherwise the grid is checked
 * (aa_store_init; grids over 2^22 subpixels are skipped, a memory bound of the harness,
 * not of the tool), the pairs are added (aa_store_add), and on success the store must
 * agree with itself: the samples counted are the present bits, every pixel with a sample
 * has a finite luminance >= 0 and one without has −1; then the criterion lists onto
 * /dev/null (aa_refine). -first: the first pass onto /dev/null. A failure must carry a
 * message; a crash, a leak or a sanitizer report is a finding.
 */
#include "fuzzinput.h"

#include "adaptive/aa.h"

#include <math.h>

#define MAX_SUBPIXELS (1L << 22)

/* The store against itself: present bits, sample count, luminances. */
static void check_store(const aa_store *s)
{
    long bits = 0;
    for (long r = 0; r < s->g.H; r++)
        for (long c = 0; c < s->g.W; c++) {
            unsigned m = s->present[(size_t)r * (size_t)s->g.W + (size_t)c];
            if (m >> (s->g.f * s->g.f)) abort();  /* a bit beyond the f² subpixels */
            for (; m; m &= m - 1) bits++;
            double l = aa_pixel_luminance(s, r, c);
            if (s->present[(size_t)r * (size_t)s->g.W + (size_t)c] ? !(l >= 0 && isfinite(l))
                                                                    : l != -1)
                abort();
        }
    if (bits != s->samples) abort();
}

/* The pass pairs from the pieces the names stand for. */
static int add_passes(aa_store *s, const fuzz_input *in, const aa_options *o, char *err)
{
    for (int k = 0; k + 1 < o->nfiles; k += 2) {
        int li = fuzz_piece_index(in, o->files[k]), si = fuzz_piece_index(in, o->files[k + 1]);
        if (li < 0 || si < 0) {
            snprintf(err, ERRLEN, "no such file");  /* as fopen would fail */
            return -1;
        }
        FILE *list = fuzz_piece_open(in, li), *smp = fuzz_piece_open(in, si);
        if (!list || !smp) abort();
        int rc = aa_store_add(s, list, o->files[k], smp, o->files[k + 1], err);
        fclose(list);
        fclose(smp);
        if (fuzz_said_why(rc, err) < 0) return -1;
    }
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_input in;
    if (!fuzz_input_split(&in, data, size, "aamark")) return 0;
    aa_options o;
    char err[ERRLEN] = "";
    int rc = aa_mark_parse_options(in.argc, in.argv, &o, err);
    if (rc < 0 && !err[0]) abort();
    long sub = rc == 0 ? o.g.W * o.g.H * o.g.f * o.g.f : 0;
    if (rc == 0 && sub <= MAX_SUBPIXELS) {
        FILE *null = fuzz_devnull();
        if (!null) abort();
        if (o.first) {
            fuzz_said_why(aa_first_pass(&o.g, (uint64_t)o.seed, null, "/dev/null", err), err);
        } else {
            aa_store s;
            if (fuzz_said_why(aa_store_init(&s, &o.g, err), err) == 0) {
                if (add_passes(&s, &in, &o, err) == 0) {
                    check_store(&s);
                    aa_mark_stats st;
                    fuzz_said_why(aa_refine(&s, &o.c, null, "/dev/null", &st, err), err);
                }
                aa_store_free(&s);
            }
        }
    }
    fuzz_input_free(&in);
    return 0;
}
