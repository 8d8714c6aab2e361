/* hdrstack — stack Radiance pictures of equal width top to bottom (row tiles → picture).
 *
 *   hdrstack tile0.hdr [tile1.hdr ...] > picture.hdr
 *
 * The output's header is the first tile's (its provenance lines, EXPOSURE and all) plus
 * this command line; its resolution line is "-Y (sum of heights) +X W". Every input's
 * header is read and checked (same width, same EXPOSURE product, same FORMAT, usual
 * orientation) before anything is written; scanlines are then copied one at a time, so
 * memory is one scanline whatever the picture's size. Pixels are copied bit for bit.
 * A tile named "-" is read from stdin (once at most).
 *
 * SOURCE_DATE_EPOCH (reproducible builds' convention: seconds since 1970, UTC), when set,
 * replaces the dates rtrace wrote (CAPDATE=, GMT=, the clock's) with that time in UTC, so
 * that two renders of the same scene give the same bytes (the workflow sets it).
 *
 * The work is the library's (tilestack.h, srcdate.h); this file is the command. Exit
 * status (cli.h): 0; 2 for a usage error (`hdrstack: message` and the usage on stderr);
 * 1 for a runtime error (`hdrstack: message`). -help / --help print the usage on stdout.
 */
#include "cli/cli.h"
#include "pic/tilestack.h"

#include <stdlib.h>
#include <string.h>

/* No options: the table is empty; the tiles are the operands. */
static const cli_option table[] = {{.name = NULL}};

static const cli_spec spec = {
    .prog = "hdrstack",
    .synopsis = "usage: hdrstack tile0.hdr [tile1.hdr ...] > picture.hdr\n"
                "       hdrstack -help\n"
                "Stacks Radiance pictures of equal width, EXPOSURE and FORMAT top to bottom, "
                "pixels\n"
                "copied bit for bit; the header is the first tile's plus this command line. A "
                "tile\n"
                "named - is read from stdin. SOURCE_DATE_EPOCH, when set, replaces the CAPDATE= "
                "and\n"
                "GMT= dates with that time (seconds since 1970, UTC).\n",
    .options = table,
    .size = 1,
    .operands = CLI_OPERANDS,
};

/* A tile's stream: the file, or stdin for "-" (the first time). */
static FILE *open_tile(const char *path, void *ctx)
{
    int *stdin_used = ctx;
    if (strcmp(path, "-")) return fopen(path, "rb");
    if (*stdin_used) return NULL;
    *stdin_used = 1;
    return stdin;
}

static void close_tile(FILE *fp, void *ctx)
{
    (void)ctx;
    cli_close_input(fp);
}

/* hdrstack has no options: -help, or tile names (one of them may be "-"). */
static int check_args(int argc, char **argv, void *opts, char err[ERRLEN])
{
    char none;
    int first, rc = cli_parse(&spec, argc, argv, &none, &first, err);
    (void)opts;
    if (rc == 0 && first >= argc) {
        snprintf(err, ERRLEN, "no tiles given");
        return -1;
    }
    return rc;
}

/* The tiles stacked onto stdout, SOURCE_DATE_EPOCH's dates in the header. */
static int stack_tiles(void *opts, int argc, char **argv, char err[ERRLEN])
{
    int stdin_used = 0;
    const tilestack_files files = {open_tile, close_tile, &stdin_used};
    (void)opts;
    return tilestack_run(argc - 1, argv + 1, &files, stdout, getenv("SOURCE_DATE_EPOCH"), argc,
                         argv, err);
}

int main(int argc, char **argv)
{
    static const cli_command hdrstack = {&spec, check_args, stack_tiles};
    return cli_main(&hdrstack, NULL, argc, argv);
}
