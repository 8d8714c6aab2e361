/*
 * srcdate.h — reproducible dates in a Radiance header: SOURCE_DATE_EPOCH (reproducible
 * builds' convention: seconds since 1970, UTC) replaces the dates rtrace wrote (the
 * CAPDATE= and GMT= lines) with that time in UTC, "YYYY:MM:DD HH:MM:SS".
 *
 * Contract: srcdate_apply returns 0 (the header unchanged when epoch is NULL), or −1 with
 * a message naming the bad value in err (the header then unchanged); nothing here prints,
 * exits or reads the environment (the caller passes getenv's value).
 */
#ifndef RADPANO_SRCDATE_H
#define RADPANO_SRCDATE_H

#include "pic/rgbe.h"

int srcdate_apply(rgbe_header *h, const char *epoch, char err[ERRLEN]);

#endif
