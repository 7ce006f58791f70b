/* admission: who may open a connection, and the answer to those who may
 * not. Every accepted socket counts from accept on (avatar_sockets), HTTP
 * or WebSocket, before or after hello, so max_connections bounds what the
 * daemon really holds. A refused client is told why in plain HTTP — a
 * status, a Retry-After where waiting helps, and a body whose first word is
 * the reason (PROTOCOL.md, "Refused connections") — then the socket is
 * closed; only a flood far past the limits gets a canned answer at accept.
 * Refusals are logged at info, at most one line per reason a second.
 *
 * Owned by the loop thread (lws callbacks); the state lives in avd_server,
 * which keeps its cfg and stopping current.
 */
#ifndef AVD_ADMISSION_H
#define AVD_ADMISSION_H

#include <libwebsockets.h>
#include <stdint.h>

#include "config.h"
#include "refusal.h"

/* The daemon's admission state (in avd_server). */
typedef struct avd_admission {
    const avd_config *cfg;              /* the config in force (the server keeps it so) */
    int stopping;                       /* the server is shutting down */
    long sockets;                       /* accepted and not yet closed */
    unsigned char *fd_state;            /* by fd: standing noted at accept */
    int nfd_state;
    uint64_t log_second[AVD_REFUSE_KINDS]; /* the second of the last log line per reason */
    unsigned held_back[AVD_REFUSE_KINDS];  /* refusals not logged since */
    /* new connections per address in the current second (per-IP rate) */
    struct { char ip[48]; uint32_t count; uint64_t second; } ip_rate[256];
} avd_admission;

/* LWS_CALLBACK_FILTER_NETWORK_CONNECTION: counts the address's rate and
 * notes this socket's standing; returns 1 to close it at once (a flood). */
int avd_admission_accept(avd_admission *adm, const struct lws_filter_network_conn_args *a);
/* LWS_CALLBACK_WSI_CREATE / _DESTROY of accepted sockets: the socket count. */
void avd_admission_socket(avd_admission *adm, int delta);
/* LWS_CALLBACK_HTTP_CONFIRM_UPGRADE: 0 to go on with the WebSocket, else
 * the refusal has been written and the return value is lws's to close. */
int avd_admission_upgrade(avd_admission *adm, struct lws *wsi);
/* LWS_CALLBACK_FILTER_HTTP_CONNECTION: the same for a plain HTTP request. */
int avd_admission_http(avd_admission *adm, struct lws *wsi);

#endif
