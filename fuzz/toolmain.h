/* toolmain.h — run a radpano tool's main() (or its static parser) inside a libFuzzer
 * harness, in-process, many times.
 *
 * A harness includes this header, then the RGBE library's and the tool's .c files, in
 * one translation unit, so it can call the tool's static functions (parse_options) as
 * well as its main, renamed tool_main. Three things a tool does once per process are
 * redirected while they are compiled:
 *   exit()           only die() and -help call it: a longjmp back to fuzz_run_main, so
 *                    an error exit is an ordinary outcome, not the end of the fuzzer;
 *   malloc & co.     the tool's and the library's allocations are tracked, and those an
 *                    error exit leaves behind are freed after the run (no leak noise, no
 *                    memory growth over millions of runs; ASan still sees every access);
 *   fopen / stdin    the picture part of the fuzz input, from memory (fmemopen): the
 *   / stdout         names "in.hdr", "in1.hdr" … open the input's pieces; any other name
 *                    fails with ENOENT, so nothing on disk is read; stdout is /dev/null.
 * The harness builds argv from the input (see fuzz_split); nothing here forks, so the
 * fuzzer's coverage counters see the tool's code.
 */
#ifndef RADPANO_TOOLMAIN_H
#define RADPANO_TOOLMAIN_H

#include <errno.h>
#include <setjmp.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---------------------------------------------------------------- exit */
static jmp_buf fuzz_jmp;
static int fuzz_jmp_armed;
static _Noreturn void fuzz_exit(int code)
{
    if (fuzz_jmp_armed) longjmp(fuzz_jmp, code == 0 ? 256 : code);
    abort();
}

/* ---------------------------------------------------------------- memory */
typedef struct fuzz_blk {
    struct fuzz_blk *prev, *next;
    size_t size;
    size_t pad;          /* header of 32 bytes keeps the user block 16-aligned */
} fuzz_blk;
static fuzz_blk fuzz_live = {&fuzz_live, &fuzz_live, 0, 0};

static void *fuzz_malloc(size_t n)
{
    if (n > SIZE_MAX - sizeof(fuzz_blk)) return NULL;
    fuzz_blk *b = malloc(sizeof *b + n);
    if (!b) return NULL;
    b->size = n;
    b->next = fuzz_live.next;
    b->prev = &fuzz_live;
    fuzz_live.next->prev = b;
    fuzz_live.next = b;
    return b + 1;
}
static void fuzz_free(void *p)
{
    if (!p) return;
    fuzz_blk *b = (fuzz_blk *)p - 1;
    b->prev->next = b->next;
    b->next->prev = b->prev;
    free(b);
}
static void *fuzz_calloc(size_t n, size_t m)
{
    if (m && n > SIZE_MAX / m) return NULL;
    void *p = fuzz_malloc(n * m);
    if (p) memset(p, 0, n * m);
    return p;
}
static void *fuzz_realloc(void *p, size_t n)
{
    if (!p) return fuzz_malloc(n);
    fuzz_blk *b = (fuzz_blk *)p - 1;
    void *q = fuzz_malloc(n);
    if (!q) return NULL;
    memcpy(q, p, b->size < n ? b->size : n);
    fuzz_free(p);
    return q;
}
static void fuzz_free_all(void)
{
    while (fuzz_live.next != &fuzz_live) fuzz_free(fuzz_live.next + 1);
}

/* ---------------------------------------------------------------- files */
#define FUZZ_MAX_PIECES 8
#define FUZZ_MAX_FILES 80   /* > FUZZ_MAX_ARGS + stdin: every open is tracked */
static const uint8_t *fuzz_piece[FUZZ_MAX_PIECES];
static size_t fuzz_piece_len[FUZZ_MAX_PIECES];
static int fuzz_npieces;
static FILE *fuzz_open_files[FUZZ_MAX_FILES];
static int fuzz_nopen;
static FILE *fuzz_devnull;
static FILE *fuzz_stdin_fp;

