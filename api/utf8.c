/* utf8.c — see utf8.h. */
#include "api/utf8.h"

#include <string.h>

int api_utf8_valid(const char *s, size_t n)
{
    const unsigned char *u = (const unsigned char *)s;
    for (size_t i = 0; i < n;) {
        unsigned c = u[i];
        if (c == 0) return 0; /* a NUL cuts every C string that holds the text */
        if (c < 0x80) {
            i++;
            continue;
        }
        size_t len = c >= 0xC2 && c <= 0xDF ? 2 : c >= 0xE0 && c <= 0xEF ? 3 : c >= 0xF0 && c <= 0xF4 ? 4 : 0;
        if (!len || i + len > n) return 0;
        for (size_t k = 1; k < len; k++)
            if ((u[i + k] & 0xC0) != 0x80) return 0;
        /* RFC 3629: no overlong forms, no surrogates, nothing above U+10FFFF */
        if ((c == 0xE0 && u[i + 1] < 0xA0) || (c == 0xED && u[i + 1] > 0x9F) || (c == 0xF0 && u[i + 1] < 0x90) ||
            (c == 0xF4 && u[i + 1] > 0x8F))
            return 0;
        i += len;
    }
    return 1;
}

void api_utf8_sanitize(char *s)
{
    size_t n = strlen(s);
    for (size_t i = 0; i < n;) {
        size_t k = 1; /* the longest valid sequence at i, or 1 byte to replace */
        for (size_t len = 4; len >= 1; len--)
            if (i + len <= n && api_utf8_valid(s + i, len)) {
                k = len;
                break;
            }
        if (k == 1 && !api_utf8_valid(s + i, 1)) s[i] = '?';
        i += k;
    }
}
