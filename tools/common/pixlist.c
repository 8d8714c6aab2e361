/* pixlist.c — reading a pixel list (pixlist.h). */
#include "common/pixlist.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>

void pixlist_init(pixlist *l, FILE *fp, const char *name, long width, long height,
                  const char *item, const char *grid)
{
    *l = (pixlist){fp, name, width, height, item, grid, NULL, 0, 0, -1};
}

/* One "row col" line: 0, or −1 with the reason in why (NULL: outside the grid). */
static int parse(const pixlist *l, long *row, long *col, const char **why)
{
    char *end;
    errno = 0;
    long r = strtol(l->line, &end, 10);
    const char *p = end;
    long c = strtol(p, &end, 10);
    if (errno || end == p || p == l->line) {
        *why = "expected \"row col\"";
        return -1;
    }
    while (*end == ' ' || *end == '\t' || *end == '\r' || *end == '\n') end++;
    if (*end) {
        *why = "extra text after \"row col\"";
        return -1;
    }
    if (r < 0 || r >= l->height || c < 0 || c >= l->width) {
        *why = NULL;
        return -1;
    }
    *row = r;
    *col = c;
    return 0;
}

int pixlist_next(pixlist *l, long *row, long *col, char err[ERRLEN])
{
    errno = 0;
    if (getline(&l->line, &l->cap, l->fp) < 0) {
        if (!ferror(l->fp)) return 0;
        snprintf(err, ERRLEN, "read error on %s after line %ld: %s", l->name, l->lineno,
                 strerror(errno));
        return -1;
    }
    l->lineno++;
    const char *why;
    if (parse(l, row, col, &why) < 0) {
        l->line[strcspn(l->line, "\r\n")] = 0;
        if (why)
            snprintf(err, ERRLEN, "%s line %ld '%.60s': %s", l->name, l->lineno, l->line,
                     why);
        else
            snprintf(err, ERRLEN, "%s line %ld '%.60s': outside the %ld x %ld %s", l->name,
                     l->lineno, l->line, l->width, l->height, l->grid);
        return -1;
    }
    long idx = *row * l->width + *col;  /* < 2^40: the grids are bounded far below */
    if (idx <= l->prev) {
        snprintf(err, ERRLEN, "%s line %ld: %s %ld %ld is not after the line before (a list "
                 "runs strictly in rtrace's order, row by row)", l->name, l->lineno, l->item,
                 *row, *col);
        return -1;
    }
    l->prev = idx;
    return 1;
}

void pixlist_done(pixlist *l)
{
    free(l->line);
    l->line = NULL;
    l->cap = 0;
}
