/*
 * fisheye_options.c — eq2fish's command line (fisheye.h): the option table, then the
 * operand (at most one input picture).
 *
 * The options are declared once, in the table below (cli.h: name, value, range, default,
 * help), which the usage is printed from. fish_parse_options returns 0, 1 for -help /
 * --help, or −1 with a message naming the option and its bad value; it prints nothing
 * and never exits.
 */
#include "rays/fisheye.h"

#include "cli/cli.h"

#include <stddef.h>
#include <stdio.h>

#define AT(field) offsetof(fish_options, field)

static const cli_option table[] = {
    {.name = "-eye", .meta = "left|right|mean", .kind = CLI_CHOICE, .at = AT(eye),
     .choices = "left|right|mean", .def = FISH_LEFT,
     .help = "the top half (left eye), the bottom half (right eye), or the\n"
             "two averaged at each direction (the cyclopean view)"},
    {.name = "-az", .meta = "AZ", .kind = CLI_REAL, .at = AT(az_deg), .lo = -360, .hi = 360,
     .flags = CLI_GE | CLI_LE, .def = 0,
     .help = "the view direction's azimuth, degrees counter-clockwise from +X"},
    {.name = "-el", .meta = "EL", .kind = CLI_REAL, .at = AT(el_deg), .lo = -90, .hi = 90,
     .flags = CLI_GE | CLI_LE, .def = 0,
     .help = "its elevation above the horizon, degrees; within 1e-6 of +-90\n"
             "(straight up or down) the image's up is +X (VIEW= -vu 1 0 0),\n"
             "otherwise +Z (-vu 0 0 1)"},
    {.name = "-azimuth", .meta = "A", .kind = CLI_REAL, .at = AT(azimuth_deg), .lo = -360,
     .hi = 360, .flags = CLI_GE | CLI_LE, .def = 0,
     .help = "the panorama's centre column faces azimuth A degrees (eqrays -az A)"},
    {.name = "-res", .meta = "N", .kind = CLI_INT, .at = AT(res), .lo = FISH_MIN_RES,
     .hi = FISH_MAX_RES, .def = 800, .help = "the fisheye is N x N pixels"},
    {.name = "-ss", .meta = "S", .kind = CLI_INT, .at = AT(ss), .lo = 1, .hi = FISH_MAX_SS,
     .flags = CLI_NODEF | CLI_MARK, .mark = AT(ss_set),
     .help = "S x S stratified subsamples per output pixel (default\n"
             "max(3, ceil(W/N)): their spacing at the centre at most half an\n"
             "input pixel, and at least 3 x 3)"},
    {.name = "-vp", .meta = "X Y Z", .kind = CLI_REAL, .at = AT(vp), .n = 3, .def = 0,
     .help = "the panorama's viewpoint, only recorded in VIEW="},
    {.name = NULL}};

const cli_spec fish_spec = {
    .prog = "eq2fish",
    .synopsis =
        "usage: eq2fish [-eye left|right|mean] [-az AZ] [-el EL] [-azimuth A] [-res N]\n"
        "               [-ss S] [-vp X Y Z] [pano.hdr | -] > fish.hdr\n"
        "       eq2fish -help\n"
        "Resamples an over-under stereo equirectangular panorama (RGBE, -Y H +X W with\n"
        "W = H: each eye W x W/2, the left eye on top, its centre column facing -azimuth)\n"
        "into a 180-degree angular fisheye looking at azimuth AZ, elevation EL: Radiance's\n"
        "-vta -vh 180 -vv 180, for evalglare.\n",
    .options = table,
    .epilog =
        "Each fisheye pixel is the solid-angle-weighted mean of its S x S subsamples, each\n"
        "the radiance of the panorama pixel whose cell it falls in, weighted by sin(t)/t\n"
        "(t its angle from the view direction: the angular fisheye's solid angle per unit\n"
        "image area); subsamples beyond the circle do not count. So each pixel holds the\n"
        "mean radiance over its own solid angle, and the hemisphere's flux sum(L * Omega)\n"
        "is conserved to the supersampling's resolution. Pixels whose centre lies outside\n"
        "the circle (more than 90 degrees from the view direction) are black (0 0 0).\n"
        "Output: true radiance (the input divided by its EXPOSURE product; no EXPOSURE\n"
        "line), run-length encoded; the header keeps the input's other lines and adds this\n"
        "command line and VIEW= -vta -vp X Y Z -vd Dx Dy Dz -vu 0 0 1 -vh 180 -vv 180.\n"
        "Memory: the eye's half as float RGB (12 bytes a pixel); every scanline is read and\n"
        "checked before anything is written. No input file, or -: stdin.\n",
    .size = sizeof(fish_options),
    .operands = CLI_OPERANDS,
};

int fish_parse_options(int argc, char *const argv[], fish_options *o, char err[ERRLEN])
{
    int i, rc = cli_parse(&fish_spec, argc, argv, o, &i, err);
    if (rc) return rc;
    if (argc - i > 1) {
        snprintf(err, ERRLEN, "more than one input file ('%.200s', '%.200s')", argv[i],
                 argv[i + 1]);
        return -1;
    }
    o->input = i < argc ? argv[i] : NULL;
    return 0;
}
