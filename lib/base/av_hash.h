/* av_hash: SHA-256 of files and buffers, as lower-case hex.
 *
 * Files refer to each other by content, not by name: a controller records the
 * hash of the model and the library it was built from, and clients check the
 * library they hold against the hash the server announces. OpenSSL's libcrypto
 * (already linked through libwebsockets) does the hashing.
 */
#ifndef AV_HASH_H
#define AV_HASH_H

#include <stddef.h>
#include "av_error.h"

#define AV_HASH_HEX 65 /* 64 hex digits + NUL */

void av_sha256_hex(const void *data, size_t len, char out[AV_HASH_HEX]);
int av_sha256_file(const char *path, char out[AV_HASH_HEX], av_error *err);

#endif
