/* refusal: why a connection was refused, as a name, an HTTP status and
 * whether waiting helps (PROTOCOL.md, "Refused connections"). A leaf: the
 * admission checks (admission.h) refuse with these, /metrics (metrics.c)
 * counts by them.
 */
#ifndef AVD_REFUSAL_H
#define AVD_REFUSAL_H

typedef enum avd_refusal {
    AVD_REFUSE_NONE,
    AVD_REFUSE_SUBPROTOCOL,   /* 400: the upgrade does not offer avatar.v1 */
    AVD_REFUSE_ORIGIN,        /* 403: Origin not in allowed_origins */
    AVD_REFUSE_RATE,          /* 429: limits.connections_per_ip */
    AVD_REFUSE_FULL,          /* 503: limits.max_connections */
    AVD_REFUSE_STOPPING,      /* 503: shutting down */
    AVD_REFUSE_KINDS
} avd_refusal;

/* The reason's name, as the first word of the refusal's body. */
const char *avd_refusal_name(avd_refusal r);
/* Its HTTP status, and whether Retry-After: 1 goes with it. */
unsigned avd_refusal_status(avd_refusal r);
int avd_refusal_retry(avd_refusal r);

#endif
