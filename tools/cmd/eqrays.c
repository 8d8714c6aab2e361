/* eqrays — stereo (or mono) 360° equirectangular rays for rtrace.
 *
 *   eqrays -x W -y H [-m] [-vp X Y Z] [-az A] [-ipd D] [-ex D] [-ez D] [-j P] [-seed S]
 *          [-rows Y0 Y1] [-pole A0 A1] [-list FILE] [-fa | -ff | -fd] [-compat]
 *
 * One ray per pixel, in rtrace's pixel order (rows top to bottom, columns left to
 * right), each ray "xorg yorg zorg xdir ydir zdir": text (-fa, %.9g tab-separated, one
 * ray a line, as rcalc prints), or binary native floats (-ff, the default) or doubles
 * (-fd) for rtrace's float / double ray input (`rtrace -ffc` / `-fdc`: the first letter
 * after -f is the input format). A ray stream has no header, so no command line is
 * recorded in it.
 *
 * Geometry (docs/DESIGN.md §D, view360stereo.cal's conventions): Z up, the image
 * centre faces +X, the seam is at −X; azimuth az = 2π·px/W with px = (W−1)/2 − col;
 * direction d = (cos az·cos alt, sin az·cos alt, sin alt). -az A turns the panorama
 * about Z: the centre column faces azimuth A degrees (counter-clockwise from +X seen from
 * above), az = 2π·px/W + A·π/180, in -compat too (the cal path's `AZ0:A*PI/180` added to
 * its azimuth, the same double operations). Stereo pictures are
 * over-under, left eye on top; each half is a full −90…+90° panorama. The eye sits at
 * origin = vp + EX·d + EY·(−sin az, cos az, 0) + EZ·(−cos az·sin alt, −sin az·sin alt,
 * cos alt), EY = +IPD/2 for the left eye, −IPD/2 for the right one.
 *
 * Default mode (radpano's): rows 0…H/2−1 are the left eye, rows H/2…H−1 the right eye;
 * in each eye's band of h rows, py = h − ½ − (row within band) + jitter and
 * alt = (py/h − ½)·π. Jitter is a uniform box of width P pixels around the pixel
 * centre (rpict's -pj meaning); a sample jittered beyond a pole is reflected back into
 * its own band at the same azimuth (never to the other pole, never into the other eye);
 * azimuth jitter simply wraps around the seam. The jitter of pixel (row, col) is a hash
 * of (seed, row, col): any split into -rows tiles gives exactly the whole picture's rays.
 * -pole A0 A1 fades the eye offset EY smoothly (smoothstep) from full at |latitude|
 * ≤ A0° to 0 at ≥ A1°.
 *
 * -compat: exactly `cnt H W | rcalc -f view360stereo.cal -e "XD:W;YD:H;X:..;..."`
 * (its arithmetic, operation by operation, including its defect: row H/2 is rendered
 * from the left eye, since the cal tests row − H/2 > 0); with -j P the paper's jitter
 * (cal/view360stereo_jitter.cal with J = P/2; P = 1.2 is the paper's ±0.6): px and py
 * get J·(1 − 2·rand(3.5381·recno + 17.385)) and J·(1 − 2·rand(−1.568·recno + 4.2874))
 * with rcalc's chaotic rand() and recno = row·W + col + 1, and py still passes through
 * frac(), so the first rows of each half can wrap to the opposite pole. -compat -pole A0
 * A1 is that path with its EY multiplied by the same fade of its own altitude (the cal's
 * EY redefined by -e, as radpano's workflow does). -m -compat is
 * cal/view360mono.cal (alt = (py/H − ½)·π, no frac, no IPD).
 *
 * -list FILE: only the pixels FILE lists, one "row col" a line, strictly increasing in
 * rtrace's order (row by row, left to right), each ray the very ray (the same bits) that
 * pixel gets in the whole picture with the same options; with -rows, only the listed
 * pixels of those rows (tiles of one list concatenate to exactly the whole list's rays).
 * Stage F traces a listed subset of stage D's rays this way.
 *
 * The work is the library's (tools/rays/, eqray.h); this file is the command. Exit
 * status (cli.h): 0; 2 for a usage error (`eqrays: message` and the usage on stderr,
 * before anything is written); 1 for a runtime error (a write error). -help / --help
 * print the usage on stdout.
 */
#include "cli/cli.h"
#include "rays/eqray.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

static int parse(int argc, char **argv, void *o, char err[ERRLEN])
{
    return eqray_parse_options(argc, argv, o, err);
}

/* The rays on stdout, through a 64 KiB buffer. */
static int run(void *o, int argc, char **argv, char err[ERRLEN])
{
    static char obuf[1 << 16];
    const eqray_options *eo = o;
    (void)argc, (void)argv;  /* a ray stream has no header to record them in */
    setvbuf(stdout, obuf, _IOFBF, sizeof obuf);
    if (!eo->list) return eqray_write(eo, stdout, "stdout", err);
    FILE *list = fopen(eo->list, "r");
    if (!list) {
        snprintf(err, ERRLEN, "cannot open -list '%.300s': %s", eo->list, strerror(errno));
        return -1;
    }
    int rc = eqray_write_list(eo, list, eo->list, stdout, "stdout", err);
    fclose(list);
    return rc;
}

int main(int argc, char **argv)
{
    static const cli_command eqrays = {&eqray_spec, parse, run};
    eqray_options o;
    return cli_main(&eqrays, &o, argc, argv);
}
