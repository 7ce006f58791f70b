/* config: loading and validating avatard's configuration (see config.h).
 *
 * Every key is one row of KEYS below: its name, type, place in the struct,
 * bounds, default and a line of documentation. Defaults, parsing and
 * validation all read that row, so a key is added in one place (and in
 * configs/README.md, which tests/unit/test_config_keys.c holds to the table).
 * What no single row can say (a section's keys that need each other, a
 * room's required files, the Redis URL) is checked after its section.
 */
#include "config.h"
#include "av_config.h"
#include "av_fileio.h"
#include "av_proto_msg.h"

#include <jansson.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ==== Defaults ==== */

static char *dup_or_null(const char *s) { return s ? strdup(s) : NULL; }

static void set_str(char **dst, const char *s)
{
    free(*dst);
    *dst = dup_or_null(s);
}

/* The table's defaults for a room (voice_relay, keyword_threshold, ...). */
static void room_defaults(avd_room_config *r);
static void top_defaults(avd_config *cfg);

void avd_config_default(avd_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    top_defaults(cfg);
    cfg->default_room.controller = strdup(AV_BUILD_ROOT "/configs/default-controller.avc");
    cfg->default_room.model = strdup(AV_SOURCE_ROOT "/configs/default/model.avm");
    room_defaults(&cfg->default_room);
    cfg->nrooms = 1;
    avd_room_config *r = &cfg->rooms[0];
    r->name = strdup("lobby");
    r->controller = strdup(cfg->default_room.controller);
    r->model = strdup(cfg->default_room.model);
    room_defaults(r);
}

static void keywords_free(avd_room_config *r)
{
    for (int i = 0; i < r->nkeywords; i++) {
        free(r->keywords[i].word);
        for (int j = 0; j < r->keywords[i].ngestures; j++)
            free(r->keywords[i].gestures[j]);
        free(r->keywords[i].gestures);
    }
    free(r->keywords);
    r->keywords = NULL;
    r->nkeywords = 0;
}

static void room_free(avd_room_config *r)
{
    keywords_free(r);
    free(r->name);
    free(r->controller);
    free(r->model);
    free(r->library);
    memset(r, 0, sizeof *r);
}

void avd_config_free(avd_config *cfg)
{
    free(cfg->listen);
    free(cfg->web_root);
    free(cfg->auth_secret);
    free(cfg->tls_cert);
    free(cfg->tls_key);
    for (int i = 0; i < cfg->norigins; i++)
        free(cfg->origins[i]);
    free(cfg->cluster.redis);
    free(cfg->cluster.redis_host);
    free(cfg->cluster.node);
    for (int i = 0; i < cfg->nrtp_listen; i++)
        free(cfg->rtp_listen[i]);
    room_free(&cfg->default_room);
    for (int i = 0; i < cfg->nrooms; i++)
        room_free(&cfg->rooms[i]);
    memset(cfg, 0, sizeof *cfg);
}

const avd_room_config *avd_config_room(const avd_config *cfg, const char *name)
{
    for (int i = 0; i < cfg->nrooms; i++)
        if (strcmp(cfg->rooms[i].name, name) == 0)
            return &cfg->rooms[i];
    return NULL;
}

static const char *const LEVELS[] = {"error", "warn", "info", "debug"};

const char *avd_log_level_name(avd_log_level l) { return LEVELS[l]; }

int avd_log_level_parse(const char *s, avd_log_level *out)
{
    for (int i = 0; i < 4; i++)
        if (strcmp(s, LEVELS[i]) == 0) {
            *out = (avd_log_level)i;
            return 0;
        }
    return -1;
}

/* ==== Typed getters ==== */

typedef struct loader {
    const char *path;
    char *dir;       /* the file's directory, for relative paths */
    av_error *err;
} loader;

static int get_int(loader *L, json_t *v, const char *key, int lo, int hi, int *out)
{
    if (!json_is_integer(v) || json_integer_value(v) < lo || json_integer_value(v) > hi)
        return av_error_set(L->err, "%s: key '%s' must be an integer from %d to %d", L->path,
                            key, lo, hi);
    *out = (int)json_integer_value(v);
    return 0;
}

