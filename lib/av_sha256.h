/* av_sha256: content hashes for provenance.
 *
 * A model file records which motion and audio files it was trained on, and
 * their SHA-256, so a model can be traced to (and checked against) its data
 * (METHOD.md §5; issue 4). The digest comes from OpenSSL's libcrypto through
 * its EVP interface, streamed so large recordings are not read into memory.
 */
#ifndef AV_SHA256_H
#define AV_SHA256_H

#include <stddef.h>
#include <stdint.h>
#include "av_error.h"

#define AV_SHA256_HEX 65 /* 64 hex digits + NUL */

/* Hashes a file; hex receives lowercase hex, bytes (may be NULL) its size. */
int av_sha256_file(const char *path, char hex[AV_SHA256_HEX], uint64_t *bytes, av_error *err);

/* Hashes a buffer. */
int av_sha256_buffer(const void *data, size_t len, char hex[AV_SHA256_HEX], av_error *err);

#endif
