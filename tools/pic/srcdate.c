/* srcdate.c — SOURCE_DATE_EPOCH's time in a header's CAPDATE= and GMT= lines (srcdate.h). */
#include "pic/srcdate.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* The date of epoch, or −1 with a message. */
static int epoch_date(const char *epoch, char date[32], char *err)
{
    char *end;
    errno = 0;
    long long t = strtoll(epoch, &end, 10);
    if (!*epoch || *end || errno || t < 0 || t > 253402300799LL) {  /* up to 9999-12-31 */
        snprintf(err, ERRLEN, "SOURCE_DATE_EPOCH must be a number of seconds from 0 to "
                 "253402300799");
        return -1;
    }
    time_t tt = (time_t)t;
    struct tm tm;
    if (!gmtime_r(&tt, &tm) || !strftime(date, 32, "%Y:%m:%d %H:%M:%S", &tm)) {
        snprintf(err, ERRLEN, "SOURCE_DATE_EPOCH: no date for that time");
        return -1;
    }
    return 0;
}

int srcdate_apply(rgbe_header *h, const char *epoch, char err[ERRLEN])
{
    if (!epoch) return 0;
    char date[32];
    if (epoch_date(epoch, date, err) < 0) return -1;
    rgbe_header out = *h;
    out.text = NULL;
    out.len = out.cap = 0;
    char line[64];
    for (const char *p = h->text ? h->text : ""; *p;) {
        const char *nl = strchr(p, '\n');
        size_t n = nl ? (size_t)(nl - p + 1) : strlen(p);
        int rc;
        if (!strncmp(p, "CAPDATE=", 8) || !strncmp(p, "GMT=", 4)) {
            snprintf(line, sizeof line, "%s %s", p[0] == 'C' ? "CAPDATE=" : "GMT=", date);
            rc = rgbe_header_add(&out, line);
        } else {
            char *copy = strndup(p, n);
            rc = copy ? rgbe_header_add(&out, copy) : -1;
            free(copy);
        }
        if (rc < 0) {
            snprintf(err, ERRLEN, "out of memory for the header");
            rgbe_header_free(&out);
            return -1;
        }
        p += n;
    }
    rgbe_header_free(h);
    *h = out;
    return 0;
}
