/* fuzz_gaussfilt — libFuzzer harness for gaussfilt: its option parser and its whole run
 * on a fuzzed picture.
 *
 * Input: argv tokens separated by '\n', a NUL, then the picture (opened by the name
 * "in.hdr", or stdin when no file is named; see toolmain.h). parse_options must fail
 * with a message or succeed; then, if the requested output is small enough to make a
 * unit fast (sizes and radius bounded below), gaussfilt's main runs: any exit status is
 * fine, a crash or sanitizer report is a finding. Output goes to /dev/null.
 */
#include "toolmain.h"
#include "../tools/rgbe.c"
#include "../tools/gaussfilt.c"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    int argc = fuzz_split(data, size, "gaussfilt");
    options o;
    char err[RGBE_ERRLEN];
    err[0] = '\0';
    int rc = parse_options(argc, fuzz_argv, &o, err);
    if (rc < 0 && !err[0]) abort();
    /* keep a unit cheap: at most 1024 output columns/rows asked outright, divisors that
     * at most enlarge 16x, radii up to 64 */
    if (rc == 0 && o.xabs <= 1024 && o.yabs <= 1024 && (o.xabs || o.xdiv >= 1.0 / 16) &&
        (o.yabs || o.ydiv >= 1.0 / 16) && o.rad <= 64)
        (void)fuzz_run_main(argc);
    fuzz_end();
    return 0;
}
