/* rgbecat — read a Radiance picture with radpano's RGBE library and write it again.
 *
 * The library's test driver, and a handy validator:
 *   rgbecat [-flat] [-t | -i] [in.hdr | -]   > out
 *   default  copy the picture (header kept, command line added, RLE scanlines)
 *   -flat    write flat scanlines
 *   -t       print each pixel's decoded R G B as text (%.9g), one pixel a line
 *   -i       print "width height exposure xyze has_primaries [primaries] standard" and
 *            read every scanline
 *   -r W H   the reverse: read W·H binary float RGB triples (rows top to bottom) from
 *            stdin and write them as a picture
 * No input file, or -, reads the picture from stdin.
 *
 * The work is the library's (picdump.h); this file is the command. Exit status (cli.h):
 * 0; 2 for a usage error (`rgbecat: message` and the usage on stderr); 1 for a runtime
 * error (`rgbecat: message`). -help / --help print the usage on stdout.
 */
#include "cli/cli.h"
#include "pic/picdump.h"

#include <string.h>

static const char usage[] =
    "usage: rgbecat [-flat] [-t | -i] [in.hdr | -] > out\n"
    "       rgbecat [-flat] -r W H < floats > out.hdr\n"
    "       rgbecat -help\n"
    "Reads a Radiance picture (stdin without a file, or for -) and writes it again:\n"
    "  (default)  the picture: header kept, command line added, RLE scanlines\n"
    "  -flat      flat scanlines instead of RLE\n"
    "  -t         each pixel's decoded R G B as text (%.9g), one pixel a line\n"
    "  -i         \"width height exposure xyze has_primaries [primaries] standard\"\n"
    "  -r W H     the reverse: W*H binary float RGB triples from stdin, as a picture\n";

typedef struct {
    int flat, text, info;
    long rw, rh;
    const char *input;
} options;

/* 0, 1 for help, or −1 with a message. */
static int parse(int argc, char **argv, void *opts, char err[ERRLEN])
{
    options *o = opts;
    memset(o, 0, sizeof *o);
    int i;
    for (i = 1; i < argc && argv[i][0] == '-' && argv[i][1]; i++) {
        if (cli_is_help(argv[i])) return 1;
        if (!strcmp(argv[i], "-flat")) o->flat = 1;
        else if (!strcmp(argv[i], "-t")) o->text = 1;
        else if (!strcmp(argv[i], "-i")) o->info = 1;
        else if (!strcmp(argv[i], "-r")) {
            if (cli_parse_int("-r W", i + 1 < argc ? argv[i + 1] : NULL, 1, RGBE_MAX_DIM,
                              &o->rw, err) < 0 ||
                cli_parse_int("-r H", i + 2 < argc ? argv[i + 2] : NULL, 1, RGBE_MAX_DIM,
                              &o->rh, err) < 0)
                return -1;
            i += 2;
        } else {
            snprintf(err, ERRLEN, "unknown option '%s'", argv[i]);
            return -1;
        }
    }
    if (argc - i > 1) {
        snprintf(err, ERRLEN, "more than one input file ('%s', '%s')", argv[i],
                 argv[i + 1]);
        return -1;
    }
    o->input = i < argc ? argv[i] : NULL;
    return 0;
}

/* One of the four forms onto stdout: -r from floats on stdin, else the input picture
 * (stdin without one) copied, as text (-t) or as its facts (-i). */
static int dump(void *opts, int argc, char **argv, char err[ERRLEN])
{
    const options *o = opts;
    if (o->rw) return picdump_from_floats(stdin, o->rw, o->rh, o->flat, stdout, argc, argv, err);
    FILE *in = cli_open_input(o->input, err);
    if (!in) return -1;
    rgbe_reader r;
    int rc = rgbe_open(&r, in, cli_input_name(o->input));
    if (rc < 0) {
        snprintf(err, ERRLEN, "%s", r.err);
    } else {
        rc = o->info ? picdump_info(&r, stdout, err)
             : o->text ? picdump_text(&r, stdout, err)
                       : picdump_copy(&r, o->flat, stdout, argc, argv, err);
        rgbe_close(&r);
    }
    cli_close_input(in);
    return rc;
}

/* The usage as written above (the options are not in a table yet). */
static const cli_spec usage_spec = {.prog = "rgbecat", .synopsis = usage};

int main(int argc, char **argv)
{
    static const cli_command rgbecat = {&usage_spec, parse, dump};
    options o;
    return cli_main(&rgbecat, &o, argc, argv);
}
