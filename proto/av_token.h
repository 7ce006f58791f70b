/* av_token: the join tokens of avatar.v1 (PROTOCOL.md, "Tokens").
 *
 * A world's backend, which knows its users, mints a token for one room, one
 * avatar and one role, valid until an expiry time; the daemon, holding the
 * same secret, verifies it at hello. The token is
 *
 *   base64url(payload) "." base64url(HMAC-SHA256(secret, base64url(payload)))
 *
 * with payload the compact JSON {"v":1,"room":R,"avatar":A,"role":O,"exp":E}
 * (avatar omitted for a listener token, E in Unix seconds) and base64url
 * without padding (RFC 4648 §5). The MAC covers the payload's text as sent,
 * so nobody has to re-serialise JSON the same way to check it; it is
 * compared in constant time (CRYPTO_memcmp) before the payload is read.
 *
 * Verification says whether the token is genuine and current; whether it
 * fits the hello (room, avatar, role) is avp_token_check's job.
 */
#ifndef AV_TOKEN_H
#define AV_TOKEN_H

#include "av_proto.h"

#include <stdint.h>

#define AVP_TOKEN_VERSION 1

typedef struct avp_token {
    char room[AVP_NAME_MAX + 1];     /* identifier */
    char avatar[AVP_NAME_MAX + 1];   /* label; "" in a listener token */
    avp_role role;                   /* the most the token allows */
    int64_t expires;                 /* Unix seconds; invalid from that second on */
} avp_token;

typedef enum avp_token_status {
    AVP_TOKEN_OK = 0,
    AVP_TOKEN_MALFORMED,     /* not two base64url parts, or the payload is wrong */
    AVP_TOKEN_BAD_MAC,       /* not minted with this secret, or altered */
    AVP_TOKEN_EXPIRED,
} avp_token_status;

/* Writes the token for t into out (cap bytes with its NUL; AVP_TOKEN_MAX + 1
 * is always enough). 0, or -1 with err (a field out of range, an empty
 * secret). */
int avp_token_mint(const avp_token *t, const void *secret, size_t secret_len, char *out,
                   size_t cap, avp_error *err);

/* Checks token against secret at time now (Unix seconds) and fills *out.
 * On failure err->code is AVP_ERR_BAD_TOKEN or AVP_ERR_TOKEN_EXPIRED, the
 * codes the daemon sends. An expired token still fills *out. */
avp_token_status avp_token_verify(const char *token, const void *secret, size_t secret_len,
                                  int64_t now, avp_token *out, avp_error *err);

/* Whether a verified token lets a hello in: same room, same avatar (for a
 * role that speaks), a role it grants. 0, or -1 with AVP_ERR_WRONG_ROOM,
 * AVP_ERR_WRONG_AVATAR or AVP_ERR_WRONG_ROLE. avatar may be NULL for a
 * listener. */
int avp_token_check(const avp_token *t, const char *room, const char *avatar, avp_role role,
                    avp_error *err);

#endif
