/* tiffout.c — a TIFF written under no name and renamed onto the output when complete
 * (tiffout.h). */
#ifndef _GNU_SOURCE
#define _GNU_SOURCE  /* O_TMPFILE: an output file without a name until it is complete */
#endif
#include "pic/tiffout.h"

#include <errno.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static int open_unnamed(tiffout *t, const char *out)
{
    t->anon = -1;
#ifdef O_TMPFILE
    char dir[4096];
    const char *slash = strrchr(out, '/');
    if (!slash) {
        strcpy(dir, ".");
    } else if (slash == out) {
        strcpy(dir, "/");
    } else {
        size_t len = (size_t)(slash - out);
        if (len >= sizeof dir) return -1;
        memcpy(dir, out, len);
        dir[len] = '\0';
    }
    if (access("/proc/self/fd", X_OK) != 0) return -1;  /* linkat needs /proc */
    int fd = open(dir, O_TMPFILE | O_RDWR | O_CLOEXEC, 0666);
    if (fd < 0) return -1;
    t->fd = dup(fd);
    if (t->fd < 0) {
        close(fd);
        return -1;
    }
    t->anon = fd;
    return 0;
#else
    (void)out;
    return -1;
#endif
}

/* The file (unnamed, else a mkstemp name beside the output) and libtiff on it. */
static int create_file(tiffout *t, const char *out, char err[ERRLEN])
{
    int n = snprintf(t->tmp, sizeof t->tmp, "%s.tmpXXXXXX", out);
    if (n < 0 || (size_t)n >= sizeof t->tmp) {
        snprintf(err, ERRLEN, "output path too long (%d bytes)", n);
        return -1;
    }
    if (open_unnamed(t, out) < 0) {
        t->fd = mkstemp(t->tmp);
        if (t->fd < 0) {
            snprintf(err, ERRLEN, "cannot create a temporary file beside '%.200s': %s",
                     out, strerror(errno));
            return -1;
        }
    }
    t->tif = TIFFFdOpen(t->fd, t->anon >= 0 ? out : t->tmp, "w");
    if (!t->tif) {
        close(t->fd);
        if (t->anon >= 0) close(t->anon);
        else unlink(t->tmp);
        snprintf(err, ERRLEN, "libtiff cannot write '%.200s'", t->tmp);
        return -1;
    }
    return 0;
}

/* Every field, in the order devtone has always set them; 1 when libtiff took them all. */
static int set_fields(TIFF *tif, const tiffout_layout *l)
{
    /* TIFF orientation from the resolution line (rows are written in file order), as
     * normtiff sets it: [x major][scanlines reversed][pixels reversed], rgbe.h's sense */
    static const uint16_t orient[2][2][2] = {
        {{ORIENTATION_TOPLEFT, ORIENTATION_TOPRIGHT}, {ORIENTATION_BOTLEFT, ORIENTATION_BOTRIGHT}},
        {{ORIENTATION_LEFTTOP, ORIENTATION_LEFTBOT}, {ORIENTATION_RIGHTTOP, ORIENTATION_RIGHTBOT}},
    };
    uint16_t orientation = orient[l->xmajor][l->scan_neg][l->pix_neg];
    int spp = l->grey ? 1 : 3, bits = l->bits16 ? 16 : 8;
    /* strips of about 256 KiB: one write call each (libtiff's default, 8 KiB, makes a write
     * and a seek per row of a large picture) */
    size_t rowbytes = (size_t)l->w * spp * (bits / 8);
    uint32_t rps = rowbytes >= (256u << 10) ? 1 : (uint32_t)((256u << 10) / rowbytes);
    int ok = TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, (uint32_t)l->w) &&
             TIFFSetField(tif, TIFFTAG_IMAGELENGTH, (uint32_t)l->h) &&
             TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, (uint16_t)bits) &&
             TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, (uint16_t)spp) &&
             TIFFSetField(tif, TIFFTAG_PHOTOMETRIC,
                          l->grey ? PHOTOMETRIC_MINISBLACK : PHOTOMETRIC_RGB) &&
             TIFFSetField(tif, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG) &&
             TIFFSetField(tif, TIFFTAG_ORIENTATION, orientation) &&
             TIFFSetField(tif, TIFFTAG_COMPRESSION, l->lzw ? COMPRESSION_LZW : COMPRESSION_NONE) &&
             TIFFSetField(tif, TIFFTAG_XRESOLUTION, 72.0f) &&
             TIFFSetField(tif, TIFFTAG_YRESOLUTION, 72.0f) &&
             TIFFSetField(tif, TIFFTAG_RESOLUTIONUNIT, RESUNIT_INCH) &&
             TIFFSetField(tif, TIFFTAG_SOFTWARE, "radpano devtone") &&
             TIFFSetField(tif, TIFFTAG_IMAGEDESCRIPTION, l->description) &&
             TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, TIFFDefaultStripSize(tif, rps));
    if (ok && l->prims) {
        float prim[6], white[2];
        for (int k = 0; k < 6; k++) prim[k] = (float)l->prims[k];
        white[0] = (float)l->prims[6];
        white[1] = (float)l->prims[7];
        ok = TIFFSetField(tif, TIFFTAG_PRIMARYCHROMATICITIES, prim) &&
             TIFFSetField(tif, TIFFTAG_WHITEPOINT, white);
    }
    if (l->lzw && ok && !l->bits16) ok = TIFFSetField(tif, TIFFTAG_PREDICTOR, PREDICTOR_NONE);
    return ok && TIFFScanlineSize(tif) == (tmsize_t)l->w * spp * (bits / 8);
}

