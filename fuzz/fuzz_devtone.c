/* fuzz_devtone — libFuzzer harness for devtone's library: its option parser
 * (devtone_parse_options) and its whole run (devtone_run) on a fuzzed picture, writing a
 * real TIFF into a private temporary folder.
 *
 * Input: argv tokens separated by '\n' (empty ones skipped, at most 64), a NUL, then the
 * picture (anything after a "\n--next--\n" is ignored, as the tools' common input format
 * has it). The picture is opened with fmemopen when the input is named "in.hdr", "-" or
 * not given (stdin); any other input name is a file that does not exist, so the run is
 * not made. The token "OUT" is replaced by an output path in the harness's temporary
 * folder (a run whose output is any other name is not made: devtone would create it).
 * Any claimed size runs: devtone's memory follows the rows actually read.
 * Checked besides "no crash, no sanitizer report, no leak":
 *   - a failing parse (other than -help) leaves a message;
 *   - after a successful run the TIFF exists and no other file (no temporary) is left;
 *   - after a failed one the message is set and nothing is left at all.
 */
#include "tone/tone.h"

#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define MAX_ARGS 64

static char outdir[64], outpath[96];

static void check(int ok, const char *what)
{
    if (!ok) {
        fprintf(stderr, "fuzz_devtone: property violated: %s\n", what);
        abort();
    }
}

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

/* argv from the tokens before the NUL (in `store`, which the caller frees); *pic, *len:
 * the picture after it (empty when there is no NUL). Returns argc. */
static int split_input(const uint8_t *data, size_t size, char *argv[MAX_ARGS + 2],
                       char **store, const uint8_t **pic, size_t *len)
{
    const uint8_t *nul = memchr(data, 0, size);
    size_t alen = nul ? (size_t)(nul - data) : size;
    *store = malloc(alen + 1);
    if (!*store) abort();
    memcpy(*store, data, alen);
    (*store)[alen] = '\0';
    int argc = 0;
    argv[argc++] = "devtone";
    char *save = NULL;
    for (char *t = strtok_r(*store, "\n", &save); t && argc <= MAX_ARGS;
         t = strtok_r(NULL, "\n", &save))
        argv[argc++] = !strcmp(t, "OUT") ? outpath : t;
    argv[argc] = NULL;
    *pic = nul ? nul + 1 : data + size;
    *len = (size_t)(data + size - *pic);
    static const char sep[] = "\n--next--\n";
    const uint8_t *next = memmem(*pic, *len, sep, sizeof sep - 1);
    if (next) *len = (size_t)(next - *pic);
    return argc;
}

/* One run of the library, as devtone's main would make it, and its traces on disk. */
static void run(const dt_options *o, int argc, char **argv, const uint8_t *pic, size_t len)
{
    /* fmemopen refuses size 0: an empty picture is /dev/null */
    FILE *in = len ? fmemopen((void *)pic, len, "rb") : fopen("/dev/null", "rb");
    if (!in) return;
    char err[ERRLEN] = "";
    int rc = devtone_run(o, in, o->in ? o->in : "stdin", argc, argv, err);
    fclose(in);
    int n = count_files();
    if (rc == 0 && n != 1) fprintf(stderr, "fuzz_devtone: success left %d files\n", n);
    check(rc != 0 || n == 1, "success leaves exactly the TIFF");
    if (rc != 0 && n != 0) fprintf(stderr, "fuzz_devtone: failure left %d files\n", n);
    check(rc == 0 || (n == 0 && err[0]), "failure leaves a message and nothing on disk");
    unlink(outpath);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!outdir[0]) {
        snprintf(outdir, sizeof outdir, "/tmp/fuzz_devtone.%d", (int)getpid());
        mkdir(outdir, 0700);
        snprintf(outpath, sizeof outpath, "%s/out.tif", outdir);
    }
    char *argv[MAX_ARGS + 2], *store;
    const uint8_t *pic;
    size_t len;
    int argc = split_input(data, size, argv, &store, &pic, &len);
    dt_options o;
    char err[ERRLEN] = "";
    int rc = devtone_parse_options(argc, argv, &o, err);
    check(rc >= 0 || err[0], "a usage error has a message");
    int readable = rc == 0 && (!o.in || !strcmp(o.in, "-") || !strcmp(o.in, "in.hdr"));
    if (readable && !strcmp(o.out, outpath)) run(&o, argc, argv, pic, len);
    free(store);
    return 0;
}
