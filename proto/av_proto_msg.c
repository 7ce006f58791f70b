/* av_proto_msg: validating and building avatar.v1's JSON messages (see
 * av_proto_msg.h). One validator per message type reads a jansson object
 * into the struct; the builders write the struct back as JSON and run the
 * same validator on the result, so the two can never disagree.
 */
#include "av_proto_msg.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ==== Reading fields ==== */

/* Where a field is read: the message type and the path of its object. */
typedef struct vp {
    const char *type;
    const char *pfx;         /* "" or e.g. "room.avatars[2]." */
    avp_error *err;
} vp;

__attribute__((format(printf, 3, 4)))
static int bad(const vp *p, const char *key, const char *fmt, ...)
{
    char what[160];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(what, sizeof what, fmt, ap);
    va_end(ap);
    return avp_error_set(p->err, AVP_ERR_BAD_MESSAGE, "%s: field '%s%s' %s", p->type, p->pfx,
                         key, what);
}

/* A field's value; NULL when absent or null (the same thing in v1). */
static json_t *opt(json_t *o, const char *key)
{
    json_t *v = json_object_get(o, key);
    return json_is_null(v) ? NULL : v;
}

enum strkind { S_IDENT, S_LABEL, S_TEXT, S_ANY };

static int check_str(const vp *p, const char *key, json_t *v, enum strkind kind, size_t max,
                     const char **out)
{
    if (!json_is_string(v))
        return bad(p, key, "must be a string");
    const char *s = json_string_value(v);
    switch (kind) {
    case S_IDENT:
        if (!avp_ident_ok(s))
            return bad(p, key, "must be 1 to %d characters of A-Z a-z 0-9 _ . -", AVP_NAME_MAX);
        break;
    case S_LABEL:
    case S_TEXT:
        if (!avp_label_ok(s, max))
            return bad(p, key, "must be 1 to %zu bytes without control characters", max);
        break;
    case S_ANY:
        if (strlen(s) > max)
            return bad(p, key, "must be at most %zu bytes", max);
        break;
    }
    *out = s;
    return 0;
}

/* Integers may come as integral reals ("5.0"): a JS peer cannot tell them apart. */
static int check_uint(const vp *p, const char *key, json_t *v, uint64_t min, uint64_t max,
                      uint64_t *out)
{
    int ok = 0;
    uint64_t u = 0;
    if (json_is_integer(v)) {
        json_int_t i = json_integer_value(v);
        ok = i >= 0 && (uint64_t)i >= min && (uint64_t)i <= max;
        u = (uint64_t)i;
    } else if (json_is_real(v)) {
        double d = json_real_value(v);
        ok = d == floor(d) && d >= (double)min && d <= (double)max;
        u = ok ? (uint64_t)d : 0;
    }
    if (!ok)
        return bad(p, key, "must be an integer from %llu to %llu", (unsigned long long)min,
                   (unsigned long long)max);
    *out = u;
    return 0;
}

static int check_num(const vp *p, const char *key, json_t *v, double min, double max,
                     int open_min, double *out)
{
    double d = json_is_number(v) ? json_number_value(v) : NAN;
    if (!(d >= min && d <= max) || (open_min && d == min))
        return bad(p, key, "must be a number %s %g and <= %g", open_min ? ">" : ">=", min, max);
    *out = d;
    return 0;
}

/* The getters: -1 on error, 0 when absent (and not required), 1 when read. */

static int present(const vp *p, json_t *o, const char *key, int required, json_t **v)
{
    *v = opt(o, key);
    if (*v)
        return 1;
    return required ? bad(p, key, "is missing") : 0;
}

static int get_str(const vp *p, json_t *o, const char *key, int required, enum strkind kind,
                   size_t max, const char **out)
{
    json_t *v;
    int r = present(p, o, key, required, &v);
    return r == 1 ? (check_str(p, key, v, kind, max, out) ? -1 : 1) : r;
}

static int get_uint(const vp *p, json_t *o, const char *key, int required, uint64_t min,
                    uint64_t max, uint64_t *out)
{
    json_t *v;
    int r = present(p, o, key, required, &v);
    return r == 1 ? (check_uint(p, key, v, min, max, out) ? -1 : 1) : r;
}

static int get_u32(const vp *p, json_t *o, const char *key, int required, uint32_t *out)
{
    uint64_t u;
    int r = get_uint(p, o, key, required, 0, UINT32_MAX, &u);
    if (r == 1)
        *out = (uint32_t)u;
    return r;
}

static int get_time(const vp *p, json_t *o, const char *key, uint64_t *out)
{
    return get_uint(p, o, key, 1, 0, AVP_TIME_MAX, out);
}

static int get_num(const vp *p, json_t *o, const char *key, double min, double max,
                   int open_min, double *out)
{
    json_t *v;
    int r = present(p, o, key, 1, &v);
    return r == 1 ? (check_num(p, key, v, min, max, open_min, out) ? -1 : 1) : r;
}

static int get_bool(const vp *p, json_t *o, const char *key, int required, int *out)
{
    json_t *v;
    int r = present(p, o, key, required, &v);
    if (r != 1)
        return r;
    if (!json_is_boolean(v))
        return bad(p, key, "must be true or false");
    *out = json_is_true(v);
    return 1;
}