int tiffout_open(tiffout *t, const char *out, const tiffout_layout *l, char err[ERRLEN])
{
    t->out = out;
    if (create_file(t, out, err) < 0) return -1;
    if (!set_fields(t->tif, l)) {
        tiffout_abort(t);
        snprintf(err, ERRLEN, "libtiff refused the TIFF fields for '%.200s'", out);
        return -1;
    }
    return 0;
}

int tiffout_row(tiffout *t, void *row, int y, char err[ERRLEN])
{
    if (TIFFWriteScanline(t->tif, row, (uint32_t)y, 0) < 0) {
        snprintf(err, ERRLEN, "cannot write row %d of '%.200s'", y, t->tmp);
        return -1;
    }
    return 0;
}

/* Gives the complete unnamed file a (temporary) name beside the output. */
static int link_unnamed(tiffout *t, char err[ERRLEN])
{
    char proc[64];
    snprintf(proc, sizeof proc, "/proc/self/fd/%d", t->anon);
    int linked = -1;
    for (int k = 0; k < 100 && linked < 0; k++) {
        snprintf(t->tmp, sizeof t->tmp, "%s.tmp%ld.%d", t->out, (long)getpid(), k);
        linked = linkat(AT_FDCWD, proc, AT_FDCWD, t->tmp, AT_SYMLINK_FOLLOW);
        if (linked < 0 && errno != EEXIST) break;
    }
    int e = errno;
    close(t->anon);
    t->anon = -1;
    if (linked < 0) {
        snprintf(err, ERRLEN, "cannot name the output file '%.200s': %s", t->tmp,
                 strerror(e));
        return -1;
    }
    return 0;
}

int tiffout_finish(tiffout *t, char err[ERRLEN])
{
    TIFFClose(t->tif);  /* closes the descriptor too */
    t->tif = NULL;
    if (t->anon >= 0 && link_unnamed(t, err) < 0) return -1;
    if (rename(t->tmp, t->out) < 0) {
        snprintf(err, ERRLEN, "cannot rename '%.200s' to '%.200s': %s", t->tmp, t->out,
                 strerror(errno));
        unlink(t->tmp);
        return -1;
    }
    return 0;
}

void tiffout_abort(tiffout *t)
{
    if (t->tif) TIFFClose(t->tif);
    t->tif = NULL;
    if (t->anon >= 0) close(t->anon);  /* the unnamed file goes with its last descriptor */
    else unlink(t->tmp);
    t->anon = -1;
}
