/*
 * picdump.h — a Radiance picture read by the RGBE library and written again in one of
 * rgbecat's four forms (rgbecat is the library's test driver and a validator):
 *
 *   picdump_copy        the picture again: header kept, command line added, RLE (or flat)
 *                       scanlines; every row is read before anything is written, in a
 *                       buffer that grows with the rows read (a header's claim allocates
 *                       nothing), so a bad input never leaves a partial picture
 *   picdump_text        each pixel's decoded R G B as text (%.9g), one pixel a line
 *   picdump_info        "width height exposure xyze has_primaries [primaries] standard",
 *                       after reading every scanline
 *   picdump_from_floats the reverse: W·H binary float RGB triples (rows top to bottom)
 *                       from a stream, written as a picture
 *
 * Contract: each returns 0, or −1 with a message in err naming the input and the place;
 * nothing here prints to stderr or exits; what it allocated is freed on every path. The
 * reader r is open (rgbe_open) and stays the caller's to close.
 */
#ifndef RADPANO_PICDUMP_H
#define RADPANO_PICDUMP_H

#include <stdio.h>

#include "pic/rgbe.h"

int picdump_copy(rgbe_reader *r, int flat, FILE *out, int argc, char *const argv[],
                 char err[ERRLEN]);
int picdump_text(rgbe_reader *r, FILE *out, char err[ERRLEN]);
int picdump_info(rgbe_reader *r, FILE *out, char err[ERRLEN]);
int picdump_from_floats(FILE *in, long w, long h, int flat, FILE *out, int argc,
                        char *const argv[], char err[ERRLEN]);

#endif