static int get_role(const vp *p, json_t *o, const char *key, avp_role *out)
{
    const char *s;
    if (get_str(p, o, key, 1, S_ANY, AVP_NAME_MAX, &s) < 0)
        return -1;
    if (avp_role_parse(s, out))
        return bad(p, key, "must be \"speaker\", \"listener\", \"both\" or \"gateway\"");
    return 1;
}

static int get_object(const vp *p, json_t *o, const char *key, json_t **out)
{
    if (present(p, o, key, 1, out) < 0)
        return -1;
    return json_is_object(*out) ? 1 : bad(p, key, "must be an object");
}

/* An array of at most max entries; 0 (and *out NULL) when absent. */
static int get_array(const vp *p, json_t *o, const char *key, int required, size_t max,
                     json_t **out)
{
    int r = present(p, o, key, required, out);
    if (r != 1)
        return r;
    if (!json_is_array(*out) || json_array_size(*out) > max)
        return bad(p, key, "must be an array of at most %zu entries", max);
    return 1;
}

/* A request's optional id (a label), which the error answering it echoes. */
static int get_request_id(const vp *p, json_t *o, const char **out)
{
    return get_str(p, o, "id", 0, S_LABEL, AVP_REQUEST_ID_MAX, out) < 0 ? -1 : 0;
}

/* ==== Client → server ==== */

static int parse_hello(const vp *p, json_t *o, avp_msg *m)
{
    avp_hello *h = &m->hello;
    if (get_str(p, o, "room", 1, S_IDENT, 0, &h->room) < 0 || get_role(p, o, "role", &h->role) < 0)
        return -1;
    int r = get_str(p, o, "avatar", 0, S_LABEL, AVP_NAME_MAX, &h->avatar);
    if (r < 0)
        return -1;
    if (r == 0 && (h->role & AVP_ROLE_SPEAKER))
        return bad(p, "avatar", "is missing (a %s speaks for an avatar)", avp_role_name(h->role));
    if (get_str(p, o, "token", 0, S_TEXT, AVP_TOKEN_MAX, &h->token) < 0 ||
        get_str(p, o, "client", 0, S_LABEL, AVP_CLIENT_MAX, &h->client) < 0 ||
        get_bool(p, o, "telemetry", 0, &h->telemetry) < 0 ||
        get_bool(p, o, "batch", 0, &h->batch) < 0)
        return -1;
    return 0;
}

static int parse_style(const vp *p, json_t *o, avp_msg *m)
{
    json_t *w;
    if (get_object(p, o, "weights", &w) < 0)
        return -1;
    size_t n = json_object_size(w);
    if (n > AVP_STYLES_MAX)
        return bad(p, "weights", "has %zu tones, more than %d", n, AVP_STYLES_MAX);
    avp_weight *ws = calloc(n ? n : 1, sizeof *ws);
    if (!ws)
        return avp_error_set(p->err, AVP_ERR_INTERNAL, "style: out of memory");
    m->mem_[0] = ws;
    vp q = {p->type, "weights.", p->err};
    const char *key;
    json_t *v;
    size_t i = 0;
    json_object_foreach(w, key, v) {
        if (!avp_ident_ok(key))
            return bad(p, "weights", "has a tone name that is not 1 to %d characters of "
                       "A-Z a-z 0-9 _ . -", AVP_NAME_MAX);
        ws[i].name = key;
        if (check_num(&q, key, v, 0, 1, 0, &ws[i].weight))
            return -1;
        i++;
    }
    m->style.count = n;
    m->style.weights = ws;
    int r = get_u32(p, o, "ssrc", 0, &m->style.ssrc);
    if (r < 0)
        return -1;
    m->style.has_ssrc = r;
    return get_request_id(p, o, &m->style.id);
}

static int parse_gesture(const vp *p, json_t *o, avp_msg *m)
{
    if (get_str(p, o, "name", 1, S_IDENT, 0, &m->gesture.name) < 0)
        return -1;
    int r = get_u32(p, o, "ssrc", 0, &m->gesture.ssrc);
    if (r < 0)
        return -1;
    m->gesture.has_ssrc = r;
    return get_request_id(p, o, &m->gesture.id);
}

int avp_source_split(const char *source, char *host_out, size_t cap, unsigned *port)
{
    const char *colon = strrchr(source, ':'), *h = source, *he = colon;
    if (!colon || colon == source || !colon[1] || strlen(colon + 1) > 5)
        return -1;
    if (source[0] == '[') { /* [v6]:port */
        if (colon[-1] != ']')
            return -1;
        h = source + 1;
        he = colon - 1;
    } else if (memchr(source, ':', (size_t)(colon - source))) {
        return -1; /* a bare IPv6 address: its port would be ambiguous */
    }
    unsigned v = 0;
    for (const char *d = colon + 1; *d; d++) {
        if (*d < '0' || *d > '9')
            return -1;
        v = v * 10 + (unsigned)(*d - '0');
    }
    size_t n = (size_t)(he - h);
    if (v == 0 || v > 65535 || n == 0 || n >= cap || memchr(h, ']', n) || memchr(h, '[', n))
        return -1;
    memcpy(host_out, h, n);
    host_out[n] = 0;
    *port = v;
    return 0;
}

