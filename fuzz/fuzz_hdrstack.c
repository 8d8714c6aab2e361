/* fuzz_hdrstack — libFuzzer harness for hdrstack: its argument handling and its run on
 * fuzzed tiles.
 *
 * Input: argv tokens separated by '\n', a NUL, then up to 8 tiles separated by
 * "\n--next--\n", opened by the names in0.hdr … in7.hdr (see toolmain.h). hdrstack's
 * main runs; any exit status is fine, a crash or sanitizer report is a finding.
 */
#include "toolmain.h"
#include "../tools/rgbe.c"
#include "../tools/cli.c"
#include "../tools/hdrstack.c"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    int argc = fuzz_split(data, size, "hdrstack");
    (void)fuzz_run_main(argc);
    fuzz_end();
    return 0;
}
