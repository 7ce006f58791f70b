/* av_error: formatted error messages for lib/ (see av_error.h). */
#include "av_error.h"

#include <stdio.h>
#include <string.h>

int av_error_set(av_error *err, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->msg, sizeof err->msg, fmt, ap);
        va_end(ap);
    }
    return -1;
}

int av_error_prefix(av_error *err, const char *fmt, ...)
{
    if (err) {
        char prefix[512], old[sizeof err->msg];
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(prefix, sizeof prefix, fmt, ap);
        va_end(ap);
        memcpy(old, err->msg, sizeof old);
        /* prefix, ": ", old message; cut at the buffer's end */
        size_t cap = sizeof err->msg - 1, n = 0;
        const char *parts[3] = {prefix, ": ", old};
        for (int i = 0; i < 3; i++)
            for (const char *p = parts[i]; *p && n < cap; p++)
                err->msg[n++] = *p;
        err->msg[n] = '\0';
    }
    return -1;
}