static int parse_declare(const vp *p, json_t *o, avp_msg *m)
{
    avp_declare *d = &m->declare;
    uint64_t pt;
    if (get_u32(p, o, "ssrc", 1, &d->ssrc) < 0 ||
        get_str(p, o, "room", 0, S_IDENT, 0, &d->room) < 0 ||
        get_str(p, o, "avatar", 1, S_LABEL, AVP_NAME_MAX, &d->avatar) < 0 ||
        get_uint(p, o, "payload_type", 1, 0, 127, &pt) < 0 ||
        get_str(p, o, "source", 1, S_TEXT, AVP_SOURCE_MAX, &d->source) < 0)
        return -1;
    d->payload_type = (uint32_t)pt;
    char host[AVP_SOURCE_MAX + 1];
    unsigned port;
    if (avp_source_split(d->source, host, sizeof host, &port) != 0)
        return bad(p, "source", "must be \"host:port\" (\"[IPv6]:port\"), port 1 to 65535");
    return get_request_id(p, o, &d->id);
}

static int parse_undeclare(const vp *p, json_t *o, avp_msg *m)
{
    if (get_u32(p, o, "ssrc", 1, &m->undeclare.ssrc) < 0)
        return -1;
    return get_request_id(p, o, &m->undeclare.id);
}

static int parse_ping(const vp *p, json_t *o, avp_msg *m)
{
    return get_num(p, o, "client_time", -DBL_MAX, DBL_MAX, 0, &m->ping.client_time) < 0 ? -1 : 0;
}

/* ==== Server → client ==== */

static int parse_avatar(const vp *p, json_t *o, avp_avatar *a)
{
    if (get_u32(p, o, "id", 1, &a->id) < 0 ||
        get_str(p, o, "name", 1, S_LABEL, AVP_NAME_MAX, &a->name) < 0 ||
        get_bool(p, o, "speaking", 1, &a->speaking) < 0)
        return -1;
    int n = !!opt(o, "segment") + !!opt(o, "frame") + !!opt(o, "start_time");
    a->has_state = n > 0;
    if (n == 0)
        return 0;
    if (get_u32(p, o, "segment", 1, &a->segment) < 0 || get_u32(p, o, "frame", 1, &a->frame) < 0 ||
        get_time(p, o, "start_time", &a->start_time) < 0)
        return -1;
    return 0;
}

/* A list of names into a fresh array kept in m->mem_[slot]. */
static int parse_names(const vp *p, json_t *o, const char *key, enum strkind kind, avp_msg *m,
                       int slot, size_t *count, const char *const **out)
{
    json_t *a;
    int r = get_array(p, o, key, 0, AVP_LIST_MAX, &a);
    *count = 0;
    *out = NULL;
    if (r <= 0)
        return r;
    size_t n = json_array_size(a);
    const char **names = calloc(n ? n : 1, sizeof *names);
    if (!names)
        return avp_error_set(p->err, AVP_ERR_INTERNAL, "%s: out of memory", p->type);
    m->mem_[slot] = names;
    for (size_t i = 0; i < n; i++) {
        char k[48];
        snprintf(k, sizeof k, "%s[%zu]", key, i);
        if (check_str(p, k, json_array_get(a, i), kind, AVP_NAME_MAX, &names[i]))
            return -1;
    }
    *count = n;
    *out = names;
    return 1;
}

static int parse_room(const vp *p, json_t *o, avp_msg *m)
{
    avp_welcome *w = &m->welcome;
    json_t *room, *list;
    if (get_object(p, o, "room", &room) < 0)
        return -1;
    vp q = {p->type, "room.", p->err};
    if (get_str(&q, room, "name", 1, S_IDENT, 0, &w->room) < 0 ||
        get_array(&q, room, "avatars", 1, AVP_ROOM_AVATARS_MAX, &list) < 0)
        return -1;
    size_t n = json_array_size(list);
    avp_avatar *av = calloc(n ? n : 1, sizeof *av);
    if (!av)
        return avp_error_set(p->err, AVP_ERR_INTERNAL, "welcome: out of memory");
    m->mem_[0] = av;
    for (size_t i = 0; i < n; i++) {
        char pfx[48], key[32];
        snprintf(key, sizeof key, "avatars[%zu]", i);
        json_t *e = json_array_get(list, i);
        if (!json_is_object(e))
            return bad(&q, key, "must be an object");
        snprintf(pfx, sizeof pfx, "room.%s.", key);
        vp r = {p->type, pfx, p->err};
        if (parse_avatar(&r, e, &av[i]))
            return -1;
    }
    w->navatars = n;
    w->avatars = av;
    return 0;
}

