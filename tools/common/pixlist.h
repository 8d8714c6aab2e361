/*
 * pixlist.h — reading a pixel list: text, one "row col" line per pixel of a width ×
 * height grid, strictly increasing row by row (rtrace's order). It is eqrays -list's
 * input and stage F's pass lists (aa.h).
 *
 * Contract: pixlist_next gives 1 and the next pixel, 0 at the end of the list, or −1
 * with a message in err naming the list, the line, its text and what is
 * wrong: not two numbers, text after them, outside the grid, not after the line before,
 * a read error. pixlist_done frees the line buffer; the FILE stays the caller's. The
 * struct holds all the state.
 */
#ifndef RADPANO_PIXLIST_H
#define RADPANO_PIXLIST_H

#include "common/errlen.h"

#include <stddef.h>
#include <stdio.h>

typedef struct {
    FILE *fp;
    const char *name;         /* the list's name, for messages */
    long width, height;       /* the grid */
    const char *item, *grid;  /* what a line and the grid are called ("pixel", "picture") */
    char *line;
    size_t cap;
    long lineno, prev;        /* lines read; the last pixel's index row·width + col */
} pixlist;

void pixlist_init(pixlist *l, FILE *fp, const char *name, long width, long height,
                  const char *item, const char *grid);
int  pixlist_next(pixlist *l, long *row, long *col, char err[ERRLEN]);
void pixlist_done(pixlist *l);

#endif
