/*
 * filter_run.c — gf_filter (filter.h): the input opened as a source (filter_io.h) and
 * handed to the mode the options ask for (filter_exact.c or filter_compat.c). The
 * dispatcher has this file to itself so that the streams (filter_io.c) and the modes,
 * which use them, do not call each other.
 */
#include "filter/filter_io.h"

int gf_filter(const gf_options *o, FILE *in, const char *name, FILE *out, int argc,
              char *const argv[], char err[ERRLEN])
{
    gf_source s;
    if (gf_source_open(&s, in, name, err) < 0) return -1;
    int rc = o->compat ? gf_run_compat(o, &s, out, argc, argv, err)
                       : gf_run_exact(o, &s, out, argc, argv, err);
    gf_source_close(&s);
    return rc;
}
