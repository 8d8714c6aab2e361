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
static int print_help(const cli_spec *t)
{
    cli_usage(t, stdout);
    return fflush(stdout) == 0 ? CLI_OK : CLI_FAIL;
}

/* msg (when there is one) and the usage on stderr: CLI_USAGE. */
static int print_usage(const cli_spec *t, const char *msg)
{
    if (msg && *msg) fprintf(stderr, "%s: %s\n", t->prog, msg);
    cli_usage(t, stderr);
    return CLI_USAGE;
}

/* "tool: msg" on stderr: CLI_FAIL. */
static int print_failure(const cli_spec *t, const char *msg)
{
    fprintf(stderr, "%s: %s\n", t->prog, msg && *msg ? msg : "failed");
    return CLI_FAIL;
}

int cli_main(const cli_command *c, void *opts, int argc, char **argv)
{
    char err[ERRLEN] = "";
    int rc = c->parse(argc, argv, opts, err);
    if (rc > 0) return print_help(c->spec);
    if (rc < 0) return print_usage(c->spec, err);
    rc = c->run(opts, argc, argv, err);
    if (rc == CLI_RUN_USAGE) return print_usage(c->spec, err);
    return rc < 0 ? print_failure(c->spec, err) : CLI_OK;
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

/* ------------------------------------------------------------------ the option table */

#define USAGE_COLUMN 17   /* where an option's help starts in the usage */
#define USAGE_WIDTH  88   /* the usage's lines end before this column */

static void *field(void *opts, size_t at)
{
    return (char *)opts + at;
}

static int nvalues(const cli_option *o)
{
    if (o->kind == CLI_FLAG || o->kind == CLI_TOGGLE) return 0;
    if (o->kind == CLI_CALL) return o->n;
    return o->n > 0 ? o->n : 1;
}

/* The name a message gives value k of o: "-t", or "-vp Z" for one of several. */
static const char *value_name(const cli_option *o, int k, char buf[64])
{
    if (nvalues(o) < 2 || !o->meta) return o->name;
    const char *w = o->meta;
    for (int j = 0; j < k && w; j++) {
        w = strchr(w, ' ');
        if (w) w++;
    }
    if (!w) return o->name;
    int len = (int)strcspn(w, " ");
    snprintf(buf, 64, "%s %.*s", o->name, len, w);
    return buf;
}

/* The bounds of value k of a CLI_REAL as text: "> 0", "-1 <= COS <= 1" (k < 0: of
 * every value, as the usage shows them). */
static void bounds_text(const cli_option *o, int k, char *buf, size_t n)
{
    unsigned f = o->flags;
    int has_lo = (f & (CLI_GE | CLI_GT)) != 0, has_hi = (f & (CLI_LE | CLI_LT)) != 0;
    char vb[64];
    const char *v = o->meta && !strchr(o->meta, ' ') ? o->meta : "value";
    if (k >= 0 && nvalues(o) > 1 && o->meta) {
        v = value_name(o, k, vb);
        v = strchr(v, ' ') ? strchr(v, ' ') + 1 : v;
    }
    if (has_lo && has_hi)
        snprintf(buf, n, "%g %s %s %s %g", o->lo, f & CLI_GT ? "<" : "<=", v,
                 f & CLI_LT ? "<" : "<=", o->hi);
    else if (has_lo)
        snprintf(buf, n, "%s %g", f & CLI_GT ? ">" : ">=", o->lo);
    else
        snprintf(buf, n, "%s %g", f & CLI_LT ? "<" : "<=", o->hi);
}

static int in_bounds(const cli_option *o, double v)
{
    unsigned f = o->flags;
    return !((f & CLI_GE && !(v >= o->lo)) || (f & CLI_GT && !(v > o->lo)) ||
             (f & CLI_LE && !(v <= o->hi)) || (f & CLI_LT && !(v < o->hi)));
}

/* Value k of option o, the word s, into opts. */
static int store_value(const cli_option *o, int k, const char *s, void *opts,
                       char err[ERRLEN])
{
    char nb[64];
    const char *name = value_name(o, k, nb);
    long n;
    switch (o->kind) {
    case CLI_INT:
    case CLI_LONG:
        if (cli_parse_int(name, s, (long)o->lo, (long)o->hi, &n, err) < 0) return -1;
        if (o->kind == CLI_INT) ((int *)field(opts, o->at))[k] = (int)n;
        else ((long *)field(opts, o->at))[k] = n;
        return 0;
    case CLI_REAL: {
        double *d = (double *)field(opts, o->at) + k;
        if (cli_parse_double(name, s, d, err) < 0) return -1;
        if (!in_bounds(o, *d)) {
            char b[96];
            bounds_text(o, k, b, sizeof b);
            seterr(err, "%s: '%.100s' is out of range (%s)", name, s, b);
            return -1;
        }
        return 0;
    }
    case CLI_WORD:
        if (!s) {
            seterr(err, "%s: missing value", name);
            return -1;
        }
        *(const char **)field(opts, o->at) = s;
        return 0;
    case CLI_CHOICE: {
        const char *c = o->choices;
        for (int i = 0; s && c; i++) {
            size_t len = strcspn(c, "|");
            if (strlen(s) == len && !strncmp(s, c, len)) {
                *(int *)field(opts, o->at) = i;
                return 0;
            }
            c = c[len] ? c + len + 1 : NULL;
        }
        char alts[128];
        snprintf(alts, sizeof alts, "%s", o->choices);
        for (char *p = alts; (p = strchr(p, '|'));) *p = '/';
        seterr(err, "%s: expected one of %s, got '%.100s'", name, alts, s ? s : "(nothing)");
        return -1;
    }
    default:
        return 0;
    }
}

static void store_defaults(const cli_spec *spec, void *opts)
{
    for (const cli_option *o = spec->options; o && o->name; o++) {
        if (o->flags & CLI_NODEF) continue;
        int n = nvalues(o);
        if (o->kind == CLI_FLAG || o->kind == CLI_TOGGLE)
            *(int *)field(opts, o->at) = (int)o->def;
        for (int k = 0; k < n; k++) {
            if (o->kind == CLI_INT) ((int *)field(opts, o->at))[k] = (int)o->def;
            else if (o->kind == CLI_LONG) ((long *)field(opts, o->at))[k] = (long)o->def;
            else if (o->kind == CLI_REAL || o->kind == CLI_CALL)
                ((double *)field(opts, o->at))[k] = o->def;
        }
        if (o->kind == CLI_CHOICE) *(int *)field(opts, o->at) = (int)o->def;
    }
}

const cli_option *cli_find(const cli_spec *spec, const char *name)
{
    for (const cli_option *o = spec->options; o && o->name; o++)
        if (!strcmp(o->name, name)) return o;
    return NULL;
}

/* Option o at argv[i]: the words it took after its name, or −1. */
static int take_option(const cli_option *o, int argc, char *const argv[], int i, void *opts,
                       char err[ERRLEN])
{
    int n = nvalues(o);
    if (o->kind == CLI_FLAG) *(int *)field(opts, o->at) = o->set;
    else if (o->kind == CLI_TOGGLE) *(int *)field(opts, o->at) ^= 1;
    else if (o->kind == CLI_CALL) {
        char *vals[8] = {NULL};
        for (int k = 0; k < n && k < 8; k++) vals[k] = i + 1 + k < argc ? argv[i + 1 + k] : NULL;
        if (o->call(o, vals, opts, err) < 0) return -1;
    } else {
        for (int k = 0; k < n; k++)
            if (store_value(o, k, i + 1 + k < argc ? argv[i + 1 + k] : NULL, opts, err) < 0)
                return -1;
    }
    if (o->flags & CLI_MARK) *(int *)field(opts, o->mark) = 1;
    return i + n < argc ? n : argc - 1 - i;
}

int cli_parse(const cli_spec *spec, int argc, char *const argv[], void *opts, int *first,
              char err[ERRLEN])
{
    memset(opts, 0, spec->size);
    store_defaults(spec, opts);
    int i;
    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) return 1;
        if (a[0] != '-' || !a[1]) {
            if (spec->operands == CLI_OPERANDS) break;
            seterr(err, "unexpected argument '%.100s' (%s takes no file; %s -help lists its "
                   "options)", a, spec->prog, spec->prog);
            return -1;
        }
        const cli_option *o = cli_find(spec, a);
        if (!o) {
            seterr(err, "unknown option '%.100s' (%s -help lists them)", a, spec->prog);
            return -1;
        }
        int took = take_option(o, argc, argv, i, opts, err);
        if (took < 0) return -1;
        i += took;
    }
    *first = i < argc ? i : argc;
    return 0;
}

