/*
 * cli.h — the command-line convention every radpano tool follows (docs/DESIGN.md,
 * "Command-line convention").
 *
 *   -help / --help      the usage on stdout, exit 0 (CLI_OK)
 *   a usage error       "tool: message", then the usage, on stderr, exit 2 (CLI_USAGE)
 *   a runtime error     "tool: message" on stderr, exit 1 (CLI_FAIL)
 *   no input file, "-"  the picture is read from stdin (tools that read one picture)
 *
 * A tool's main is the only place that exits: it returns cli_main(), which calls the
 * tool's option parser and run and turns their outcome into the output and exit status
 * above. The number parsers below only fill a message (naming the option and the bad
 * value) and return −1; they never print or exit. Nothing here keeps state.
 */
#ifndef RADPANO_CLI_H
#define RADPANO_CLI_H

#include "common/errlen.h"

#include <stdio.h>

#define CLI_OK    0
#define CLI_FAIL  1
#define CLI_USAGE 2

typedef struct {
    const char *prog;    /* the command's name, first word of every message */
    const char *usage;   /* the whole usage text, '\n'-terminated */
} cli_tool;

/* 1 when arg is "-help" or "--help" (for the tools' option parsers). */
int cli_is_help(const char *arg);

/* A command: its name and usage, its option parser and its run. parse fills opts and
 * returns 0, 1 (help asked) or −1 (a usage error, the message in err); run returns 0,
 * −1 (a runtime error, the message in err) or CLI_RUN_USAGE (a usage error only found
 * once running, e.g. no input and a terminal on stdin). */
#define CLI_RUN_USAGE (-2)
typedef struct {
    cli_tool tool;
    int (*parse)(int argc, char **argv, void *opts, char err[ERRLEN]);
    int (*run)(void *opts, int argc, char **argv, char err[ERRLEN]);
} cli_command;

/* The whole convention, for main to return: parse; help → usage on stdout, 0; a usage
 * error → message and usage on stderr, 2; else run; a runtime error → message, 1. */
int cli_main(const cli_command *c, void *opts, int argc, char **argv);

/* Number parsing: 0 on success, else −1 with "opt: …'value'…" in err. A NULL s is a
 * missing value. Doubles must be finite; integers must lie in [lo, hi]. */
int cli_parse_double(const char *opt, const char *s, double *out, char err[ERRLEN]);
int cli_parse_int(const char *opt, const char *s, long lo, long hi, long *out,
                  char err[ERRLEN]);

/* The input picture's stream: stdin for NULL or "-", else fopen(path, "rb"); NULL on
 * failure with "cannot open 'path': reason" in err. cli_close_input leaves stdin open. */
FILE *cli_open_input(const char *path, char err[ERRLEN]);
void  cli_close_input(FILE *fp);
/* The name messages use for that input: "stdin" for NULL or "-", else path. */
const char *cli_input_name(const char *path);

#endif
