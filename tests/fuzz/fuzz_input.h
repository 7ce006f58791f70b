/* fuzz_input: what every libFuzzer harness in tests/fuzz/ shares.
 *
 * Loaders that read a path (library, model, controller, config) get the
 * fuzz input written to a private temporary file first; everything else is
 * fed the bytes directly. Harnesses assert nothing themselves: ASan and UBSan
 * do, and so does libFuzzer's leak check at exit.
 */
#ifndef FUZZ_INPUT_H
#define FUZZ_INPUT_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* Writes data to a per-process temp file and returns its path. */
static inline const char *fuzz_file(const uint8_t *data, size_t len, const char *suffix)
{
    static char path[256];
    snprintf(path, sizeof path, "/tmp/avatar-fuzz-%ld%s", (long)getpid(), suffix);
    FILE *f = fopen(path, "wb");
    if (!f)
        abort();
    if (len)
        fwrite(data, 1, len, f);
    fclose(f);
    return path;
}

/* A NUL-terminated copy (for the text parsers). */
static inline char *fuzz_text(const uint8_t *data, size_t len)
{
    char *s = malloc(len + 1);
    if (!s)
        abort();
    memcpy(s, data, len);
    s[len] = '\0';
    return s;
}

#endif
