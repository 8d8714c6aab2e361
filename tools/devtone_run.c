/* devtone_run.c — devtone's run on an open picture (devtone_run.h). */
#include "devtone_run.h"

#include "colour.h"
#include "picstore.h"
#include "rgbe.h"
#include "tiffout.h"
#include "toneengine.h"

#include <string.h>

/* The picture against the options: its primaries, and -stack's panels. */
static int check_picture(const dt_options *o, const picture *p, char err[CLI_ERRLEN])
{
    if (!p->xyze && colour_check_primaries(p->prims, "input PRIMARIES", err) < 0) return -1;
    int vn = p->xmajor ? p->w : p->h;
    if (o->weight && vn % o->stack) {
        snprintf(err, CLI_ERRLEN, "-stack %d: the picture's %d rows do not split into %d "
                 "panels", o->stack, vn, o->stack);
        return -1;
    }
    return 0;
}

/* The TIFF, mapped from the open picture, under the output's name only when complete. */
static int write_tiff(const dt_options *o, picture *p, const colour_space *cs,
                      const char *description, char err[CLI_ERRLEN])
{
    tiffout_layout l;
    memset(&l, 0, sizeof l);
    l.w = p->w;
    l.h = p->h;
    l.grey = o->bw;
    l.bits16 = o->bits16;
    l.lzw = o->lzw;
    l.xmajor = p->xmajor;
    l.scan_neg = p->scan_neg;
    l.pix_neg = p->pix_neg;
    l.prims = o->has_prims ? o->prims : NULL;
    l.description = description;
    tiffout to;
    if (tiffout_open(&to, o->out, &l, err) < 0) return -1;
    if (tone_map(o, p, cs, &to, err) < 0) {
        tiffout_abort(&to);
        return -1;
    }
    return tiffout_finish(&to, err);
}

int devtone_run(const dt_options *o, FILE *in, const char *name, int argc,
                char *const argv[], char err[CLI_ERRLEN])
{
    picture p;
    colour_space cs;
    int rc = picstore_open(&p, in, name, err);
    if (rc == 0) rc = check_picture(o, &p, err);
    if (rc == 0)
        rc = colour_setup(&cs, p.prims, p.xyze, o->has_prims ? o->prims : COLOUR_STD_PRIMS,
                          o->bw, err);
    if (rc < 0) {
        picstore_close(&p);
        return -1;
    }
    /* the command line, for the TIFF's ImageDescription */
    rgbe_header args;
    memset(&args, 0, sizeof args);
    if (rgbe_header_add_args(&args, argc, argv) < 0) {
        snprintf(err, CLI_ERRLEN, "out of memory for the command line");
        rc = -1;
    } else {
        if (args.len) args.text[args.len - 1] = '\0';
        rc = write_tiff(o, &p, &cs, args.text ? args.text : "devtone", err);
    }
    rgbe_header_free(&args);
    picstore_close(&p);
    return rc;
}
