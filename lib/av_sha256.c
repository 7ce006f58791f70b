/* av_sha256: SHA-256 of files and buffers via libcrypto EVP (see av_sha256.h). */
#include "av_sha256.h"

#include <errno.h>
#include <openssl/evp.h>
#include <stdio.h>
#include <string.h>

static void to_hex(const unsigned char *md, unsigned len, char hex[AV_SHA256_HEX])
{
    static const char digits[] = "0123456789abcdef";
    for (unsigned i = 0; i < len && i < 32; i++) {
        hex[2 * i] = digits[md[i] >> 4];
        hex[2 * i + 1] = digits[md[i] & 15];
    }
    hex[64] = '\0';
}

int av_sha256_buffer(const void *data, size_t len, char hex[AV_SHA256_HEX], av_error *err)
{
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned mdlen = 0;
    if (EVP_Digest(data, len, md, &mdlen, EVP_sha256(), NULL) != 1)
        return av_error_set(err, "SHA-256: the digest failed");
    to_hex(md, mdlen, hex);
    return 0;
}

int av_sha256_file(const char *path, char hex[AV_SHA256_HEX], uint64_t *bytes, av_error *err)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return av_error_set(err, "%s: cannot open: %s", path, strerror(errno));
    EVP_MD_CTX *ctx = EVP_MD_CTX_new();
    int rc = -1;
    uint64_t total = 0;
    if (!ctx || EVP_DigestInit_ex(ctx, EVP_sha256(), NULL) != 1) {
        av_error_set(err, "%s: SHA-256 could not start", path);
        goto done;
    }
    unsigned char buf[1 << 16];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, f)) > 0) {
        if (EVP_DigestUpdate(ctx, buf, n) != 1) {
            av_error_set(err, "%s: SHA-256 update failed", path);
            goto done;
        }
        total += n;
    }
    if (ferror(f)) {
        av_error_set(err, "%s: read error: %s", path, strerror(errno));
        goto done;
    }
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned mdlen = 0;
    if (EVP_DigestFinal_ex(ctx, md, &mdlen) != 1) {
        av_error_set(err, "%s: SHA-256 could not finish", path);
        goto done;
    }
    to_hex(md, mdlen, hex);
    if (bytes)
        *bytes = total;
    rc = 0;
done:
    EVP_MD_CTX_free(ctx);
    fclose(f);
    return rc;
}
