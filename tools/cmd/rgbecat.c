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

#include <stddef.h>
#include <string.h>

typedef struct {
    int flat, text, info;
    long r[2];            /* -r W H */
    const char *input;
} options;

#define AT(field) offsetof(options, field)

static const cli_option table[] = {
    {.name = "-flat", .kind = CLI_FLAG, .at = AT(flat), .set = 1,
     .help = "flat scanlines instead of RLE"},
    {.name = "-t", .kind = CLI_FLAG, .at = AT(text), .set = 1,
     .help = "each pixel's decoded R G B as text (%.9g), one pixel a line"},
    {.name = "-i", .kind = CLI_FLAG, .at = AT(info), .set = 1,
     .help = "\"width height exposure xyze has_primaries [primaries] standard\""},
    {.name = "-r", .meta = "W H", .kind = CLI_LONG, .at = AT(r), .n = 2, .lo = 1,
     .hi = RGBE_MAX_DIM, .flags = CLI_NODEF,
     .help = "the reverse: W*H binary float RGB triples from stdin, as a picture"},
    {.name = NULL}};

static const cli_spec spec = {
    .prog = "rgbecat",
    .synopsis = "usage: rgbecat [-flat] [-t | -i] [in.hdr | -] > out\n"
                "       rgbecat [-flat] -r W H < floats > out.hdr\n"
                "       rgbecat -help\n"
                "Reads a Radiance picture (stdin without a file, or for -) and writes it "
                "again:\n"
                "  (default)      the picture: header kept, command line added, RLE "
                "scanlines\n",
    .options = table,
    .size = sizeof(options),
    .operands = CLI_OPERANDS,
};

/* 0, 1 for help, or −1 with a message. */
static int parse(int argc, char **argv, void *opts, char err[ERRLEN])
{
    options *o = opts;
    int i, rc = cli_parse(&spec, argc, argv, o, &i, err);
    if (rc) return rc;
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
    if (o->r[0])
        return picdump_from_floats(stdin, o->r[0], o->r[1], o->flat, stdout, argc, argv, err);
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

int main(int argc, char **argv)
{
    static const cli_command rgbecat = {&spec, parse, dump};
    options o;
    return cli_main(&rgbecat, &o, argc, argv);
}