static int get_bool(loader *L, json_t *v, const char *key, int *out)
{
    if (!json_is_boolean(v))
        return av_error_set(L->err, "%s: key '%s' must be true or false", L->path, key);
    *out = json_is_true(v);
    return 0;
}

static int get_str(loader *L, json_t *v, const char *key, char **out)
{
    if (!json_is_string(v))
        return av_error_set(L->err, "%s: key '%s' must be a string", L->path, key);
    set_str(out, json_string_value(v));
    return 0;
}

/* A path: relative ones are relative to the config file's directory. */
static int get_path(loader *L, json_t *v, const char *key, char **out)
{
    if (!json_is_string(v) || !json_string_value(v)[0])
        return av_error_set(L->err, "%s: key '%s' must be a non-empty path", L->path, key);
    const char *s = json_string_value(v);
    free(*out);
    *out = s[0] == '/' ? strdup(s) : av_path_join(L->dir, s);
    return 0;
}

/* ==== Keywords ==== */

/* "keywords": {"hello": ["wave"], ...}: the words to spot, each with the
 * gestures that carry its meaning (checked against the library later). */
static int get_keywords(loader *L, json_t *v, const char *key, avd_room_config *r)
{
    if (!json_is_object(v) || json_object_size(v) > AVD_MAX_KEYWORDS)
        return av_error_set(L->err, "%s: key '%s' must be an object of at most %d words -> "
                            "arrays of gesture names", L->path, key, AVD_MAX_KEYWORDS);
    keywords_free(r);
    r->keywords = calloc(json_object_size(v) + 1, sizeof *r->keywords);
    if (!r->keywords)
        return av_error_set(L->err, "out of memory");
    const char *w;
    json_t *g;
    json_object_foreach(v, w, g) {
        avd_keyword *k = &r->keywords[r->nkeywords++];
        k->word = strdup(w);
        if (!w[0] || strlen(w) > 64 || !json_is_array(g))
            return av_error_set(L->err, "%s: key '%s.%s': a word of 1 to 64 characters -> "
                                "an array of gesture names", L->path, key, w);
        k->gestures = calloc(json_array_size(g) + 1, sizeof *k->gestures);
        size_t i;
        json_t *name;
        json_array_foreach(g, i, name) {
            if (!json_is_string(name) || !json_string_value(name)[0])
                return av_error_set(L->err, "%s: key '%s.%s[%zu]' must be a gesture name",
                                    L->path, key, w, i);
            k->gestures[k->ngestures++] = strdup(json_string_value(name));
        }
    }
    return 0;
}

static int get_threshold(loader *L, json_t *v, const char *key, double *out)
{
    if (!json_is_number(v) || !(json_number_value(v) > 0 && json_number_value(v) <= 1e100))
        return av_error_set(L->err, "%s: key '%s' must be a number in (0, 1e100] (e.g. "
                            "1e-15; smaller spots more)", L->path, key);
    *out = json_number_value(v);
    return 0;
}

/* "keyword_thresholds": {"hello": 1e-20}: words of "keywords" only. */
static int get_keyword_thresholds(loader *L, json_t *v, const char *key, avd_room_config *r)
{
    if (!json_is_object(v))
        return av_error_set(L->err, "%s: key '%s' must be an object of word -> threshold",
                            L->path, key);
    const char *w;
    json_t *t;
    char sub[320];
    json_object_foreach(v, w, t) {
        int i = 0;
        while (i < r->nkeywords && strcmp(r->keywords[i].word, w) != 0)
            i++;
        snprintf(sub, sizeof sub, "%s.%s", key, w);
        if (i == r->nkeywords)
            return av_error_set(L->err, "%s: key '%s': '%s' is not one of the room's "
                                "keywords", L->path, sub, w);
        if (get_threshold(L, t, sub, &r->keywords[i].threshold) != 0)
            return -1;
    }
    return 0;
}