static int parse_library(const vp *p, json_t *o, avp_library_info *lib)
{
    json_t *l;
    if (get_object(p, o, "library", &l) < 0)
        return -1;
    vp q = {p->type, "library.", p->err};
    if (get_str(&q, l, "name", 1, S_LABEL, AVP_NAME_MAX, &lib->name) < 0 ||
        get_str(&q, l, "url", 1, S_TEXT, AVP_TEXT_MAX, &lib->url) < 0 ||
        get_str(&q, l, "hash", 1, S_TEXT, AVP_TEXT_MAX, &lib->hash) < 0 ||
        get_num(&q, l, "fps", 0, 1000, 1, &lib->fps) < 0 ||
        get_u32(&q, l, "segments", 1, &lib->segments) < 0)
        return -1;
    return 0;
}

static int parse_welcome(const vp *p, json_t *o, avp_msg *m)
{
    avp_welcome *w = &m->welcome;
    uint64_t u[3];
    if (get_str(p, o, "session", 1, S_LABEL, AVP_NAME_MAX, &w->session) < 0 ||
        get_time(p, o, "server_time", &w->server_time) < 0 ||
        get_uint(p, o, "lookahead_us", 1, 0, AVP_DELAY_MAX, &u[0]) < 0 ||
        get_uint(p, o, "playout_delay_us", 1, 0, AVP_DELAY_MAX, &u[1]) < 0 ||
        get_uint(p, o, "max_message_bytes", 1, AVP_MESSAGE_MIN, UINT32_MAX, &u[2]) < 0 ||
        get_role(p, o, "role", &w->role) < 0)
        return -1;
    w->lookahead_us = (uint32_t)u[0];
    w->playout_delay_us = (uint32_t)u[1];
    w->max_message_bytes = (uint32_t)u[2];
    int r = get_u32(p, o, "avatar_id", 0, &w->avatar_id);
    if (r < 0)
        return -1;
    if (r == 0 && (w->role & AVP_ROLE_SPEAKER))
        return bad(p, "avatar_id", "is missing (role %s has an avatar)", avp_role_name(w->role));
    w->has_avatar_id = r;
    if (get_bool(p, o, "relay", 1, &w->relay) < 0 || parse_room(p, o, m) ||
        parse_library(p, o, &w->library) ||
        parse_names(p, o, "styles", S_IDENT, m, 1, &w->nstyles, &w->styles) < 0 ||
        parse_names(p, o, "gestures", S_IDENT, m, 2, &w->ngestures, &w->gestures) < 0 ||
        parse_names(p, o, "keywords", S_LABEL, m, 3, &w->nkeywords, &w->keywords) < 0)
        return -1;
    return 0;
}

static int parse_joined(const vp *p, json_t *o, avp_msg *m)
{
    json_t *a;
    if (get_object(p, o, "avatar", &a) < 0)
        return -1;
    vp q = {p->type, "avatar.", p->err};
    return parse_avatar(&q, a, &m->joined.avatar);
}

static int parse_left(const vp *p, json_t *o, avp_msg *m)
{
    return get_u32(p, o, "avatar", 1, &m->left.avatar) < 0 ? -1 : 0;
}

static int parse_speaking(const vp *p, json_t *o, avp_msg *m)
{
    avp_speaking *s = &m->speaking;
    if (get_u32(p, o, "avatar", 1, &s->avatar) < 0 ||
        get_bool(p, o, "speaking", 1, &s->speaking) < 0 || get_time(p, o, "time", &s->time) < 0)
        return -1;
    return 0;
}

static int parse_keyword(const vp *p, json_t *o, avp_msg *m)
{
    avp_keyword *k = &m->keyword;
    if (get_u32(p, o, "avatar", 1, &k->avatar) < 0 ||
        get_str(p, o, "word", 1, S_LABEL, AVP_NAME_MAX, &k->word) < 0 ||
        get_time(p, o, "time", &k->time) < 0 || get_time(p, o, "end_time", &k->end_time) < 0)
        return -1;
    if (k->end_time < k->time)
        return bad(p, "end_time", "must not be before time");
    return 0;
}

static int parse_pong(const vp *p, json_t *o, avp_msg *m)
{
    if (get_num(p, o, "client_time", -DBL_MAX, DBL_MAX, 0, &m->pong.client_time) < 0 ||
        get_time(p, o, "server_time", &m->pong.server_time) < 0)
        return -1;
    return 0;
}

static int parse_declared(const vp *p, json_t *o, avp_msg *m)
{
    avp_declared *d = &m->declared;
    if (get_u32(p, o, "ssrc", 1, &d->ssrc) < 0 || get_u32(p, o, "avatar_id", 1, &d->avatar_id) < 0 ||
        get_str(p, o, "avatar", 1, S_LABEL, AVP_NAME_MAX, &d->avatar) < 0 ||
        get_str(p, o, "room", 1, S_IDENT, 0, &d->room) < 0)
        return -1;
    return get_request_id(p, o, &d->id);
}

