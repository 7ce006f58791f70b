/* http: the daemon's plain HTTP side, on the same port as the WebSockets:
 * the web client's static files at /, each room's library at
 * /library/ROOM/ (manifest.json and clips/), /healthz and /metrics.
 *
 * Static files are lws file mounts; /healthz and /metrics are answered by the
 * "avatar-http" protocol's callback. Runs on the loop thread.
 */
#ifndef AVD_HTTP_H
#define AVD_HTTP_H

#include <libwebsockets.h>

#define AVD_HTTP_PROTOCOL "avatar-http"

/* Per-connection state of an /healthz or /metrics request (loop thread). */
typedef struct avd_http_session {
    char *body;
    size_t len, sent;
    const char *content_type;
    int status;
} avd_http_session;

int avd_http_callback(struct lws *wsi, enum lws_callback_reasons reason, void *user,
                      void *in, size_t len);

/* A linked list of mounts for the web root, the API paths and the rooms'
 * libraries; freed with avd_http_mounts_free. */
struct lws_http_mount *avd_http_mounts(const char *web_root, int nrooms,
                                       const char *const *room_names,
                                       const char *const *library_dirs);
void avd_http_mounts_free(struct lws_http_mount *m);
/* Points /library/ROOM at dir from the next request on, adding the mount if
 * the room is new (a reload; lws walks our list at each request). */
int avd_http_mounts_set_library(struct lws_http_mount *head, const char *room, const char *dir);

#endif
