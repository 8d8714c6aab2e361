/* cli.c — the shared command-line convention (cli.h). */
#include "cli/cli.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

static void seterr(char err[ERRLEN], const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, ERRLEN, fmt, ap);
    va_end(ap);
}

int cli_is_help(const char *arg)
{
    return arg && (!strcmp(arg, "-help") || !strcmp(arg, "--help"));
}

/* The usage on stdout: CLI_OK (CLI_FAIL if stdout cannot take it). */
static int print_help(const cli_tool *t)
{
    fputs(t->usage, stdout);
    return fflush(stdout) == 0 ? CLI_OK : CLI_FAIL;
}

/* msg (when there is one) and the usage on stderr: CLI_USAGE. */
static int print_usage(const cli_tool *t, const char *msg)
{
    if (msg && *msg) fprintf(stderr, "%s: %s\n", t->prog, msg);
    fputs(t->usage, stderr);
    return CLI_USAGE;
}

/* "tool: msg" on stderr: CLI_FAIL. */
static int print_failure(const cli_tool *t, const char *msg)
{
    fprintf(stderr, "%s: %s\n", t->prog, msg && *msg ? msg : "failed");
    return CLI_FAIL;
}

int cli_main(const cli_command *c, void *opts, int argc, char **argv)
{
    char err[ERRLEN] = "";
    int rc = c->parse(argc, argv, opts, err);
    if (rc > 0) return print_help(&c->tool);
    if (rc < 0) return print_usage(&c->tool, err);
    rc = c->run(opts, argc, argv, err);
    if (rc == CLI_RUN_USAGE) return print_usage(&c->tool, err);
    return rc < 0 ? print_failure(&c->tool, err) : CLI_OK;
}

int cli_parse_double(const char *opt, const char *s, double *out, char err[ERRLEN])
{
    if (!s) {
        seterr(err, "%s: missing value", opt);
        return -1;
    }
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end || errno == ERANGE || !isfinite(v)) {
        seterr(err, "%s: expected a number, got '%s'", opt, s);
        return -1;
    }
    *out = v;
    return 0;
}

int cli_parse_int(const char *opt, const char *s, long lo, long hi, long *out,
                  char err[ERRLEN])
{
    if (!s) {
        seterr(err, "%s: missing value", opt);
        return -1;
    }
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (end == s || *end || errno == ERANGE) {
        seterr(err, "%s: expected an integer, got '%s'", opt, s);
        return -1;
    }
    if (v < lo || v > hi) {
        seterr(err, "%s: %ld is out of range (%ld..%ld)", opt, v, lo, hi);
        return -1;
    }
    *out = v;
    return 0;
}

FILE *cli_open_input(const char *path, char err[ERRLEN])
{
    if (!path || !strcmp(path, "-")) return stdin;
    FILE *fp = fopen(path, "rb");
    if (!fp) seterr(err, "cannot open '%s': %s", path, strerror(errno));
    return fp;
}

void cli_close_input(FILE *fp)
{
    if (fp && fp != stdin) fclose(fp);
}

const char *cli_input_name(const char *path)
{
    return !path || !strcmp(path, "-") ? "stdin" : path;
}