static int parse_error(const vp *p, json_t *o, avp_msg *m)
{
    avp_errmsg *e = &m->error;
    uint64_t code;
    if (get_uint(p, o, "code", 1, 1, 65535, &code) < 0 ||
        get_str(p, o, "name", 1, S_IDENT, 0, &e->name) < 0 ||
        get_str(p, o, "message", 1, S_ANY, AVP_TEXT_MAX, &e->message) < 0 ||
        get_bool(p, o, "fatal", 1, &e->fatal) < 0 ||
        get_str(p, o, "id", 0, S_LABEL, AVP_REQUEST_ID_MAX, &e->id) < 0)
        return -1;
    int r = get_u32(p, o, "seq", 0, &e->seq);
    if (r < 0)
        return -1;
    e->has_seq = r == 1;
    e->code = (int)code;
    const char *known = avp_code_name(e->code);
    if (known && strcmp(known, e->name) != 0)
        return bad(p, "name", "is \"%s\" but code %d is \"%s\"", e->name, e->code, known);
    return 0;
}

void avp_msgs_free(avp_msg *m, size_t n)
{
    for (size_t i = 0; m && i < n; i++)
        avp_msg_free(&m[i]);
    free(m);
}

/* A text frame as JSON; NULL (err set) if it is not JSON. */
static json_t *load_text(const char *text, size_t len, avp_error *err)
{
    json_error_t jerr;
    json_t *root = json_loadb(text, len, 0, &jerr);
    if (!root)
        avp_error_set(err, AVP_ERR_BAD_MESSAGE, "message: not JSON: %s (column %d)", jerr.text,
                      jerr.column);
    return root;
}

/* The messages of a parsed frame: an array's elements, or the one object. */
static int parse_messages(json_t *root, avp_dir dir, avp_msg **out, size_t *n, avp_error *err)
{
    int batch = json_is_array(root);
    size_t count = batch ? json_array_size(root) : 1;
    if (count == 0 || count > AVP_BATCH_MAX)
        return avp_error_set(err, AVP_ERR_BAD_MESSAGE,
                             "message batch: holds %zu messages (1 to %d)", count, AVP_BATCH_MAX);
    avp_msg *m = calloc(count, sizeof *m);
    if (!m)
        return avp_error_set(err, AVP_ERR_BAD_MESSAGE, "message: out of memory");
    for (size_t i = 0; i < count; i++) {
        if (avp_msg_from_json(batch ? json_array_get(root, i) : root, dir, &m[i], err) != 0) {
            if (batch && err) { /* err is optional, as for avp_msg_parse */
                char why[sizeof err->msg];
                snprintf(why, sizeof why, "%s", err->msg);
                avp_error_set(err, err->code, "message batch, element %zu: %s", i, why);
            }
            avp_msgs_free(m, i);
            return -1;
        }
    }
    *out = m;
    *n = count;
    return 0;
}

int avp_msgs_parse(const char *text, size_t len, avp_dir dir, avp_msg **out, size_t *n,
                   avp_error *err)
{
    *out = NULL;
    *n = 0;
    json_t *root = load_text(text, len, err);
    if (!root)
        return -1;
    int rc = parse_messages(root, dir, out, n, err);
    json_decref(root);
    return rc;
}

size_t avp_batch_append(char *frame, size_t len, size_t cap, unsigned *count, const char *msg,
                        size_t n)
{
    size_t extra = *count == 1 ? 3 : 1; /* "[" "," "]", or "," */
    if (*count == 0 || *count >= AVP_BATCH_MAX || len > cap || n > cap - len ||
        extra > cap - len - n)
        return 0;
    if (*count == 1) { /* X -> [X */
        memmove(frame + 1, frame, len);
        frame[0] = '[';
        len++;
    } else { /* [X,Y] -> [X,Y */
        len--;
    }
    frame[len++] = ',';
    memcpy(frame + len, msg, n);
    len += n;
    frame[len++] = ']';
    (*count)++;
    return len;
}

/* ==== Building ==== */

static void set_str(json_t *o, const char *key, const char *s)
{
    if (s)
        json_object_set_new(o, key, json_string(s));
}

static void set_int(json_t *o, const char *key, uint64_t v)
{
    /* beyond INT64_MAX it turns negative, which the validator rejects */
    json_object_set_new(o, key, json_integer((json_int_t)v));
}

static void set_real(json_t *o, const char *key, double v)
{
    json_t *r = json_real(v); /* NULL for NaN and infinities: null, which fails validation */
    json_object_set_new(o, key, r ? r : json_null());
}

static void set_bool(json_t *o, const char *key, int v)
{
    json_object_set_new(o, key, json_boolean(v));
}

static void build_hello(json_t *o, const avp_msg *m)
{
    const avp_hello *h = &m->hello;
    set_str(o, "room", h->room);
    set_str(o, "role", avp_role_name(h->role));
    set_str(o, "avatar", h->avatar);
    set_str(o, "token", h->token);
    set_str(o, "client", h->client);
    if (h->telemetry)
        set_bool(o, "telemetry", 1);
    if (h->batch)
        set_bool(o, "batch", 1);
}

static void build_style(json_t *o, const avp_msg *m)
{
    json_t *w = json_object();
    for (size_t i = 0; i < m->style.count; i++)
        if (m->style.weights[i].name)
            set_real(w, m->style.weights[i].name, m->style.weights[i].weight);
    json_object_set_new(o, "weights", w);
    if (m->style.has_ssrc)
        set_int(o, "ssrc", m->style.ssrc);
    set_str(o, "id", m->style.id);
}

