/* utf8.h — UTF-8 text checks (RFC 3629) for every user string that reaches
 * a JSON document: jansson refuses invalid UTF-8 (json_string answers NULL
 * and the document silently loses the member). No dependencies, so that
 * api/core.c (the problem documents) and the parsers can all use it. */
#ifndef FRAME_API_UTF8_H
#define FRAME_API_UTF8_H

#include <stddef.h>

/* 1 when s[0..n) is UTF-8 (RFC 3629: shortest forms, no surrogates, at most
 * U+10FFFF) without a NUL. Every user string that reaches a JSON document
 * is checked. */
int api_utf8_valid(const char *s, size_t n);
/* Replaces in place every byte of s that is no part of a valid UTF-8
 * sequence by '?' (a problem's detail quoting the request stays a document). */
void api_utf8_sanitize(char *s);

#endif