/* The range and the default of o, as " (1..64; default 1)", or "". */
static void range_default(const cli_option *o, char *buf, size_t size)
{
    char range[96] = "", def[96] = "";
    if (o->kind == CLI_INT || o->kind == CLI_LONG)
        snprintf(range, sizeof range, "%.0f..%.0f", o->lo, o->hi);
    else if (o->kind == CLI_REAL && o->flags & (CLI_GE | CLI_GT | CLI_LE | CLI_LT))
        bounds_text(o, -1, range, sizeof range);
    if (!(o->flags & CLI_NODEF) && o->kind == CLI_CHOICE) {
        const char *c = o->choices;
        for (int k = 0; k < (int)o->def && c; k++) c = strchr(c, '|') ? strchr(c, '|') + 1 : NULL;
        if (c) snprintf(def, sizeof def, "default %.*s", (int)strcspn(c, "|"), c);
    } else if (!(o->flags & CLI_NODEF) && (o->kind == CLI_INT || o->kind == CLI_LONG ||
                                           o->kind == CLI_REAL || o->kind == CLI_CALL)) {
        size_t len = (size_t)snprintf(def, sizeof def, "default");
        for (int k = 0; k < (nvalues(o) ? nvalues(o) : 1) && len < sizeof def; k++)
            len += (size_t)snprintf(def + len, sizeof def - len, " %g", o->def);
    }
    if (*range || *def)
        snprintf(buf, size, " (%s%s%s)", range, *range && *def ? "; " : "", def);
    else
        *buf = '\0';
}