/* ==== The keys ==== */

#define TOP(field) offsetof(avd_config, field)
#define ROOM(field) offsetof(avd_room_config, field)
#define INT(name, field, lo, hi, def, doc) \
    {name, AVD_SCOPE_TOP, AVD_KEY_INT, TOP(field), lo, hi, def, NULL, doc}
#define BOOL(scope, name, off, def, doc) {name, scope, AVD_KEY_BOOL, off, 0, 1, def, NULL, doc}

static const avd_config_key KEYS[] = {
    {"listen", AVD_SCOPE_TOP, AVD_KEY_STRING, TOP(listen), 0, 0, 0, "127.0.0.1",
     "address to listen on"},
    INT("port", port, 0, 65535, 8080, "port for HTTP and WebSockets; 0 picks a free one"),
    INT("workers", workers, 0, 256, 0, "gesture controller threads; 0: one per core"),
    {"web_root", AVD_SCOPE_TOP, AVD_KEY_PATH, TOP(web_root), 0, 0, 0, AV_SOURCE_ROOT "/client-web",
     "static files served at /"},
    INT("look_ahead_ms", look_ahead_ms, 0, 2000, 150,
        "decisions this long before they play; the voice relay's playout delay"),
    INT("event_batch_ms", event_batch_ms, 0, 1000, 40, "the longest a room's events wait to share a frame"),
    {"log_level", AVD_SCOPE_TOP, AVD_KEY_LOG_LEVEL, TOP(log_level), 0, 3, AVD_LOG_INFO, NULL,
     "what goes to stderr: error, warn, info or debug"},
    {"tls.cert", AVD_SCOPE_TOP, AVD_KEY_PATH, TOP(tls_cert), 0, 0, 0, NULL, "PEM certificate"},
    {"tls.key", AVD_SCOPE_TOP, AVD_KEY_PATH, TOP(tls_key), 0, 0, 0, NULL, "PEM private key"},
    BOOL(AVD_SCOPE_TOP, "auth.enabled", TOP(auth_enabled), 0, "require a token in hello"),
    {"auth.secret", AVD_SCOPE_TOP, AVD_KEY_STRING, TOP(auth_secret), 0, 0, 0, NULL,
     "the tokens' HMAC key, at least 16 characters"},
    INT("limits.max_connections", max_connections, 1, 1000000, 4096, "sockets at once"),
    INT("limits.max_speakers_per_room", max_speakers_per_room, 1, 100000, 1024,
        "speakers in one room, local and remote"),
    /* not below the protocol's floor: a hello must always fit (PROTOCOL.md) */
    INT("limits.max_message_bytes", max_message_bytes, AVP_MESSAGE_MIN, 16 << 20, 64 * 1024,
        "the largest WebSocket message accepted"),
    INT("limits.send_queue_bytes", send_queue_bytes, 4096, 1 << 30, 1 << 20,
        "per-client send queue before coalescing, then disconnecting"),
    INT("limits.hello_timeout_ms", hello_timeout_ms, 100, 600000, 10000,
        "a session must say hello within this"),
    INT("limits.audio_burst_ms", audio_burst_ms, 100, 60000, 1000,
        "audio accepted ahead of real time"),
    INT("limits.idle_timeout_s", idle_timeout_s, 1, 86400, 300,
        "a session silent this long is closed"),
    INT("limits.connections_per_ip", connections_per_ip, 1, 100000, 20,
        "new connections per second from one address"),
    {"allowed_origins", AVD_SCOPE_TOP, AVD_KEY_ORIGINS, TOP(origins), 0, 32, 0, NULL,
     "browsers' Origin must be one of these (empty: any)"},
    {"rtp.listen", AVD_SCOPE_TOP, AVD_KEY_ADDRESSES, TOP(rtp_listen), 0, 8, 0, NULL,
     "UDP HOST:PORT addresses for RTP ingest from gateways (empty: off)"},
    BOOL(AVD_SCOPE_TOP, "cluster.enabled", TOP(cluster.enabled), 0, "cluster mode over Redis"),
    {"cluster.redis", AVD_SCOPE_TOP, AVD_KEY_STRING, TOP(cluster.redis), 0, 0, 0, NULL,
     "redis://HOST[:PORT]"},
    {"cluster.node", AVD_SCOPE_TOP, AVD_KEY_STRING, TOP(cluster.node), 0, 0, 0, NULL,
     "this node's unique name"},
    INT("cluster.node_id", cluster.node_id, 0, 1023, 0, "the high bits of this node's avatar ids"),
    INT("cluster.presence_ttl_s", cluster.presence_ttl_s, 2, 3600, 5,
        "a node silent this long is dead"),
    INT("cluster.state_ttl_s", cluster.state_ttl_s, 10, 30 * 86400, 3600,
        "room state hashes expire this long after their last write"),
    BOOL(AVD_SCOPE_TOP, "create_rooms", TOP(create_rooms), 0,
         "hello may create rooms, from default_room"),
    {"default_room", AVD_SCOPE_TOP, AVD_KEY_ROOM, TOP(default_room), 0, 0, 0, NULL,
     "the template for created rooms"},
    {"rooms", AVD_SCOPE_TOP, AVD_KEY_ROOMS, TOP(rooms), 0, AVD_MAX_ROOMS, 0, NULL,
     "the rooms served from the start"},
    {"controller", AVD_SCOPE_ROOM, AVD_KEY_PATH, ROOM(controller), 0, 0, 0, NULL,
     "controller file (required)"},
    {"model", AVD_SCOPE_ROOM, AVD_KEY_PATH, ROOM(model), 0, 0, 0, NULL,
     "the model file the controller was built for (required)"},
    {"library", AVD_SCOPE_ROOM, AVD_KEY_PATH, ROOM(library), 0, 0, 0, NULL,
     "library directory (default: the controller's)"},
    BOOL(AVD_SCOPE_ROOM, "voice_relay", ROOM(voice_relay), 1, "relay speakers' Opus to listeners"),
    {"keywords", AVD_SCOPE_ROOM, AVD_KEY_KEYWORDS, ROOM(keywords), 0, AVD_MAX_KEYWORDS, 0, NULL,
     "spoken words to spot -> the gestures that carry them"},
    {"keyword_threshold", AVD_SCOPE_ROOM, AVD_KEY_THRESHOLD, ROOM(keyword_threshold), 0, 0,
     AVD_KEYWORD_THRESHOLD, NULL, "the spotting threshold of words without their own"},
    {"keyword_thresholds", AVD_SCOPE_ROOM, AVD_KEY_KEYWORD_THRESHOLDS, ROOM(keywords), 0, 0, 0, NULL,
     "per-word spotting thresholds"},
};