static FILE *fuzz_track(FILE *fp)
{
    if (fp && fuzz_nopen >= FUZZ_MAX_FILES) {  /* never leave a stream untracked */
        fclose(fp);
        errno = EMFILE;
        return NULL;
    }
    if (fp) fuzz_open_files[fuzz_nopen++] = fp;
    return fp;
}
static FILE *fuzz_mem(int k)
{
    /* fmemopen refuses size 0: an empty piece is /dev/null opened for reading */
    if (fuzz_piece_len[k] == 0) return fuzz_track(fopen("/dev/null", "rb"));
    return fuzz_track(fmemopen((void *)fuzz_piece[k], fuzz_piece_len[k], "rb"));
}
static FILE *fuzz_fopen(const char *path, const char *mode)
{
    (void)mode;
    int k = -1;
    if (!strcmp(path, "in.hdr")) k = 0;
    else if (!strncmp(path, "in", 2) && path[2] >= '0' && path[2] < '0' + FUZZ_MAX_PIECES &&
             !strcmp(path + 3, ".hdr"))
        k = path[2] - '0';
    if (k < 0 || k >= fuzz_npieces) {
        errno = ENOENT;
        return NULL;
    }
    return fuzz_mem(k);
}
static int fuzz_fclose(FILE *fp)
{
    for (int i = 0; i < fuzz_nopen; i++)
        if (fuzz_open_files[i] == fp) {
            fuzz_open_files[i] = fuzz_open_files[--fuzz_nopen];
            break;
        }
    return fclose(fp);
}
static FILE *fuzz_tmpfile(void) { return fuzz_track(tmpfile()); }

/* Splits data at the first NUL: before it, argv tokens separated by '\n' (after
 * argv0); after it, the picture pieces, separated by the 8 bytes "\n--next--\n".
 * Returns argc; argv and its strings live in `store` (freed by fuzz_end). */
#define FUZZ_MAX_ARGS 64
static char *fuzz_argv[FUZZ_MAX_ARGS + 2];
static char *fuzz_argstore;

static int fuzz_split(const uint8_t *data, size_t size, const char *argv0)
{
    const uint8_t *nul = memchr(data, 0, size);
    size_t alen = nul ? (size_t)(nul - data) : size;
    fuzz_argstore = malloc(alen + 1);
    memcpy(fuzz_argstore, data, alen);
    fuzz_argstore[alen] = '\0';
    int argc = 0;
    fuzz_argv[argc++] = (char *)argv0;
    char *save = NULL;
    for (char *t = strtok_r(fuzz_argstore, "\n", &save); t && argc <= FUZZ_MAX_ARGS;
         t = strtok_r(NULL, "\n", &save))
        fuzz_argv[argc++] = t;
    fuzz_argv[argc] = NULL;
    fuzz_npieces = 0;
    if (nul) {
        const uint8_t *p = nul + 1, *end = data + size;
        static const char sep[] = "\n--next--\n";
        while (fuzz_npieces < FUZZ_MAX_PIECES) {
            const uint8_t *q = memmem(p, (size_t)(end - p), sep, sizeof sep - 1);
            fuzz_piece[fuzz_npieces] = p;
            fuzz_piece_len[fuzz_npieces] = (size_t)((q ? q : end) - p);
            fuzz_npieces++;
            if (!q) break;
            p = q + sizeof sep - 1;
        }
    }
    return argc;
}

static void fuzz_end(void)
{
    while (fuzz_nopen) fclose(fuzz_open_files[--fuzz_nopen]);
    fuzz_free_all();
    free(fuzz_argstore);
    fuzz_argstore = NULL;
}

static void fuzz_init_io(void)
{
    if (!fuzz_devnull) fuzz_devnull = fopen("/dev/null", "w");
}

/* Runs tool_main(argc, fuzz_argv) with stdin = the first piece; returns its exit status
 * (main's return value, or the code given to exit()). */
static int tool_main(int argc, char **argv);
static int fuzz_run_main(int argc)
{
    fuzz_init_io();
    fuzz_stdin_fp = fuzz_npieces ? fuzz_mem(0) : fuzz_track(fopen("/dev/null", "rb"));
    volatile int rc;
    int j = setjmp(fuzz_jmp);
    if (j == 0) {
        fuzz_jmp_armed = 1;
        rc = tool_main(argc, fuzz_argv);
    } else {
        rc = j == 256 ? 0 : j;
    }
    fuzz_jmp_armed = 0;
    fflush(fuzz_devnull);
    clearerr(fuzz_devnull);
    return rc;
}

/* From here on, the tool's and the library's code. */
#define exit(c) fuzz_exit(c)
#define malloc(n) fuzz_malloc(n)
#define calloc(n, m) fuzz_calloc(n, m)
#define realloc(p, n) fuzz_realloc(p, n)
#define free(p) fuzz_free(p)
#define fopen(p, m) fuzz_fopen(p, m)
#define fclose(f) fuzz_fclose(f)
#define tmpfile() fuzz_tmpfile()
#undef stdin
#define stdin fuzz_stdin_fp
#undef stdout
#define stdout fuzz_devnull
#define main(...) tool_main(__VA_ARGS__)
#endif