static void build_gesture(json_t *o, const avp_msg *m)
{
    set_str(o, "name", m->gesture.name);
    if (m->gesture.has_ssrc)
        set_int(o, "ssrc", m->gesture.ssrc);
    set_str(o, "id", m->gesture.id);
}

static void build_declare(json_t *o, const avp_msg *m)
{
    const avp_declare *d = &m->declare;
    set_int(o, "ssrc", d->ssrc);
    set_str(o, "room", d->room);
    set_str(o, "avatar", d->avatar);
    set_int(o, "payload_type", d->payload_type);
    set_str(o, "source", d->source);
    set_str(o, "id", d->id);
}

static void build_undeclare(json_t *o, const avp_msg *m)
{
    set_int(o, "ssrc", m->undeclare.ssrc);
    set_str(o, "id", m->undeclare.id);
}

static void build_declared(json_t *o, const avp_msg *m)
{
    const avp_declared *d = &m->declared;
    set_int(o, "ssrc", d->ssrc);
    set_int(o, "avatar_id", d->avatar_id);
    set_str(o, "avatar", d->avatar);
    set_str(o, "room", d->room);
    set_str(o, "id", d->id);
}

static void build_ping(json_t *o, const avp_msg *m) { set_real(o, "client_time", m->ping.client_time); }

static json_t *avatar_json(const avp_avatar *a)
{
    json_t *o = json_object();
    set_int(o, "id", a->id);
    set_str(o, "name", a->name);
    set_bool(o, "speaking", a->speaking);
    if (a->has_state) {
        set_int(o, "segment", a->segment);
        set_int(o, "frame", a->frame);
        set_int(o, "start_time", a->start_time);
    }
    return o;
}

static json_t *names_json(const char *const *names, size_t n)
{
    json_t *a = json_array();
    for (size_t i = 0; i < n; i++)
        json_array_append_new(a, names[i] ? json_string(names[i]) : json_null());
    return a;
}

static void build_welcome(json_t *o, const avp_msg *m)
{
    const avp_welcome *w = &m->welcome;
    set_str(o, "session", w->session);
    set_int(o, "server_time", w->server_time);
    set_int(o, "lookahead_us", w->lookahead_us);
    set_int(o, "playout_delay_us", w->playout_delay_us);
    set_int(o, "max_message_bytes", w->max_message_bytes);
    set_str(o, "role", avp_role_name(w->role));
    if (w->has_avatar_id)
        set_int(o, "avatar_id", w->avatar_id);
    set_bool(o, "relay", w->relay);
    json_t *room = json_object(), *avatars = json_array();
    set_str(room, "name", w->room);
    for (size_t i = 0; i < w->navatars; i++)
        json_array_append_new(avatars, avatar_json(&w->avatars[i]));
    json_object_set_new(room, "avatars", avatars);
    json_object_set_new(o, "room", room);
    json_t *lib = json_object();
    set_str(lib, "name", w->library.name);
    set_str(lib, "url", w->library.url);
    set_str(lib, "hash", w->library.hash);
    set_real(lib, "fps", w->library.fps);
    set_int(lib, "segments", w->library.segments);
    json_object_set_new(o, "library", lib);
    json_object_set_new(o, "styles", names_json(w->styles, w->nstyles));
    json_object_set_new(o, "gestures", names_json(w->gestures, w->ngestures));
    json_object_set_new(o, "keywords", names_json(w->keywords, w->nkeywords));
}

static void build_joined(json_t *o, const avp_msg *m)
{
    json_object_set_new(o, "avatar", avatar_json(&m->joined.avatar));
}

static void build_left(json_t *o, const avp_msg *m) { set_int(o, "avatar", m->left.avatar); }

static void build_speaking(json_t *o, const avp_msg *m)
{
    set_int(o, "avatar", m->speaking.avatar);
    set_bool(o, "speaking", m->speaking.speaking);
    set_int(o, "time", m->speaking.time);
}

static void build_keyword(json_t *o, const avp_msg *m)
{
    set_int(o, "avatar", m->keyword.avatar);
    set_str(o, "word", m->keyword.word);
    set_int(o, "time", m->keyword.time);
    set_int(o, "end_time", m->keyword.end_time);
}

static void build_pong(json_t *o, const avp_msg *m)
{
    set_real(o, "client_time", m->pong.client_time);
    set_int(o, "server_time", m->pong.server_time);
}

static void build_error(json_t *o, const avp_msg *m)
{
    set_int(o, "code", (uint64_t)(int64_t)m->error.code);
    set_str(o, "name", m->error.name);
    set_str(o, "message", m->error.message);
    set_bool(o, "fatal", m->error.fatal);
    set_str(o, "id", m->error.id);
    if (m->error.has_seq)
        set_int(o, "seq", m->error.seq);
}

/* ==== Message types ==== */

typedef struct msg_kind {
    const char *name;
    avp_dir dir;
    int (*parse)(const vp *p, json_t *o, avp_msg *m);
    void (*build)(json_t *o, const avp_msg *m);
} msg_kind;