#define NKEYS ((int)(sizeof KEYS / sizeof *KEYS))

const avd_config_key *avd_config_keys(int *n)
{
    *n = NKEYS;
    return KEYS;
}

static void *field(void *base, const avd_config_key *k) { return (char *)base + k->offset; }

/* The row for `name` (dotted) in `scope`, or NULL. */
static const avd_config_key *find_key(avd_key_scope scope, const char *name)
{
    for (int i = 0; i < NKEYS; i++)
        if (KEYS[i].scope == scope && strcmp(KEYS[i].name, name) == 0)
            return &KEYS[i];
    return NULL;
}

/* Whether `name` is a section: some key is "name.something". */
static int is_section(const char *name)
{
    size_t n = strlen(name);
    for (int i = 0; i < NKEYS; i++)
        if (KEYS[i].scope == AVD_SCOPE_TOP && strncmp(KEYS[i].name, name, n) == 0 &&
            KEYS[i].name[n] == '.')
            return 1;
    return 0;
}

/* Every row's default in scope, into base (an avd_config or an avd_room_config). */
static void scope_defaults(avd_key_scope scope, void *base)
{
    for (int i = 0; i < NKEYS; i++) {
        const avd_config_key *k = &KEYS[i];
        if (k->scope != scope)
            continue;
        switch (k->type) {
        case AVD_KEY_INT:
        case AVD_KEY_BOOL:
            *(int *)field(base, k) = (int)k->def;
            break;
        case AVD_KEY_LOG_LEVEL:
            *(avd_log_level *)field(base, k) = (avd_log_level)k->def;
            break;
        case AVD_KEY_THRESHOLD:
            *(double *)field(base, k) = k->def;
            break;
        case AVD_KEY_STRING:
        case AVD_KEY_PATH:
            if (k->def_str) /* none: the field stays as it is (NULL, or the embedded default's) */
                set_str((char **)field(base, k), k->def_str);
            break;
        default: /* objects: empty */
            break;
        }
    }
}

