/* eq2fish — an over-under stereo equirectangular panorama resampled into a 180-degree
 * angular fisheye (Radiance's -vta -vh 180 -vv 180), for a glare evaluation (evalglare).
 *
 *   eq2fish [-eye left|right|mean] [-az AZ] [-el EL] [-azimuth A] [-res N] [-ss S]
 *           [-vp X Y Z] [pano.hdr | -] > fish.hdr
 *
 * The panorama is radpano's (docs/DESIGN.md §D): RGBE or XYZE, "-Y H +X W" with W = H,
 * the left eye's W × W/2 on top and the right eye's below, each a whole −90…+90°
 * equirectangular picture whose centre column faces azimuth A (-azimuth, degrees
 * counter-clockwise from +X, Z up). -eye picks the half; -eye mean averages the two at
 * each direction (the same pixel of each half).
 *
 * The fisheye (fisheye.h gives the formulas) is N × N (-res, 800), looking along
 * D = (cos EL cos AZ, cos EL sin AZ, sin EL), its image up toward +Z; within 1e-6
 * degrees of straight up or down (|EL| = 90) toward +X instead, and its VIEW= says
 * -vu 1 0 0 then. The view is Radiance's angular fisheye exactly: the angle from D is
 * proportional to the distance from the centre, 90° at the circle's edge; a pixel whose
 * centre lies outside the circle is black.
 *
 * Luminance is conserved: each pixel holds the mean radiance over its own solid angle,
 * estimated from S × S stratified subsamples (-ss; by default max(3, ceil(W/N)), so
 * that their spacing at the centre, (π/N)/S, is at most half an input pixel, π/W), each
 * the value of the panorama cell its direction falls in and weighted by sin θ/θ, the
 * angular fisheye's solid angle per unit image area; subsamples beyond the circle do not
 * count. The hemisphere's flux Σ L·Ω is therefore kept to the supersampling's resolution
 * (tests/test_eq2fish.py: a disc of 2° radius in a 1024² panorama within 0.2 % at the
 * defaults, 1.2 % with S = 2).
 * The output is true radiance: the input divided by its EXPOSURE product, no EXPOSURE
 * line. Its header keeps the input's other lines (less VIEW and PIXASPECT), adds this
 * command line and VIEW= -vta -vp X Y Z -vd Dx Dy Dz -vu 0 0 1 -vh 180 -vv 180 (-vp only
 * recorded: the panorama's viewpoint), and the picture is run-length encoded.
 *
 * Memory: the eye's half as float RGB, rows allocated as they arrive; every scanline is
 * read and checked before the first byte goes to stdout, so a bad input leaves no
 * output. The work is the library's (tools/rays/fisheye.h); this file is the command.
 * Exit status (cli.h): 0; 2 for a usage error (`eq2fish: message`, then the usage, on
 * stderr); 1 for a runtime error (`eq2fish: message`, naming the file and what is
 * wrong). -help / --help print the usage on stdout. No input file, or -, reads stdin
 * (never a terminal).
 */
#include "cli/cli.h"
#include "rays/fisheye.h"

#include <stdio.h>
#include <string.h>
#include <unistd.h>

static int parse(int argc, char **argv, void *o, char err[ERRLEN])
{
    return fish_parse_options(argc, argv, o, err);
}

/* The panorama read whole and checked, then the fisheye onto stdout. */
static int run(void *opts, int argc, char **argv, char err[ERRLEN])
{
    const fish_options *o = opts;
    if ((!o->input || !strcmp(o->input, "-")) && isatty(STDIN_FILENO)) {
        snprintf(err, ERRLEN, "no input panorama: name one, or pipe it into stdin");
        return CLI_RUN_USAGE;
    }
    FILE *in = cli_open_input(o->input, err);
    if (!in) return -1;
    fish_pano p;
    int rc = fish_read_pano(&p, in, cli_input_name(o->input), o->eye, err);
    cli_close_input(in);
    if (rc == 0) rc = fish_render(o, &p, stdout, argc, argv, err);
    fish_pano_free(&p);
    return rc;
}

int main(int argc, char **argv)
{
    static const cli_command eq2fish = {&fish_spec, parse, run};
    fish_options o;
    return cli_main(&eq2fish, &o, argc, argv);
}
