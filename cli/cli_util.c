/* Argument parsing and error printing shared by the relight subcommands. */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

int cli_fail(wl_context ctx, wl_result r, const char *what)
{
    const char *msg = wl_last_error_message(ctx);
    fprintf(stderr, "relight: %s: %s\n", what, (msg && *msg) ? msg : wl_result_name(r));
    return CLI_FAIL;
}

int cli_usage(const char *cmd, const char *usage, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "relight %s: ", cmd);
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, "\nusage: %s\n", usage);
    va_end(ap);
    return CLI_USAGE;
}

int cli_parse_uint(const char *s, unsigned long long max, unsigned long long *out)
{
    if (!s || !*s || *s == '-') return -1;
    char *end = NULL;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 10);
    if (errno || *end || v > max) return -1;
    *out = v;
    return 0;
}

int cli_parse_double(const char *s, double *out)
{
    if (!s || !*s) return -1;
    char *end = NULL;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || *end || !isfinite(v)) return -1;
    *out = v;
    return 0;
}

int cli_parse_terms(const char *s, size_t total, size_t *out)
{
    size_t len = s ? strlen(s) : 0;
    if (len > 1 && s[len - 1] == '%') {
        char buf[64];
        if (len >= sizeof buf) return -1;
        memcpy(buf, s, len - 1);
        buf[len - 1] = 0;
        double p;
        if (cli_parse_double(buf, &p) || p < 0 || p > 100) return -1;
        *out = (size_t)llround(p / 100.0 * (double)total);
        return 0;
    }
    unsigned long long v;
    if (cli_parse_uint(s, (unsigned long long)SIZE_MAX, &v)) return -1;
    *out = (size_t)v;
    return 0;
}

int cli_context(const char *device, wl_context *out)
{
    wl_context_options opts = WL_CONTEXT_OPTIONS_DEFAULT;
    opts.device = device;
    wl_result r = wl_context_create(&opts, out);
    if (r != WL_OK) return cli_fail(NULL, r, "opening the OpenCL device");
    return CLI_OK;
}

/* Prints the warnings that loading left in the report (the library itself never prints). */
void cli_env_warnings(const char *path, const wl_env_report *rep)
{
    if (rep->negative_clamped)
        fprintf(stderr, "relight: warning: %s: clamped %zu negative values to 0\n", path, rep->negative_clamped);
    if (rep->nonfinite_clamped)
        fprintf(stderr, "relight: warning: %s: replaced %zu NaN/Inf values (--clamp)\n", path, rep->nonfinite_clamped);
}