static void room_defaults(avd_room_config *r) { scope_defaults(AVD_SCOPE_ROOM, r); }
static void top_defaults(avd_config *cfg) { scope_defaults(AVD_SCOPE_TOP, cfg); }

/* ==== Sections ==== */

static int load_room(loader *L, json_t *o, const char *ctx, avd_room_config *r);
static int load_rooms(loader *L, json_t *o, avd_config *cfg);

static int get_origins(loader *L, json_t *v, avd_config *cfg)
{
    if (!json_is_array(v) || json_array_size(v) > 32)
        return av_error_set(L->err, "%s: 'allowed_origins' must be an array of up to 32 "
                            "origins", L->path);
    for (size_t i = 0; i < json_array_size(v); i++) {
        json_t *o = json_array_get(v, i);
        if (!json_is_string(o))
            return av_error_set(L->err, "%s: allowed_origins[%zu] must be a string", L->path, i);
        cfg->origins[cfg->norigins++] = strdup(json_string_value(o));
    }
    return 0;
}

/* "rtp.listen": ["HOST:PORT", ...] (rtp_ingest.h). The addresses are
 * checked when bound, with the message naming the one. */
static int get_addresses(loader *L, json_t *v, const char *key, int max, avd_config *cfg)
{
    if (!json_is_array(v) || (int)json_array_size(v) > max)
        return av_error_set(L->err, "%s: '%s' must be an array of up to %d \"HOST:PORT\" "
                            "strings", L->path, key, max);
    for (int i = 0; i < cfg->nrtp_listen; i++)
        free(cfg->rtp_listen[i]);
    cfg->nrtp_listen = 0;
    for (size_t i = 0; i < json_array_size(v); i++) {
        json_t *a = json_array_get(v, i);
        if (!json_is_string(a))
            return av_error_set(L->err, "%s: %s[%zu] must be a \"HOST:PORT\" string", L->path,
                                key, i);
        cfg->rtp_listen[cfg->nrtp_listen++] = strdup(json_string_value(a));
    }
    return 0;
}

/* One value by its row: `key` is its full dotted name for messages, base the
 * struct the row's offset is in; cfg for the keys that fill several fields. */
static int load_value(loader *L, const avd_config_key *k, json_t *v, const char *key, void *base,
                      avd_config *cfg)
{
    switch (k->type) {
    case AVD_KEY_INT:
        return get_int(L, v, key, (int)k->min, (int)k->max, field(base, k));
    case AVD_KEY_BOOL:
        return get_bool(L, v, key, field(base, k));
    case AVD_KEY_STRING:
        return get_str(L, v, key, field(base, k));
    case AVD_KEY_PATH:
        return get_path(L, v, key, field(base, k));
    case AVD_KEY_THRESHOLD:
        return get_threshold(L, v, key, field(base, k));
    case AVD_KEY_LOG_LEVEL:
        if (!json_is_string(v) || avd_log_level_parse(json_string_value(v), field(base, k)))
            return av_error_set(L->err, "%s: key '%s' must be error, warn, info or debug",
                                L->path, key);
        return 0;
    case AVD_KEY_ORIGINS:
        return get_origins(L, v, cfg);
    case AVD_KEY_ADDRESSES:
        return get_addresses(L, v, key, (int)k->max, cfg);
    case AVD_KEY_KEYWORDS:
        return get_keywords(L, v, key, base);
    case AVD_KEY_KEYWORD_THRESHOLDS:
        return get_keyword_thresholds(L, v, key, base);
    case AVD_KEY_ROOM:
        return load_room(L, v, key, field(base, k));
    case AVD_KEY_ROOMS:
        return load_rooms(L, v, cfg);
    }
    return av_error_set(L->err, "%s: key '%s' has no loader", L->path, key);
}