/* "  -x W", the help (its lines indented to USAGE_COLUMN), the range and the default;
 * what would run past USAGE_WIDTH goes on a line of its own. */
static void usage_line(const cli_option *o, FILE *out)
{
    int col = fprintf(out, "  %s%s%s", o->name, o->meta ? " " : "", o->meta ? o->meta : "");
    if (col < USAGE_COLUMN) col += fprintf(out, "%*s", USAGE_COLUMN - col, "");
    else col = fprintf(out, "\n%*s", USAGE_COLUMN, "") - 1;
    for (const char *h = o->help ? o->help : ""; *h; h++) {
        fputc(*h, out);
        col++;
        if (*h == '\n' && h[1]) col = fprintf(out, "%*s", USAGE_COLUMN, "");
    }
    char rd[200];
    range_default(o, rd, sizeof rd);
    if (*rd && col + (int)strlen(rd) > USAGE_WIDTH) fprintf(out, "\n%*s", USAGE_COLUMN - 1, "");
    fprintf(out, "%s\n", rd);
}

void cli_usage(const cli_spec *spec, FILE *out)
{
    fputs(spec->synopsis, out);
    for (const cli_option *o = spec->options; o && o->name; o++)
        if (!(o->flags & CLI_HIDDEN)) usage_line(o, out);
    if (spec->epilog) fputs(spec->epilog, out);
}
