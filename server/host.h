/* host: what a session needs of the daemon that holds it, and nothing more.
 *
 * A session (session.h) reads the config in force, hands its speaker to
 * the workers, finds its room by name, takes a speaker key, and says when
 * it opens and closes. The server (server.h) is the host: avd_server begins
 * with an avd_host, and the libwebsockets context's user pointer is it, so
 * a session finds its host from its wsi. Sessions never see the server's
 * other state, and the server's code above sessions (server.c) is the only
 * side that knows both. Loop thread only.
 */
#ifndef AVD_HOST_H
#define AVD_HOST_H

#include <stdint.h>

#include "av_proto_msg.h"
#include "config.h"
#include "room.h"
#include "worker.h"

struct avd_rtp_ingest;

typedef struct avd_host avd_host;

struct avd_host {
    const avd_config *cfg;  /* in force (a reload replaces it) */
    avd_workers *workers;   /* NULL once shutdown has stopped them */
    int nsessions;          /* open sessions */
    int stopping;           /* shutting down: no new sessions */
    /* The room named, created on first join where the config says so; NULL if none. */
    avd_room *(*room)(avd_host *h, const char *name);
    /* A speaker key for s (results name it), and its end. */
    uint32_t (*register_key)(avd_host *h, avd_session *s);
    void (*unregister_key)(avd_host *h, uint32_t key);
    /* s opened (it counts in nsessions; returns its serial, for its id) / closed. */
    unsigned long long (*opened)(avd_host *h, avd_session *s);
    void (*closed)(avd_host *h, avd_session *s);
    /* Gateways (gateway.h, issue 20): the RTP listeners (NULL: ingest off),
     * what a session hands on of the messages about streams (a declare, an
     * undeclare, a style or gesture naming an SSRC), and that it is closing
     * (its streams end). The server plugs in gateway.c here. */
    struct avd_rtp_ingest *rtp;
    void (*gateway_message)(avd_host *h, avd_session *s, const avp_msg *m);
    void (*gateway_closed)(avd_host *h, avd_session *s);
};

#endif
