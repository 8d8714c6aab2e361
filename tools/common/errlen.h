/*
 * errlen.h — ERRLEN, the size of every message buffer in the tools: each library
 * function that can fail writes its message into the caller's char err[ERRLEN], and
 * cli_main hands the commands' parsers and runs one of that size (cli/cli.h).
 */
#ifndef RADPANO_ERRLEN_H
#define RADPANO_ERRLEN_H

#define ERRLEN 512

#endif
