/* admission: who may open a connection, and the answer to those who may
 * not. Every accepted socket counts from accept on (avatar_sockets), HTTP
 * or WebSocket, before or after hello, so max_connections bounds what the
 * daemon really holds. A refused client is told why in plain HTTP — a
 * status, a Retry-After where waiting helps, and a body whose first word is
 * the reason (PROTOCOL.md, "Refused connections") — then the socket is
 * closed; only a flood far past the limits gets a canned answer at accept.
 * Refusals are logged at info, at most one line per reason a second.
 *
 * Owned by the loop thread (lws callbacks); the state lives in avd_server.
 */
#ifndef AVD_ADMISSION_H
#define AVD_ADMISSION_H

#include <libwebsockets.h>
#include <stdint.h>

struct avd_server;

typedef enum avd_refusal {
    AVD_REFUSE_NONE,
    AVD_REFUSE_SUBPROTOCOL,   /* 400: the upgrade does not offer avatar.v1 */
    AVD_REFUSE_ORIGIN,        /* 403: Origin not in allowed_origins */
    AVD_REFUSE_RATE,          /* 429: limits.connections_per_ip */
    AVD_REFUSE_FULL,          /* 503: limits.max_connections */
    AVD_REFUSE_STOPPING,      /* 503: shutting down */
    AVD_REFUSE_KINDS
} avd_refusal;

/* The daemon's admission state (in avd_server). */
typedef struct avd_admission {
    long sockets;                       /* accepted and not yet closed */
    unsigned char *fd_state;            /* by fd: standing noted at accept */
    int nfd_state;
    uint64_t log_second[AVD_REFUSE_KINDS]; /* the second of the last log line per reason */
    unsigned held_back[AVD_REFUSE_KINDS];  /* refusals not logged since */
} avd_admission;

/* The reason's name, as the first word of the refusal's body. */
const char *avd_refusal_name(avd_refusal r);

/* LWS_CALLBACK_FILTER_NETWORK_CONNECTION: counts the address's rate and
 * notes this socket's standing; returns 1 to close it at once (a flood). */
int avd_admission_accept(struct avd_server *srv, const struct lws_filter_network_conn_args *a);
/* LWS_CALLBACK_WSI_CREATE / _DESTROY of accepted sockets: the socket count. */
void avd_admission_socket(struct avd_server *srv, int delta);
/* LWS_CALLBACK_HTTP_CONFIRM_UPGRADE: 0 to go on with the WebSocket, else
 * the refusal has been written and the return value is lws's to close. */
int avd_admission_upgrade(struct lws *wsi);
/* LWS_CALLBACK_FILTER_HTTP_CONNECTION: the same for a plain HTTP request. */
int avd_admission_http(struct lws *wsi);

#endif
