/* http: /healthz, /metrics and the static mounts (see http.h). */
#include "http.h"
#include "metrics.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ==== Dynamic endpoints ==== */

static int begin_response(struct lws *wsi, avd_http_session *s)
{
    unsigned char buf[LWS_PRE + 1024], *start = buf + LWS_PRE, *p = start,
                  *end = buf + sizeof buf - 1;
    if (lws_add_http_common_headers(wsi, (unsigned int)s->status, s->content_type,
                                    (lws_filepos_t)s->len, &p, end) ||
        lws_add_http_header_by_token(wsi, WSI_TOKEN_HTTP_CACHE_CONTROL,
                                     (const unsigned char *)"no-store", 8, &p, end) ||
        lws_finalize_write_http_header(wsi, start, &p, end))
        return 1;
    lws_callback_on_writable(wsi);
    return 0;
}

static int answer(struct lws *wsi, avd_http_session *s, const char *path)
{
    s->status = HTTP_STATUS_OK;
    if (strcmp(path, "/healthz") == 0) {
        s->content_type = "application/json";
        s->body = strdup("{\"status\":\"ok\"}\n");
        s->len = s->body ? strlen(s->body) : 0;
    } else if (strcmp(path, "/metrics") == 0) {
        s->content_type = "text/plain; version=0.0.4";
        s->body = avd_metrics_render(&s->len);
    } else {
        return lws_return_http_status(wsi, HTTP_STATUS_NOT_FOUND, NULL) ||
               lws_http_transaction_completed(wsi);
    }
    if (!s->body)
        return lws_return_http_status(wsi, HTTP_STATUS_INTERNAL_SERVER_ERROR, NULL);
    return begin_response(wsi, s);
}

static int write_body(struct lws *wsi, avd_http_session *s)
{
    size_t chunk = s->len - s->sent > 16384 ? 16384 : s->len - s->sent;
    unsigned char *buf = malloc(LWS_PRE + chunk + 1);
    if (!buf)
        return -1;
    memcpy(buf + LWS_PRE, s->body + s->sent, chunk);
    int final = s->sent + chunk == s->len;
    int n = lws_write(wsi, buf + LWS_PRE, chunk, final ? LWS_WRITE_HTTP_FINAL : LWS_WRITE_HTTP);
    free(buf);
    if (n < (int)chunk)
        return -1;
    s->sent += chunk;
    if (!final) {
        lws_callback_on_writable(wsi);
        return 0;
    }
    return lws_http_transaction_completed(wsi) ? -1 : 0;
}

int avd_http_callback(struct lws *wsi, enum lws_callback_reasons reason, void *user,
                      void *in, size_t len)
{
    avd_http_session *s = user;
    switch (reason) {
    case LWS_CALLBACK_HTTP: {
        /* `in` is the path below the mountpoint; the mountpoint is the full path. */
        char path[128];
        int n = lws_hdr_copy(wsi, path, sizeof path, WSI_TOKEN_GET_URI);
        if (n < 0)
            return lws_return_http_status(wsi, HTTP_STATUS_BAD_REQUEST, NULL);
        char *q = strchr(path, '?');
        if (q)
            *q = '\0';
        memset(s, 0, sizeof *s);
        return answer(wsi, s, path);
    }
    case LWS_CALLBACK_HTTP_WRITEABLE:
        if (!s || !s->body)
            break;
        return write_body(wsi, s);
    case LWS_CALLBACK_CLOSED_HTTP:
    case LWS_CALLBACK_HTTP_DROP_PROTOCOL:
        if (s) {
            free(s->body);
            s->body = NULL;
        }
        break;
    default:
        break;
    }
    return lws_callback_http_dummy(wsi, reason, user, in, len);
}

/* ==== Mounts ==== */

/* Types lws does not know: motion clips (BVH is text) and ES modules by
 * their other extension; without them lws answers 415. */
static const struct lws_protocol_vhost_options mime_mjs = {NULL, NULL, ".mjs", "text/javascript"};
static const struct lws_protocol_vhost_options mime_bvh = {&mime_mjs, NULL, ".bvh", "text/plain"};

static struct lws_http_mount *mount(const char *point, const char *origin, const char *def,
                                    unsigned char proto, const char *protocol)
{
    struct lws_http_mount *m = calloc(1, sizeof *m);
    if (!m)
        return NULL;
    m->mountpoint = strdup(point);
    m->origin = origin ? strdup(origin) : NULL;
    m->def = def;
    m->protocol = protocol;
    m->origin_protocol = proto;
    m->mountpoint_len = (unsigned char)strlen(point);
    m->extra_mimetypes = &mime_bvh;
    return m;
}

struct lws_http_mount *avd_http_mounts(const char *web_root, int nrooms,
                                       const char *const *room_names,
                                       const char *const *library_dirs)
{
    struct lws_http_mount *head = NULL, **tail = &head;
#define ADD(m_) do { struct lws_http_mount *m__ = (m_); if (m__) { *tail = m__; tail = (struct lws_http_mount **)&m__->mount_next; } } while (0)
    ADD(mount("/healthz", AVD_HTTP_PROTOCOL, NULL, LWSMPRO_CALLBACK, AVD_HTTP_PROTOCOL));
    ADD(mount("/metrics", AVD_HTTP_PROTOCOL, NULL, LWSMPRO_CALLBACK, AVD_HTTP_PROTOCOL));
    for (int i = 0; i < nrooms; i++) {
        char point[256];
        snprintf(point, sizeof point, "/library/%s", room_names[i]);
        ADD(mount(point, library_dirs[i], "manifest.json", LWSMPRO_FILE, NULL));
    }
    ADD(mount("/", web_root, "index.html", LWSMPRO_FILE, NULL));
#undef ADD
    return head;
}

void avd_http_mounts_free(struct lws_http_mount *m)
{
    while (m) {
        struct lws_http_mount *next = (struct lws_http_mount *)m->mount_next;
        free((char *)m->mountpoint);
        free((char *)m->origin);
        free(m);
        m = next;
    }
}

int avd_http_mounts_set_library(struct lws_http_mount *head, const char *room, const char *dir)
{
    char point[256];
    snprintf(point, sizeof point, "/library/%s", room);
    struct lws_http_mount *m = head, *last = NULL;
    for (; m; last = m, m = (struct lws_http_mount *)m->mount_next)
        if (strcmp(m->mountpoint, point) == 0) {
            char *origin = strdup(dir);
            if (!origin)
                return -1;
            free((char *)m->origin);
            m->origin = origin;
            return 0;
        }
    m = mount(point, dir, "manifest.json", LWSMPRO_FILE, NULL);
    if (!m || !last)
        return -1;
    last->mount_next = m;
    return 0;
}