/* Indexed by avp_msg_type. */
static const msg_kind KINDS[] = {
    [AVP_MSG_HELLO] = {"hello", AVP_TO_SERVER, parse_hello, build_hello},
    [AVP_MSG_STYLE] = {"style", AVP_TO_SERVER, parse_style, build_style},
    [AVP_MSG_GESTURE] = {"gesture", AVP_TO_SERVER, parse_gesture, build_gesture},
    [AVP_MSG_PING] = {"ping", AVP_TO_SERVER, parse_ping, build_ping},
    [AVP_MSG_WELCOME] = {"welcome", AVP_TO_CLIENT, parse_welcome, build_welcome},
    [AVP_MSG_JOINED] = {"joined", AVP_TO_CLIENT, parse_joined, build_joined},
    [AVP_MSG_LEFT] = {"left", AVP_TO_CLIENT, parse_left, build_left},
    [AVP_MSG_SPEAKING] = {"speaking", AVP_TO_CLIENT, parse_speaking, build_speaking},
    [AVP_MSG_KEYWORD] = {"keyword", AVP_TO_CLIENT, parse_keyword, build_keyword},
    [AVP_MSG_PONG] = {"pong", AVP_TO_CLIENT, parse_pong, build_pong},
    [AVP_MSG_ERROR] = {"error", AVP_TO_CLIENT, parse_error, build_error},
    [AVP_MSG_DECLARE] = {"declare", AVP_TO_SERVER, parse_declare, build_declare},
    [AVP_MSG_UNDECLARE] = {"undeclare", AVP_TO_SERVER, parse_undeclare, build_undeclare},
    [AVP_MSG_DECLARED] = {"declared", AVP_TO_CLIENT, parse_declared, build_declared},
};
#define NKINDS (sizeof KINDS / sizeof KINDS[0])

const char *avp_msg_type_name(avp_msg_type type)
{
    return type >= AVP_MSG_HELLO && (size_t)type < NKINDS ? KINDS[type].name : NULL;
}

/* ==== Parsing ==== */

void avp_msg_free(avp_msg *m)
{
    json_decref(m->json_);
    for (int i = 0; i < 4; i++)
        free(m->mem_[i]);
    memset(m, 0, sizeof *m);
}

int avp_msg_from_json(json_t *root, avp_dir dir, avp_msg *out, avp_error *err)
{
    vp p = {"message", "", err};
    if (!json_is_object(root))
        return avp_error_set(err, AVP_ERR_BAD_MESSAGE, "message: not a JSON object");
    const char *type;
    if (get_str(&p, root, "type", 1, S_ANY, AVP_NAME_MAX, &type) < 0)
        return -1;
    size_t t = AVP_MSG_HELLO;
    while (t < NKINDS && strcmp(KINDS[t].name, type) != 0)
        t++;
    if (t == NKINDS || !(KINDS[t].dir & dir))
        return avp_error_set(err, AVP_ERR_UNKNOWN_TYPE, "message: type \"%s\" is unknown to the %s",
                             type, dir == AVP_TO_SERVER ? "server" : dir == AVP_TO_CLIENT ? "client" : "protocol");
    avp_msg m;
    memset(&m, 0, sizeof m);
    m.type = (avp_msg_type)t;
    p.type = KINDS[t].name;
    if (KINDS[t].parse(&p, root, &m)) {
        avp_msg_free(&m);
        return -1;
    }
    m.json_ = json_incref(root);
    *out = m;
    return 0;
}

int avp_msg_parse(const char *text, size_t len, avp_dir dir, avp_msg *out, avp_error *err)
{
    json_t *root = load_text(text, len, err);
    if (!root)
        return -1;
    int rc = avp_msg_from_json(root, dir, out, err);
    json_decref(root);
    if (rc == 0 && out->type == AVP_MSG_PING) { /* the text the pong echoes */
        char num[AVP_NUMBER_TEXT_MAX + 1];
        if (avp_json_number_text(text, len, "client_time", num, sizeof num) == 0 &&
            (out->mem_[1] = strdup(num)))
            out->ping.client_time_text = out->mem_[1];
    }
    return rc;
}

/* ==== Member text ==== */

/* A small scanner over JSON text jansson has already accepted: it only
 * needs to find where values start and end. */
typedef struct scan {
    const char *p, *end;
} scan;

static void skip_ws(scan *c)
{
    while (c->p < c->end && (*c->p == ' ' || *c->p == '\t' || *c->p == '\n' || *c->p == '\r'))
        c->p++;
}

/* Past a string starting at c->p ('"'); its raw bytes (escapes kept) in *s, *n. */
static int skip_string(scan *c, const char **s, size_t *n)
{
    if (c->p >= c->end || *c->p != '"')
        return -1;
    const char *start = ++c->p;
    while (c->p < c->end && *c->p != '"')
        c->p += *c->p == '\\' ? 2 : 1;
    if (c->p >= c->end)
        return -1;
    *s = start;
    *n = (size_t)(c->p - start);
    c->p++;
    return 0;
}

