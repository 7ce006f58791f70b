/* av_error: one way to report what went wrong.
 *
 * Every fallible function in lib/ returns 0 on success and -1 on failure, and
 * fills an av_error with a sentence naming the input (a file, a line, an
 * option) and the problem. Callers print it as is; nothing in lib/ prints or
 * exits on its own, so a bad file fails that load and nothing else.
 */
#ifndef AV_ERROR_H
#define AV_ERROR_H

#include <stdarg.h>

typedef struct av_error {
    char msg[1024];
} av_error;

/* Sets err (when not NULL) and returns -1, so callers can `return av_error_set(...)`. */
int av_error_set(av_error *err, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));

/* Prepends "prefix: " to an error already set, to add context on the way up. */
int av_error_prefix(av_error *err, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));

#endif
