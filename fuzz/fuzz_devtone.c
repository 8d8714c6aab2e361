/* fuzz_devtone — libFuzzer harness for devtone: its option parser and its whole run on a
 * fuzzed picture, writing a real TIFF into a private temporary folder.
 *
 * Input: argv tokens separated by '\n', a NUL, then the picture, opened by the name
 * "in.hdr" (or "-" for stdin); the token "OUT" is replaced by an output path in the
 * harness's temporary folder (a run whose output is any other name is not made: devtone
 * would create it). Any claimed size runs: devtone's memory follows the rows actually
 * read (finding F4, fixed).
 * After a successful run the TIFF must exist and no temporary file may be left; after
 * a failed one neither may exist.
 */
#include "toolmain.h"
#include "../tools/rgbe.c"
#include "../tools/cli.c"
#include "../tools/devtone.c"

#include <dirent.h>
#include <sys/stat.h>

static char outdir[64], outpath[96];

static int count_files(void)
{
    DIR *d = opendir(outdir);
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)))
        if (e->d_name[0] != '.') n++;
    closedir(d);
    return n;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!outdir[0]) {
        snprintf(outdir, sizeof outdir, "/tmp/fuzz_devtone.%d", (int)getpid());
        mkdir(outdir, 0700);
        snprintf(outpath, sizeof outpath, "%s/out.tif", outdir);
    }
    int argc = fuzz_split(data, size, "devtone");
    for (int i = 1; i < argc; i++)
        if (!strcmp(fuzz_argv[i], "OUT")) fuzz_argv[i] = outpath;
    options o;
    errbuf e;
    e.msg[0] = '\0';
    int help = 0;
    for (int i = 1; i < argc; i++)
        if (!strcmp(fuzz_argv[i], "-help") || !strcmp(fuzz_argv[i], "--help")) help = 1;
    int rc = help ? -1 : parse_options(argc, fuzz_argv, &o, &e);
    if (!help && rc < 0 && !e.msg[0]) abort();
    if (rc == 0 && !strcmp(o.out, outpath)) {
        int status = fuzz_run_main(argc);
        int n = count_files();
        if (status == 0 && n != 1) {
            fprintf(stderr, "fuzz_devtone: success left %d files (want the TIFF only)\n", n);
            abort();
        }
        if (status != 0 && n != 0) {
            fprintf(stderr, "fuzz_devtone: exit %d left %d files behind\n", status, n);
            abort();
        }
        unlink(outpath);
    }
    fuzz_end();
    return 0;
}
