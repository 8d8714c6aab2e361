/*
 * fuzzinput.h — the tool harnesses' input format, split (header-only; each harness is one
 * translation unit).
 *
 * A fuzz input is: argv tokens separated by '\n' (argv[0] is the harness's tool name), a
 * NUL, then up to FUZZ_MAX_PIECES picture pieces separated by the 10 bytes
 * "\n--next--\n". The names "in.hdr" and "in0.hdr" … "in7.hdr" stand for the pieces (as
 * the committed corpora and regressions name them); fuzz_piece_open gives a piece as a
 * read-only stream from memory (fmemopen; an empty piece is /dev/null). Nothing here
 * touches the disk otherwise, keeps state between inputs, or redefines anything.
 */
#ifndef RADPANO_FUZZINPUT_H
#define RADPANO_FUZZINPUT_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FUZZ_MAX_ARGS 64
#define FUZZ_MAX_PIECES 8

typedef struct {
    int argc;
    char *argv[FUZZ_MAX_ARGS + 2];
    char *store;                        /* argv's strings */
    const uint8_t *piece[FUZZ_MAX_PIECES];
    size_t piece_len[FUZZ_MAX_PIECES];
    int npieces;
} fuzz_input;

/* Splits data; fuzz_input_free releases it. Returns argc (0 when out of memory). */
static inline int fuzz_input_split(fuzz_input *in, const uint8_t *data, size_t size,
                                   const char *argv0)
{
    memset(in, 0, sizeof *in);
    const uint8_t *nul = memchr(data, 0, size);
    size_t alen = nul ? (size_t)(nul - data) : size;
    in->store = malloc(alen + 1);
    if (!in->store) return 0;
    memcpy(in->store, data, alen);
    in->store[alen] = '\0';
    in->argv[in->argc++] = (char *)argv0;
    char *save = NULL;
    for (char *t = strtok_r(in->store, "\n", &save); t && in->argc <= FUZZ_MAX_ARGS;
         t = strtok_r(NULL, "\n", &save))
        in->argv[in->argc++] = t;
    in->argv[in->argc] = NULL;
    if (nul) {
        const uint8_t *p = nul + 1, *end = data + size;
        static const char sep[] = "\n--next--\n";
        while (in->npieces < FUZZ_MAX_PIECES) {
            const uint8_t *q = memmem(p, (size_t)(end - p), sep, sizeof sep - 1);
            in->piece[in->npieces] = p;
            in->piece_len[in->npieces] = (size_t)((q ? q : end) - p);
            in->npieces++;
            if (!q) break;
            p = q + sizeof sep - 1;
        }
    }
    return in->argc;
}

static inline void fuzz_input_free(fuzz_input *in)
{
    free(in->store);
    in->store = NULL;
}

/* The piece a file name stands for ("in.hdr" → 0, "inK.hdr" → K), or −1 (no such file). */
static inline int fuzz_piece_index(const fuzz_input *in, const char *path)
{
    int k = -1;
    if (!strcmp(path, "in.hdr")) k = 0;
    else if (!strncmp(path, "in", 2) && path[2] >= '0' && path[2] < '0' + FUZZ_MAX_PIECES &&
             !strcmp(path + 3, ".hdr"))
        k = path[2] - '0';
    return k < in->npieces ? k : -1;
}

/* Piece k as a stream (fclose it), or /dev/null when there is no such piece or it is
 * empty (fmemopen refuses size 0). */
static inline FILE *fuzz_piece_open(const fuzz_input *in, int k)
{
    if (k < 0 || k >= in->npieces || in->piece_len[k] == 0) return fopen("/dev/null", "rb");
    return fmemopen((void *)in->piece[k], in->piece_len[k], "rb");
}

/* A library call's result, checked: a failure (rc < 0) must leave a message in err. */
static inline int fuzz_said_why(int rc, const char *err)
{
    if (rc < 0 && !err[0]) abort();
    return rc;
}

/* The stream the harness writes outputs to (/dev/null, opened once, errors cleared). */
static inline FILE *fuzz_devnull(void)
{
    static FILE *null;
    if (!null) null = fopen("/dev/null", "wb");
    if (null) clearerr(null);
    return null;
}

#endif