static int load_room(loader *L, json_t *o, const char *ctx, avd_room_config *r)
{
    if (!json_is_object(o))
        return av_error_set(L->err, "%s: '%s' must be an object", L->path, ctx);
    const char *k;
    json_t *v;
    char key[256];
    json_object_foreach(o, k, v) {
        snprintf(key, sizeof key, "%s.%s", ctx, k);
        const avd_config_key *row = find_key(AVD_SCOPE_ROOM, k);
        if (!row)
            return av_error_set(L->err, "%s: unknown key '%s'", L->path, key);
        /* thresholds after the loop: they name words of "keywords" */
        if (row->type != AVD_KEY_KEYWORD_THRESHOLDS && load_value(L, row, v, key, r, NULL) != 0)
            return -1;
    }
    json_t *thr = json_object_get(o, "keyword_thresholds");
    snprintf(key, sizeof key, "%s.keyword_thresholds", ctx);
    return thr ? get_keyword_thresholds(L, thr, key, r) : 0;
}

static int load_rooms(loader *L, json_t *o, avd_config *cfg)
{
    if (!json_is_object(o))
        return av_error_set(L->err, "%s: 'rooms' must be an object of room name -> room",
                            L->path);
    for (int i = 0; i < cfg->nrooms; i++)
        room_free(&cfg->rooms[i]);
    cfg->nrooms = 0;
    const char *name;
    json_t *v;
    json_object_foreach(o, name, v) {
        if (cfg->nrooms == AVD_MAX_ROOMS)
            return av_error_set(L->err, "%s: more than %d rooms", L->path, AVD_MAX_ROOMS);
        if (!name[0] || strlen(name) > 64)
            return av_error_set(L->err, "%s: room names must be 1 to 64 characters", L->path);
        avd_room_config *r = &cfg->rooms[cfg->nrooms++];
        r->name = strdup(name);
        room_defaults(r);
        char ctx[128];
        snprintf(ctx, sizeof ctx, "rooms.%s", name);
        if (load_room(L, v, ctx, r) != 0)
            return -1;
        if (!r->controller || !r->model)
            return av_error_set(L->err, "%s: room '%s' needs 'controller' and 'model'", L->path,
                                name);
    }
    return 0;
}

/* ==== What a section's keys say together ==== */

static int check_auth(loader *L, avd_config *cfg)
{
    if (cfg->auth_enabled && (!cfg->auth_secret || strlen(cfg->auth_secret) < 16))
        return av_error_set(L->err, "%s: auth is enabled but 'auth.secret' is missing or "
                            "shorter than 16 characters", L->path);
    return 0;
}

static int check_tls(loader *L, avd_config *cfg)
{
    if (!cfg->tls_cert != !cfg->tls_key)
        return av_error_set(L->err, "%s: 'tls' needs both 'cert' and 'key'", L->path);
    return 0;
}

/* "redis://HOST[:PORT][/]" (no password or database: keep Redis on a private network). */
static int parse_redis_url(loader *L, avd_cluster_config *c)
{
    const char *u = c->redis;
    if (strncmp(u, "redis://", 8) != 0)
        return av_error_set(L->err, "%s: 'cluster.redis' must be redis://HOST:PORT, not '%s'",
                            L->path, u);
    char host[256];
    int port = 6379, n = 0;
    if (sscanf(u + 8, "%255[^:/]%n", host, &n) != 1)
        return av_error_set(L->err, "%s: 'cluster.redis' has no host: '%s'", L->path, u);
    const char *rest = u + 8 + n;
    if (*rest == ':') {
        char *end;
        long p = strtol(rest + 1, &end, 10);
        if (end == rest + 1 || p < 1 || p > 65535 || (*end && strcmp(end, "/") != 0))
            return av_error_set(L->err, "%s: 'cluster.redis' has a bad port: '%s'", L->path, u);
        port = (int)p;
    } else if (*rest && strcmp(rest, "/") != 0) {
        return av_error_set(L->err, "%s: 'cluster.redis' must be redis://HOST:PORT, not '%s'",
                            L->path, u);
    }
    set_str(&c->redis_host, host);
    c->redis_port = port;
    return 0;
}

