/*
 * aa.h — stage F's library: adaptive anti-aliasing over a subset of stage D's rays
 * (docs/DESIGN.md, "Stage F"). Four files, one idea each:
 *
 *   aa_store.c   the samples traced so far: pass files read into one store
 *   aa_mark.c    the first pass's stratified choice, and the refinement criterion
 *   aa_splat.c   the reconstruction: E's Gaussian over the samples present
 *   aa_options.c aamark's and aasplat's command lines: their option tables (the grid's
 *                options declared once for both), parsers, and the pass files they read
 *
 * The grid. The output picture is W × H, K panels stacked vertically (K = 2: the two
 * eyes, over-under); D's render is its f-times oversampled grid, fW × fH, whose pixel
 * (R, C) is subpixel (R mod f)·f + C mod f of output pixel (R / f, C / f). A sample is the
 * value rtrace traced for one of D's rays (eqrays -list: the very ray D traces there).
 *
 * The pass files. A list is text, one "R C" line per subpixel (D's grid), strictly
 * increasing row by row (eqrays -list's input). Its samples are what
 * `rtrace -h -ff -ovLNm` writes for those rays, in the same order: per ray 7 native
 * floats (R G B radiance, the first hit's distance, its unperturbed normal) and the
 * modifier's name ended by a tab. A colour is kept as RGBE, as D's render holds it
 * (rgbe_from_float), so a sample is the very pixel D's render would hold for that ray
 * when rtrace computes the same value.
 *
 * Contract: functions returning int give 0 on success and −1 with a message in the
 * caller's err (ERRLEN bytes) naming the file, the record or line and the bad value;
 * nothing here prints or exits; aa_store_free frees all (safe on a zeroed store). Sizes
 * are checked before every allocation. The store holds the whole grid: 4 bytes per
 * subpixel and 32 per output pixel.
 */
#ifndef RADPANO_AA_H
#define RADPANO_AA_H

#include <stdint.h>
#include <stdio.h>

#include "cli/cli.h"
#include "pic/rgbe.h"

#define AA_MAX_FACTOR 4           /* f·f subpixels fit a 16-bit mask */
#define AA_MAX_MODNAME 255        /* longest modifier name in a sample file */

/* The grid, and what makes two samples' geometry differ. */
typedef struct {
    long   W, H;                  /* output picture */
    int    f;                     /* oversampling factor (D's) */
    int    K;                     /* panels (2: the eyes) */
    int    wrap;                  /* the left and right edges are neighbours */
    double ncos;                  /* normals differ when their cosine is below this */
    double zrel;                  /* distances differ by more than this fraction */
} aa_grid;

/* Per output pixel: which subpixels are present, the geometry of the first sample (its
 * unperturbed normal, distance and modifier, a 64-bit FNV-1a hash of the name) and
 * whether a later sample's geometry differed from it. */
typedef struct {
    aa_grid   g;
    long      fw, fh;             /* D's grid: f·W × f·H */
    unsigned char *rgbe;          /* fw·fh pixels, 4 bytes each */
    uint16_t *present;            /* W·H masks, bit (R mod f)·f + C mod f */
    float    *nrm;                /* W·H × 3 */
    float    *dist;               /* W·H */
    uint64_t *mod;                /* W·H */
    unsigned char *mixed;         /* W·H */
    long      samples;            /* samples held */
} aa_store;

/* Checks the grid (sizes, f, K dividing H) and allocates an empty store. */
int  aa_store_init(aa_store *s, const aa_grid *g, char err[ERRLEN]);
void aa_store_free(aa_store *s);
/* Adds one pass: the list (list_name) and its samples (smp_name), record by record; a
 * subpixel already present, a short or long sample file, a malformed record is an error. */
int  aa_store_add(aa_store *s, FILE *list, const char *list_name, FILE *smp,
                  const char *smp_name, char err[ERRLEN]);
/* Mean luminance (cd/m²) of output pixel (r, c)'s samples; −1 when it has none. */
double aa_pixel_luminance(const aa_store *s, long r, long c);

