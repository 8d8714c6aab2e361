/*
 * toneengine.h — devtone's two-pass tone mapping of a picture into a TIFF.
 *
 * Pass 1 runs on worker threads while the picture is read (with one thread, the reading
 * thread counts each block of 16 rows while it is still in the cache): each worker its
 * own integer histogram, summed exactly afterwards. Then the mapping (histadj.h) and its
 * table for the chosen arithmetic. Pass 2 maps 1 MiB chunks of rows on the workers while
 * this thread writes the previous chunk. The output does not depend on the number of
 * threads. No byte of output is written before the whole input has been read.
 *
 * Contract: tone_map reads every row of p (opened by picstore_open, nothing read yet)
 * and writes every row of to (opened by tiffout_open, neither finished nor aborted
 * here). Returns 0, or −1 with a message naming the picture and the value in err; it
 * frees all it allocated either way. No state outlives the call.
 */
#ifndef RADPANO_TONEENGINE_H
#define RADPANO_TONEENGINE_H

#include "cli.h"
#include "colour.h"
#include "devtone_options.h"
#include "picstore.h"
#include "tiffout.h"

int tone_map(const dt_options *o, picture *p, const colour_space *cs, tiffout *to,
             char err[CLI_ERRLEN]);

#endif
