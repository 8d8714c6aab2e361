/* fuzz_hdrstack — libFuzzer harness for hdrstack's library: the stacking of fuzzed tiles.
 *
 * Input (fuzzinput.h): argv tokens separated by '\n', a NUL, then up to 8 tiles separated
 * by "\n--next--\n", opened by the names in0.hdr … in7.hdr (in.hdr is the first; "-" is
 * stdin, the first piece, once; any other name is a missing file). The arguments are
 * taken as hdrstack's main takes them (no tiles or an option: a usage error, nothing
 * run); then tilestack_run stacks the tiles onto /dev/null. Success or a failure with a
 * message are both fine; a crash, a leak, a stream left open or a sanitizer report is a
 * finding.
 */
#include "fuzzinput.h"

#include "pic/tilestack.h"

typedef struct {
    const fuzz_input *in;
    int stdin_used, open;  /* streams open now */
} tiles;

static FILE *open_tile(const char *path, void *ctx)
{
    tiles *t = ctx;
    int k = fuzz_piece_index(t->in, path);
    if (!strcmp(path, "-")) {
        if (t->stdin_used) return NULL;
        t->stdin_used = 1;
        k = 0;
    } else if (k < 0) {
        return NULL;
    }
    FILE *fp = fuzz_piece_open(t->in, k);
    if (fp) t->open++;
    return fp;
}

static void close_tile(FILE *fp, void *ctx)
{
    tiles *t = ctx;
    t->open--;
    fclose(fp);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_input in;
    if (!fuzz_input_split(&in, data, size, "hdrstack")) return 0;
    char **argv = in.argv;
    if (in.argc >= 2 && !(argv[1][0] == '-' && argv[1][1])) {
        tiles t = {&in, 0, 0};
        const tilestack_files files = {open_tile, close_tile, &t};
        char err[ERRLEN] = "";
        FILE *out = fuzz_devnull();
        if (!out) abort();
        fuzz_said_why(tilestack_run(in.argc - 1, argv + 1, &files, out,
                                    getenv("SOURCE_DATE_EPOCH"), in.argc, argv, err), err);
        if (t.open != 0) abort();  /* every stream opened is closed */
    }
    fuzz_input_free(&in);
    return 0;
}