/* ------------------------------------------------------------------ aa_mark.c */

enum { AA_ENC_PU21, AA_ENC_LOG };

typedef struct {
    int    encoding;              /* AA_ENC_PU21 (default) or AA_ENC_LOG (log10) */
    double threshold;             /* contrast, in the encoding's units */
    int    geometry;              /* geometry edges mark too */
    double geom_score;            /* a geometry edge counts as this many thresholds */
    int    dilation;              /* marked pixels grow by this many (a square) */
    int    solid_angle;           /* scores scaled by min(1, f·cos(latitude)) */
} aa_criterion;

typedef struct {
    long contrast, geometry, marked, dilated, listed;
} aa_mark_stats;

/* The first pass's list onto out: one of the f² subpixels of every output pixel, a
 * stratified choice: each f×f block of output pixels (of each panel, from its top-left)
 * takes every subpixel once, in an order hashed from (seed, panel, block). */
int aa_first_pass(const aa_grid *g, uint64_t seed, FILE *out, const char *out_name,
                  char err[ERRLEN]);
/* The criterion on the store: the pixels it marks, dilated, and every subpixel of those
 * not yet traced, listed onto out (a list in D's order); counts into st. */
int aa_refine(const aa_store *s, const aa_criterion *c, FILE *out, const char *out_name,
              aa_mark_stats *st, char err[ERRLEN]);
/* The mark of every output pixel (before dilation) into mark (W·H bytes: 0 none, 1
 * contrast, 2 geometry); exposed for the tests' sake through aamark -marks. */
int aa_marks(const aa_store *s, const aa_criterion *c, unsigned char *mark,
             char err[ERRLEN]);

/* ------------------------------------------------------------------ aa_splat.c */

/* The picture from the store onto out: output pixel (r, c) is the Gaussian
 * exp(−ρ²/R²)-weighted mean of the samples present in its window, ρ in output pixels
 * between the output pixel's centre and each subpixel's centre, per panel, the seam
 * periodic with g.wrap: gaussfilt's default weights (filter_taps.h) for D's grid → W × H,
 * summed in its order, so a complete window gives gaussfilt's value bit for bit; with
 * samples missing the sum is divided by the weight present. A window with no sample at
 * all is an error naming the pixel. argc/argv go into the header. */
int aa_splat(const aa_store *s, double radius, FILE *out, int argc, char *const argv[],
             char err[ERRLEN]);

/* ------------------------------------------------------------------ aa_options.c */

#define AA_PU_THRESHOLD  8.0      /* -t's default: PU21 units */
#define AA_LOG_THRESHOLD 0.05     /* -t's default with -e log: log10 units */
#define AA_STR_(x) #x
#define AA_STR(x) AA_STR_(x)

/* aamark's and aasplat's options (each command reads its own). */
typedef struct {
    aa_grid      g;
    aa_criterion c;               /* aamark: the criterion */
    int          first, marks;    /* aamark: -first, -marks */
    int          t_set;           /* aamark: -t given */
    long         seed;            /* aamark: -seed */
    double       radius;          /* aasplat: -r */
    char *const *files;           /* the pass files: pairs LIST SAMPLES */
    int          nfiles;
} aa_options;

/* The two commands' option tables (name, value, range, default, help of each option;
 * cli.h): their usage is printed from them. */
extern const cli_spec aa_mark_spec, aa_splat_spec;

/* The command lines: 0, 1 for -help / --help, or −1 with a message naming the option and
 * the bad value (a usage error: a missing size, an option after the pass files, an odd
 * number of pass files, none where some are needed). */
int aa_mark_parse_options(int argc, char *const argv[], aa_options *o, char err[ERRLEN]);
int aa_splat_parse_options(int argc, char *const argv[], aa_options *o, char err[ERRLEN]);

/* Initialises the store and adds the passes named by files[0 .. n−1], pairs of list and
 * sample files (n even). */
int  aa_load_passes(aa_store *s, const aa_grid *g, char *const files[], int n,
                    char err[ERRLEN]);

#endif
