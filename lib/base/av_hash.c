/* av_hash: SHA-256 through OpenSSL's EVP interface (see av_hash.h). */
#include "av_hash.h"
#include "av_fileio.h"

#include <openssl/evp.h>
#include <stdio.h>
#include <stdlib.h>

void av_sha256_hex(const void *data, size_t len, char out[AV_HASH_HEX])
{
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned int n = 0;
    EVP_Digest(data, len, md, &n, EVP_sha256(), NULL);
    for (unsigned int i = 0; i < n && i < 32; i++)
        snprintf(out + 2 * i, 3, "%02x", md[i]);
    out[64] = '\0';
}

int av_sha256_file(const char *path, char out[AV_HASH_HEX], av_error *err)
{
    char *data;
    size_t len;
    if (av_file_read_all(path, &data, &len, err) != 0)
        return -1;
    av_sha256_hex(data, len, out);
    free(data);
    return 0;
}
