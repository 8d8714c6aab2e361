/*
 * devtone_run.h — devtone's whole run, from parsed options and an open picture stream
 * to a complete TIFF (or none): what the command does between parsing and exiting, and
 * what the fuzzer calls.
 *
 * Contract: devtone_run reads the picture from `in` (named `name` in messages; neither
 * opened nor closed here), checks its primaries and size against the options, tone-maps
 * it and writes o->out, whose TIFF ImageDescription is the command line argv[0…argc−1].
 * Returns 0 when o->out is complete; otherwise −1 with one message naming the file,
 * place and value in err, and nothing left on disk (no output, no temporary file).
 * Frees all it allocated either way; prints nothing, never exits, keeps no state.
 */
#ifndef RADPANO_DEVTONE_RUN_H
#define RADPANO_DEVTONE_RUN_H

#include "cli.h"
#include "devtone_options.h"

#include <stdio.h>

int devtone_run(const dt_options *o, FILE *in, const char *name, int argc,
                char *const argv[], char err[CLI_ERRLEN]);

#endif
