/* rgbecat — read a Radiance picture with radpano's RGBE library and write it again.
 *
 * The library's test driver, and a handy validator:
 *   rgbecat [-flat] [-t | -i] [in.hdr]   > out
 *   default  copy the picture (header kept, command line added, RLE scanlines)
 *   -flat    write flat scanlines
 *   -t       print each pixel's decoded R G B as text (%.9g), one pixel a line
 *   -i       print "width height exposure xyze has_primaries [primaries] standard" and
 *            read every scanline
 *   -r W H   the reverse: read W·H binary float RGB triples (rows top to bottom) from
 *            stdin and write them as a picture
 */
#include "cli.h"
#include "rgbe.h"

#include <stdlib.h>
#include <string.h>

static void die(const char *msg)
{
    fprintf(stderr, "rgbecat: %s\n", msg);
    exit(1);
}

static int reverse(long w, long h, int flat, int argc, char **argv)
{
    rgbe_header hdr = {0};
    if (rgbe_header_add_args(&hdr, argc, argv) < 0) die("out of memory");
    float *all = malloc((size_t)w * h * 3 * sizeof *all);
    if (!all) die("out of memory for the whole picture");
    size_t n = fread(all, sizeof *all, (size_t)w * h * 3, stdin);
    if (n != (size_t)w * h * 3) {
        fprintf(stderr, "rgbecat: -r %ld %ld: expected %ld floats on stdin, got %zu\n", w, h,
                w * h * 3, n);
        exit(1);
    }
    rgbe_writer wr;
    if (rgbe_writer_open(&wr, stdout, &hdr, (int)w, (int)h) < 0) die(wr.err);
    wr.flat = wr.flat || flat;
    for (long y = 0; y < h; y++)
        if (rgbe_write_row(&wr, all + (size_t)y * w * 3) < 0) die(wr.err);
    if (rgbe_writer_close(&wr) < 0) die(wr.err);
    free(all);
    rgbe_header_free(&hdr);
    return 0;
}

int main(int argc, char **argv)
{
    int flat = 0, text = 0, info = 0, i;
    long rw = 0, rh = 0;
    char err[RGBE_ERRLEN];
    for (i = 1; i < argc && argv[i][0] == '-' && argv[i][1]; i++) {
        if (!strcmp(argv[i], "-flat")) flat = 1;
        else if (!strcmp(argv[i], "-r")) {
            if (i + 2 >= argc) die("-r: expected W H");
            if (cli_parse_int("-r W", argv[i + 1], 1, RGBE_MAX_DIM, &rw, err) < 0 ||
                cli_parse_int("-r H", argv[i + 2], 1, RGBE_MAX_DIM, &rh, err) < 0)
                die(err);
            i += 2;
        }
        else if (!strcmp(argv[i], "-t")) text = 1;
        else if (!strcmp(argv[i], "-i")) info = 1;
        else {
            fprintf(stderr, "rgbecat: unknown option '%s'\nusage: rgbecat [-flat] [-t|-i|-r W H] "
                            "[in.hdr]\n", argv[i]);
            return 2;
        }
    }
    if (argc - i > 1) die("more than one input file");
    if (rw) return reverse(rw, rh, flat, argc, argv);
    const char *name = i < argc ? argv[i] : "<stdin>";
    FILE *in = i < argc ? fopen(argv[i], "rb") : stdin;
    if (!in) {
        fprintf(stderr, "rgbecat: cannot open '%s'\n", argv[i]);
        return 1;
    }
    rgbe_reader r;
    if (rgbe_open(&r, in, name) < 0) die(r.err);
    int w = r.hdr.width, h = r.hdr.height;
    unsigned char *raw = malloc((size_t)w * 4);
    float *rgb = malloc((size_t)w * 3 * sizeof *rgb);
    if (!raw || !rgb) die("out of memory");
    if (info) {
        for (int y = 0; y < h; y++)
            if (rgbe_read_row_raw(&r, raw) < 0) die(r.err);
        printf("%d %d %.9g %d %d", w, h, r.hdr.exposure, r.hdr.xyze, r.hdr.has_primaries);
        for (int k = 0; k < 8 && r.hdr.has_primaries; k++) printf(" %.4f", r.hdr.primaries[k]);
        printf(" %d\n", rgbe_is_standard(&r.hdr));
    } else if (text) {
        for (int y = 0; y < h; y++) {
            if (rgbe_read_row(&r, rgb) < 0) die(r.err);
            for (int x = 0; x < w; x++)
                printf("%.9g %.9g %.9g\n", rgb[3 * x], rgb[3 * x + 1], rgb[3 * x + 2]);
        }
    } else {
        if (rgbe_require_standard(&r) < 0) die(r.err);
        /* read everything first: a bad input never leaves a partial picture on stdout; the
         * buffer grows with the rows read, so a header's claim allocates nothing */
        size_t rowbytes = (size_t)w * 4, cap = 0;
        unsigned char *all = NULL;
        for (int y = 0; y < h; y++) {
            if ((size_t)(y + 1) * rowbytes > cap) {
                size_t rows = cap / rowbytes * 2 + 16;
                if (rows > (size_t)h) rows = (size_t)h;
                unsigned char *grown = realloc(all, rows * rowbytes);
                if (!grown) {
                    fprintf(stderr, "rgbecat: %s: out of memory at row %d of %d x %d pixels\n",
                            name, y, w, h);
                    exit(1);
                }
                all = grown;
                cap = rows * rowbytes;
            }
            if (rgbe_read_row_raw(&r, all + (size_t)y * rowbytes) < 0) die(r.err);
        }
        if (rgbe_header_add_args(&r.hdr, argc, argv) < 0) die("out of memory");
        rgbe_writer wr;
        if (rgbe_writer_open(&wr, stdout, &r.hdr, w, h) < 0) die(wr.err);
        wr.flat = wr.flat || flat;
        for (int y = 0; y < h; y++)
            if (rgbe_write_row_raw(&wr, all + (size_t)y * w * 4) < 0) die(wr.err);
        if (rgbe_writer_close(&wr) < 0) die(wr.err);
        free(all);
    }
    free(raw);
    free(rgb);
    rgbe_close(&r);
    if (in != stdin) fclose(in);
    return 0;
}
