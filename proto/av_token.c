/* av_token: minting and verifying join tokens (see av_token.h). Base64url
 * is written here, strictly (no padding, no stray bits), so that one token
 * has exactly one spelling and a changed character always changes the bytes.
 */
#include "av_token.h"

#include <jansson.h>
#include <limits.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>
#include <stdlib.h>
#include <math.h>
#include <string.h>

#define MAC_LEN 32
#define MAC_B64_LEN 43
#define PAYLOAD_MAX 768   /* decoded payload bytes */

/* ==== Base64url ==== */

static const char B64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";

static size_t b64_len(size_t n) { return (n * 8 + 5) / 6; }

/* Writes b64_len(n) characters and a NUL. */
static void b64_encode(const uint8_t *in, size_t n, char *out)
{
    size_t o = 0;
    uint32_t acc = 0;
    int bits = 0;
    for (size_t i = 0; i < n; i++) {
        acc = acc << 8 | in[i];
        bits += 8;
        while (bits >= 6) {
            bits -= 6;
            out[o++] = B64[(acc >> bits) & 63];
        }
    }
    if (bits)
        out[o++] = B64[(acc << (6 - bits)) & 63];
    out[o] = '\0';
}

static int b64_value(char c)
{
    const char *p = c ? strchr(B64, c) : NULL;
    return p ? (int)(p - B64) : -1;
}

/* Decodes n characters into out (room for cap bytes); the decoded length,
 * or -1 if a character is outside the alphabet, the length is impossible,
 * the leftover bits are not zero, or it does not fit. */
static long b64_decode(const char *in, size_t n, uint8_t *out, size_t cap)
{
    if (n % 4 == 1)
        return -1;
    size_t o = 0;
    uint32_t acc = 0;
    int bits = 0;
    for (size_t i = 0; i < n; i++) {
        int v = b64_value(in[i]);
        if (v < 0)
            return -1;
        acc = acc << 6 | (uint32_t)v;
        bits += 6;
        if (bits >= 8) {
            bits -= 8;
            if (o == cap)
                return -1;
            out[o++] = (uint8_t)(acc >> bits);
        }
    }
    if (acc & ((1u << bits) - 1))
        return -1;
    return (long)o;
}

/* ==== MAC ==== */

static int mac(const void *secret, size_t secret_len, const char *msg, size_t n,
               uint8_t out[MAC_LEN])
{
    unsigned int len = 0;
    if (secret_len > INT_MAX ||
        !HMAC(EVP_sha256(), secret, (int)secret_len, (const unsigned char *)msg, n, out, &len) ||
        len != MAC_LEN)
        return -1;
    return 0;
}

/* ==== Minting ==== */

static int check_fields(const avp_token *t, avp_error *err)
{
    if (!avp_ident_ok(t->room))
        return avp_error_set(err, AVP_ERR_BAD_TOKEN,
                             "token: room \"%s\" is not 1 to %d characters of A-Z a-z 0-9 _ . -",
                             t->room, AVP_NAME_MAX);
    if (!avp_role_name(t->role))
        return avp_error_set(err, AVP_ERR_BAD_TOKEN, "token: role %d is not a role", t->role);
    if (t->avatar[0] ? !avp_label_ok(t->avatar, AVP_NAME_MAX) : (t->role & AVP_ROLE_SPEAKER))
        return avp_error_set(err, AVP_ERR_BAD_TOKEN,
                             "token: avatar must be 1 to %d bytes without control characters%s",
                             AVP_NAME_MAX, t->avatar[0] ? "" : " for a speaking role");
    if (t->expires < 1 || (uint64_t)t->expires > AVP_TIME_MAX)
        return avp_error_set(err, AVP_ERR_BAD_TOKEN, "token: expiry %lld is out of range",
                             (long long)t->expires);
    return 0;
}

int avp_token_mint(const avp_token *t, const void *secret, size_t secret_len, char *out,
                   size_t cap, avp_error *err)
{
    if (secret_len == 0)
        return avp_error_set(err, AVP_ERR_INTERNAL, "token: the secret is empty");
    if (check_fields(t, err))
        return -1;
    json_t *o = json_object();
    json_object_set_new(o, "v", json_integer(AVP_TOKEN_VERSION));
    json_object_set_new(o, "room", json_string(t->room));
    if (t->avatar[0])
        json_object_set_new(o, "avatar", json_string(t->avatar));
    json_object_set_new(o, "role", json_string(avp_role_name(t->role)));
    json_object_set_new(o, "exp", json_integer(t->expires));
    char *payload = json_dumps(o, JSON_COMPACT);
    json_decref(o);
    if (!payload)
        return avp_error_set(err, AVP_ERR_INTERNAL, "token: out of memory");
    size_t n = strlen(payload), plen = b64_len(n);
    int rc = -1;
    if (plen + 1 + MAC_B64_LEN + 1 > cap || plen + 1 + MAC_B64_LEN > AVP_TOKEN_MAX) {
        avp_error_set(err, AVP_ERR_INTERNAL, "token: %zu bytes do not fit in %zu",
                      plen + 1 + MAC_B64_LEN, cap);
    } else {
        uint8_t m[MAC_LEN];
        b64_encode((const uint8_t *)payload, n, out);
        if (mac(secret, secret_len, out, plen, m) == 0) {
            out[plen] = '.';
            b64_encode(m, MAC_LEN, out + plen + 1);
            rc = 0;
        } else {
            avp_error_set(err, AVP_ERR_INTERNAL, "token: HMAC-SHA256 failed");
        }
    }
    free(payload);
    return rc;
}

