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
 * above. A command's options are declared once, in a table (cli_option, below): cli_parse
 * reads the command line by it, range-checks the values and words the errors; cli_usage
 * prints the usage from it. The parsers only fill a message (naming the option and the
 * bad value) and return −1; they never print or exit. Nothing here keeps state.
 */
#ifndef RADPANO_CLI_H
#define RADPANO_CLI_H

#include "common/errlen.h"

#include <stdio.h>

#define CLI_OK    0
#define CLI_FAIL  1
#define CLI_USAGE 2

/* ------------------------------------------------------------------ the option table
 *
 * A command's options are declared once, in a table (as libvips declares its arguments):
 * each entry's name, the words of its value, what it stores where, its range, its default
 * and its help. cli_parse reads argv by the table (defaults first, then each word left to
 * right: -help / --help anywhere among the options asks for help; a value may start with
 * '-'), range-checks every value and words every error with the option and the bad value;
 * cli_usage prints the usage from the same table. A table ends with an entry whose name
 * is NULL. */

typedef enum {
    CLI_FLAG,     /* no value: the int field = set */
    CLI_TOGGLE,   /* no value: the int field = !field */
    CLI_INT,      /* n integers in [lo, hi] into int fields (an array when n > 1) */
    CLI_LONG,     /* n integers in [lo, hi] into long fields */
    CLI_REAL,     /* n finite numbers within bounds into double fields */
    CLI_WORD,     /* one word: a const char * field (pointing into argv) */
    CLI_CHOICE,   /* one of the '|'-separated choices: the int field = its index */
    CLI_CALL      /* n words handed to call, which stores them and checks them */
} cli_kind;

/* CLI_REAL's bounds (any of them, or none) and other flags. */
enum {
    CLI_GE = 1, CLI_GT = 2,       /* value >= lo, value > lo */
    CLI_LE = 4, CLI_LT = 8,       /* value <= hi, value < hi */
    CLI_NODEF = 16,               /* no default applied nor shown (set elsewhere, or 0) */
    CLI_HIDDEN = 32,              /* not in the usage (switches for the tests) */
    CLI_MARK = 64                 /* the int field at mark is set to 1 when given */
};

typedef struct cli_option cli_option;
struct cli_option {
    const char *name;    /* "-t" */
    const char *meta;    /* the value's words as the usage shows them ("X Y Z"); NULL: none */
    cli_kind kind;
    size_t at;           /* offsetof the field in the options struct */
    int n;               /* values taken (1 when 0, for the kinds with a value; <= 8) */
    double lo, hi;       /* CLI_INT/CLI_LONG: the range, inclusive; CLI_REAL: the bounds */
    double def;          /* the default, stored before parsing (not CLI_NODEF); CLI_CALL:
                          * into a double field */
    int set;             /* CLI_FLAG: the value stored */
    const char *choices; /* CLI_CHOICE: "pu|log" */
    unsigned flags;
    size_t mark;         /* CLI_MARK: offsetof an int field set to 1 when the option is given */
    const char *help;    /* its line in the usage ('\n' for more lines) */
    /* CLI_CALL: store the n words vals[0 … n−1] (NULL where missing); 0, or −1 with a
     * message naming the option and the bad value */
    int (*call)(const cli_option *opt, char *const vals[], void *opts, char err[ERRLEN]);
};

enum { CLI_OPERANDS = 0, CLI_NO_OPERANDS = 1 };

typedef struct {
    const char *prog;          /* the command's name, first word of every message */
    const char *synopsis;      /* "usage: …" lines and what it does, '\n'-terminated */
    const cli_option *options; /* the table */
    const char *epilog;        /* text after the options' lines, or NULL */
    size_t size;               /* sizeof the options struct: cli_parse zeroes it first */
    int operands;              /* CLI_OPERANDS: the first word that is no option ("-" or
                                * no leading '-') and all after it are operands;
                                * CLI_NO_OPERANDS: such a word is an error */
} cli_spec;

/* Zeroes opts, stores the defaults, then reads argv[1 …] by the table. Returns 0 (and in
 * *first the index of the first operand, argc when none), 1 when -help / --help came
 * first, or −1 with a message: an unknown option, a missing or bad value, a value out of
 * range, a word that is no option where no operands are taken. */
int cli_parse(const cli_spec *spec, int argc, char *const argv[], void *opts, int *first,
              char err[ERRLEN]);

/* The usage: the synopsis, a line per option (name and value, help, default), the epilog. */
void cli_usage(const cli_spec *spec, FILE *out);

/* The option named name in the table, or NULL. */
const cli_option *cli_find(const cli_spec *spec, const char *name);

/* ------------------------------------------------------------------ the command */

/* 1 when arg is "-help" or "--help" (for the tools' option parsers). */
int cli_is_help(const char *arg);

/* A command: its option table (its name and usage), its option parser and its run. parse
 * fills opts (through cli_parse and the table, then the checks of combinations) and
 * returns 0, 1 (help asked) or −1 (a usage error, the message in err); run returns 0, −1
 * (a runtime error, the message in err) or CLI_RUN_USAGE (a usage error only found once
 * running, e.g. no input and a terminal on stdin). */
#define CLI_RUN_USAGE (-2)
typedef struct {
    const cli_spec *spec;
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
