/*
 * tone.h — devtone's library as its command sees it: the options, their parser, and the
 * whole run (docs/DESIGN.md §C; cmd/devtone.c's header says what each option means).
 *
 * The flags are normtiff's, read left to right with its meaning (docs/DESIGN.md §C):
 * -h assigns contrast sensitivity + mesopic colour (undoing an earlier -s -c -l -b);
 * -s -c -l -b toggle contrast sensitivity, mesopic colour, linear mapping, grey output;
 * -g -d -u below their minimum fall back to the default, as normtiff does (with a note).
 *
 * Contract: devtone_parse_options fills *o and returns 0, returns 1 when -help/--help
 * is met among the options, or returns −1 with a message naming the option and the bad
 * value in err (a usage error; -p's primaries are checked here too). It never prints
 * or exits: the notes a normtiff-style fallback deserves are left, one '\n'-terminated
 * line each, in o->notes for the caller to print. One file argument is the output (the
 * picture is read from stdin); two are the input picture ("-": stdin) and the output.
 * No state is kept.
 */
#ifndef RADPANO_TONE_H
#define RADPANO_TONE_H

#include "cli/cli.h"
#include "common/errlen.h"

#include <stdio.h>

#define DT_MAX_THREADS 16
#define DT_DEF_GAMMA   2.2
#define DT_DEF_LDYN    100.0
#define DT_DEF_LMAX    100.0
#define DT_MIN_GAMMA   0.75  /* the usage text spells these: keep them plain literals */
#define DT_MIN_LDYN    2
#define DT_MIN_LMAX    1
#define DT_NOTES       1024

typedef struct {
    int hcontr, mesopic, linear, bw;  /* normtiff's flags after left-to-right parsing */
    double gamma, ldyn, lmax;         /* -g, -d, -u */
    int lzw;                          /* -z */
    int has_prims;                    /* -p */
    double prims[8];
    int compat, weight, stack, bits16;
    int mes442;                       /* -mes442: -compat's mesopic weight at code 442 */
    int mes442_given, h_given;        /* -mes442 given; -h given (the note on a later -s) */
    int exact, portable;              /* internal, for tests: libm per pixel; no AVX2 */
    int threads;                      /* -threads */
    const char *in, *out;             /* in: NULL or "-" for stdin */
    char notes[DT_NOTES];             /* "note: …\n" lines for the caller to print */
} dt_options;

/* The option table (cli.h): devtone's usage is printed from it. */
extern const cli_spec dt_spec;

int devtone_parse_options(int argc, char *const argv[], dt_options *o,
                          char err[ERRLEN]);

/* The run: what the command does between parsing and exiting, and what the fuzzer calls.
 * devtone_run reads the picture from `in` (named `name` in messages; neither
 * opened nor closed here), checks its primaries and size against the options, tone-maps
 * it and writes o->out, whose TIFF ImageDescription is the command line argv[0…argc−1].
 * Returns 0 when o->out is complete; otherwise −1 with one message naming the file,
 * place and value in err, and nothing left on disk (no output, no temporary file).
 * Frees all it allocated either way; prints nothing, never exits, keeps no state.
 */
int devtone_run(const dt_options *o, FILE *in, const char *name, int argc,
                char *const argv[], char err[ERRLEN]);

#endif