/* ==== Verifying ==== */

static avp_token_status malformed(avp_error *err, const char *what)
{
    avp_error_set(err, AVP_ERR_BAD_TOKEN, "token: malformed: %s", what);
    return AVP_TOKEN_MALFORMED;
}

/* A JSON number equal to an integer in int64 range (5, 5.0, 5.0e9: the
 * same to a JavaScript peer, PROTOCOL.md "JSON rules") into *out. */
static int integral(json_t *v, int64_t *out)
{
    if (json_is_integer(v)) {
        *out = json_integer_value(v);
        return 1;
    }
    double d = json_is_real(v) ? json_real_value(v) : NAN;
    if (!(d == floor(d) && fabs(d) < 9.2e18))
        return 0;
    *out = (int64_t)d;
    return 1;
}

/* Reads the payload JSON into t; 0, or -1 with a reason in *why. */
static int read_payload(const uint8_t *text, size_t n, avp_token *t, const char **why)
{
    json_t *o = json_loadb((const char *)text, n, 0, NULL);
    json_t *v = json_object_get(o, "v"), *room = json_object_get(o, "room"),
           *avatar = json_object_get(o, "avatar"), *role = json_object_get(o, "role"),
           *exp = json_object_get(o, "exp");
    int rc = -1;
    int64_t version = 0, expires = 0;
    memset(t, 0, sizeof *t);
    if (!json_is_object(o))
        *why = "the payload is not a JSON object";
    else if (!integral(v, &version) || version != AVP_TOKEN_VERSION)
        *why = "the payload's version \"v\" is not 1";
    else if (!json_is_string(room) || !json_is_string(role) || !integral(exp, &expires) ||
             (avatar && !json_is_string(avatar)))
        *why = "the payload lacks room, role or exp, or one has the wrong type";
    else if (strlen(json_string_value(room)) > AVP_NAME_MAX ||
             (avatar && strlen(json_string_value(avatar)) > AVP_NAME_MAX) ||
             avp_role_parse(json_string_value(role), &t->role))
        *why = "the payload's room, avatar or role is out of range";
    else {
        strcpy(t->room, json_string_value(room));
        if (avatar)
            strcpy(t->avatar, json_string_value(avatar));
        t->expires = expires;
        rc = check_fields(t, NULL) ? (*why = "the payload's fields are out of range", -1) : 0;
    }
    json_decref(o);
    return rc;
}

avp_token_status avp_token_verify(const char *token, const void *secret, size_t secret_len,
                                  int64_t now, avp_token *out, avp_error *err)
{
    if (!token)
        return malformed(err, "missing");
    size_t n = strnlen(token, AVP_TOKEN_MAX + 1);
    if (n > AVP_TOKEN_MAX)
        return malformed(err, "longer than 1024 bytes");
    const char *dot = memchr(token, '.', n);
    if (!dot || memchr(dot + 1, '.', n - (size_t)(dot + 1 - token)))
        return malformed(err, "not two parts separated by one '.'");
    size_t plen = (size_t)(dot - token), mlen = n - plen - 1;
    uint8_t payload[PAYLOAD_MAX], given[MAC_LEN], want[MAC_LEN];
    long pn = b64_decode(token, plen, payload, sizeof payload);
    if (pn < 1 || mlen != MAC_B64_LEN || b64_decode(dot + 1, mlen, given, MAC_LEN) != MAC_LEN)
        return malformed(err, "a part is not base64url, or the MAC is not 32 bytes");
    if (secret_len == 0 || mac(secret, secret_len, token, plen, want)) {
        avp_error_set(err, AVP_ERR_INTERNAL, "token: cannot compute HMAC-SHA256 (empty secret?)");
        return AVP_TOKEN_BAD_MAC;
    }
    if (CRYPTO_memcmp(given, want, MAC_LEN) != 0) {
        avp_error_set(err, AVP_ERR_BAD_TOKEN, "token: bad MAC (another secret, or altered)");
        return AVP_TOKEN_BAD_MAC;
    }
    const char *why = NULL;
    if (read_payload(payload, (size_t)pn, out, &why))
        return malformed(err, why);
    if (now >= out->expires) {
        avp_error_set(err, AVP_ERR_TOKEN_EXPIRED, "token: expired %lld s ago",
                      (long long)(now - out->expires));
        return AVP_TOKEN_EXPIRED;
    }
    return AVP_TOKEN_OK;
}

int avp_token_check(const avp_token *t, const char *room, const char *avatar, avp_role role,
                    avp_error *err)
{
    if (strcmp(t->room, room) != 0)
        return avp_error_set(err, AVP_ERR_WRONG_ROOM, "token: for room \"%s\", not \"%s\"",
                             t->room, room);
    if (!avp_role_name(role) || !avp_role_allows(t->role, role))
        return avp_error_set(err, AVP_ERR_WRONG_ROLE, "token: grants %s, not %s",
                             avp_role_name(t->role), avp_role_name(role) ? avp_role_name(role) : "?");
    if ((role & AVP_ROLE_SPEAKER) && (!avatar || strcmp(t->avatar, avatar) != 0))
        return avp_error_set(err, AVP_ERR_WRONG_AVATAR, "token: for avatar \"%s\", not \"%s\"",
                             t->avatar, avatar ? avatar : "");
    return 0;
}
