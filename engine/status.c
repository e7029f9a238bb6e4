/* status.c — the engine's status codes and its one error helper (engine.h).
 * A file of its own: every engine module reports through it, so it must not
 * depend on any of them (no cycle through engine.c). */
#include "engine/engine.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

const char *engine_status_text(int status)
{
    switch (status) {
#define ENGINE_S_TEXT(name, code, text) \
    case code: return text;
        ENGINE_STATUSES(ENGINE_S_TEXT)
#undef ENGINE_S_TEXT
    }
    return "unknown status";
}

int engine_error(char *err, size_t n, int status, const char *fmt, ...)
{
    if (err && n) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, n, fmt, ap);
        va_end(ap);
    }
    return status;
}

int engine_error_is_enomem(const char *err)
{
    return err && strncmp(err, ENGINE_ENOMEM_TEXT, sizeof ENGINE_ENOMEM_TEXT - 1) == 0;
}

int engine_null_status(const char *err)
{
    return !err || !err[0] || engine_error_is_enomem(err) ? ENGINE_ENOMEM : ENGINE_EINVAL;
}