static int skip_value(scan *c)
{
    skip_ws(c);
    if (c->p >= c->end)
        return -1;
    if (*c->p == '"') {
        const char *s;
        size_t n;
        return skip_string(c, &s, &n);
    }
    if (*c->p == '{' || *c->p == '[') {
        int depth = 0;
        while (c->p < c->end) {
            if (*c->p == '"') {
                const char *s;
                size_t n;
                if (skip_string(c, &s, &n))
                    return -1;
                continue;
            }
            depth += *c->p == '{' || *c->p == '[';
            depth -= *c->p == '}' || *c->p == ']';
            c->p++;
            if (depth == 0)
                return 0;
        }
        return -1;
    }
    while (c->p < c->end && !strchr(",}] \t\n\r", *c->p)) /* number, true, false, null */
        c->p++;
    return 0;
}

int avp_json_number_text(const char *text, size_t len, const char *key, char *out, size_t cap)
{
    scan c = {text, text + len};
    int found = -1;
    skip_ws(&c);
    if (c.p >= c.end || *c.p++ != '{')
        return -1;
    for (;;) {
        skip_ws(&c);
        const char *k;
        size_t kn;
        if (skip_string(&c, &k, &kn))
            return found;
        skip_ws(&c);
        if (c.p >= c.end || *c.p++ != ':')
            return found;
        skip_ws(&c);
        const char *v = c.p;
        if (skip_value(&c))
            return found;
        size_t vn = (size_t)(c.p - v);
        if (kn == strlen(key) && memcmp(k, key, kn) == 0) {
            int number = vn && (*v == '-' || (*v >= '0' && *v <= '9'));
            found = -1;
            if (number && vn < cap) {
                memcpy(out, v, vn);
                out[vn] = '\0';
                found = 0;
            }
        }
        skip_ws(&c);
        if (c.p >= c.end || *c.p != ',')
            return found;
        c.p++;
    }
}

/* ==== Building ==== */

json_t *avp_msg_json(const avp_msg *m, avp_error *err)
{
    const char *name = avp_msg_type_name(m->type);
    if (!name) {
        avp_error_set(err, AVP_ERR_INTERNAL, "message: type %d is not a message type", m->type);
        return NULL;
    }
    json_t *o = json_object();
    set_str(o, "type", name);
    KINDS[m->type].build(o, m);
    avp_msg check;
    if (avp_msg_from_json(o, AVP_ANY_DIR, &check, err)) {
        json_decref(o);
        return NULL;
    }
    avp_msg_free(&check);
    return o;
}

/* A pong whose client_time is the ping's text, verbatim: jansson writes
 * numbers from doubles (5 became 5.0, a 19-digit integer lost its last
 * digits), so the canonical text is written here, after the same checks. */
static char *dump_pong_echo(const avp_msg *m, avp_error *err)
{
    const char *t = m->pong.client_time_text;
    json_t *n = strlen(t) <= AVP_NUMBER_TEXT_MAX ? json_loads(t, JSON_DECODE_ANY, NULL) : NULL;
    int ok = json_is_number(n) && isfinite(json_number_value(n));
    json_decref(n);
    if (!ok) {
        avp_error_set(err, AVP_ERR_INTERNAL, "pong: client_time text '%.40s' is not a number", t);
        return NULL;
    }
    char *s = malloc(64 + strlen(t));
    if (s)
        sprintf(s, "{\"type\":\"pong\",\"client_time\":%s,\"server_time\":%llu}", t,
                (unsigned long long)m->pong.server_time);
    else
        avp_error_set(err, AVP_ERR_INTERNAL, "pong: out of memory");
    return s;
}

char *avp_msg_dump(const avp_msg *m, avp_error *err)
{
    json_t *o = avp_msg_json(m, err);
    if (!o)
        return NULL;
    if (m->type == AVP_MSG_PONG && m->pong.client_time_text) {
        json_decref(o); /* checked: the rest of the message is valid */
        return dump_pong_echo(m, err);
    }
    char *s = json_dumps(o, JSON_COMPACT);
    json_decref(o);
    if (!s)
        avp_error_set(err, AVP_ERR_INTERNAL, "%s: out of memory", avp_msg_type_name(m->type));
    return s;
}

char *avp_msg_dump_error(const avp_error *e) { return avp_msg_dump_error_reply(e, NULL); }

char *avp_msg_dump_error_reply(const avp_error *e, const avp_error_reply *reply)
{
    int code = avp_code_name(e->code) ? (int)e->code : AVP_ERR_INTERNAL;
    avp_msg m = {.type = AVP_MSG_ERROR};
    m.error.code = code;
    m.error.name = avp_code_name(code);
    m.error.message = e->msg;
    m.error.fatal = avp_code_fatal(code) || (reply && reply->fatal);
    if (reply) {
        m.error.id = reply->id;
        m.error.has_seq = reply->has_seq;
        m.error.seq = reply->seq;
    }
    char *s = avp_msg_dump(&m, NULL);
    if (!s) { /* the message held invalid UTF-8: send the code alone */
        m.error.message = "";
        s = avp_msg_dump(&m, NULL);
    }
    return s;
}