static int check_cluster(loader *L, avd_config *cfg)
{
    avd_cluster_config *c = &cfg->cluster;
    if (!c->enabled)
        return 0;
    if (!c->redis || !c->node)
        return av_error_set(L->err, "%s: an enabled 'cluster' needs 'redis' and 'node'", L->path);
    size_t n = strlen(c->node);
    if (n < 1 || n > 32 || strspn(c->node, "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                  "0123456789_-.") != n)
        return av_error_set(L->err, "%s: 'cluster.node' must be 1 to 32 letters, digits, '_', "
                            "'-' or '.', not '%s'", L->path, c->node);
    return parse_redis_url(L, c);
}

static const struct {
    const char *section;
    int (*check)(loader *L, avd_config *cfg);
} SECTION_CHECKS[] = {{"auth", check_auth}, {"tls", check_tls}, {"cluster", check_cluster}};

/* A section's members by their rows ("limits.max_connections"), then what
 * they must say together. */
static int load_section(loader *L, const char *section, json_t *o, avd_config *cfg)
{
    if (!json_is_object(o))
        return av_error_set(L->err, "%s: '%s' must be an object", L->path, section);
    const char *k;
    json_t *v;
    json_object_foreach(o, k, v) {
        char key[128];
        snprintf(key, sizeof key, "%s.%s", section, k);
        const avd_config_key *row = find_key(AVD_SCOPE_TOP, key);
        if (!row)
            return av_error_set(L->err, "%s: unknown key '%s'", L->path, key);
        if (load_value(L, row, v, key, cfg, cfg) != 0)
            return -1;
    }
    for (size_t i = 0; i < sizeof SECTION_CHECKS / sizeof *SECTION_CHECKS; i++)
        if (strcmp(SECTION_CHECKS[i].section, section) == 0)
            return SECTION_CHECKS[i].check(L, cfg);
    return 0;
}

static int load_top(loader *L, const char *k, json_t *v, avd_config *cfg)
{
    const avd_config_key *row = find_key(AVD_SCOPE_TOP, k);
    if (row && !strchr(row->name, '.')) /* "tls.cert" is only a key inside "tls" */
        return load_value(L, row, v, k, cfg, cfg);
    if (is_section(k))
        return load_section(L, k, v, cfg);
    if (k[0] == '_')
        return 0; /* "_comment" and friends */
    return av_error_set(L->err, "%s: unknown key '%s'", L->path, k);
}

int avd_config_load_file(avd_config *cfg, const char *path, av_error *err)
{
    json_error_t jerr;
    json_t *root = json_load_file(path, JSON_REJECT_DUPLICATES, &jerr);
    if (!root)
        return av_error_set(err, "%s:%d: %s", path, jerr.line, jerr.text);
    if (!json_is_object(root)) {
        json_decref(root);
        return av_error_set(err, "%s: the config must be a JSON object", path);
    }
    char *copy = strdup(path), *slash = copy ? strrchr(copy, '/') : NULL;
    if (slash)
        *slash = '\0';
    loader L = {.path = path, .dir = slash ? copy : strdup("."), .err = err};
    if (!slash)
        free(copy);
    int rc = 0;
    const char *k;
    json_t *v;
    json_object_foreach(root, k, v) {
        if ((rc = load_top(&L, k, v, cfg)) != 0)
            break;
    }
    free(L.dir);
    json_decref(root);
    return rc;
}
