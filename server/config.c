/* config: loading and validating avatard's configuration (see config.h). */
#include "config.h"
#include "av_config.h"
#include "av_fileio.h"
#include "av_proto_msg.h"

#include <jansson.h>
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

void avd_config_default(avd_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->listen = strdup("127.0.0.1");
    cfg->port = 8080;
    cfg->web_root = strdup(AV_SOURCE_ROOT "/client-web");
    cfg->look_ahead_ms = 150;
    cfg->event_batch_ms = 40;
    cfg->log_level = AVD_LOG_INFO;
    cfg->max_connections = 4096;
    cfg->max_speakers_per_room = 1024;
    cfg->max_message_bytes = 64 * 1024;
    cfg->send_queue_bytes = 1 << 20;
    cfg->hello_timeout_ms = 10000;
    cfg->audio_burst_ms = 1000;
    cfg->idle_timeout_s = 300;
    cfg->connections_per_ip = 20;
    cfg->cluster.presence_ttl_s = 5;
    cfg->cluster.state_ttl_s = 3600;
    cfg->default_room.controller = strdup(AV_BUILD_ROOT "/configs/default-controller.avc");
    cfg->default_room.model = strdup(AV_SOURCE_ROOT "/configs/default/model.avm");
    cfg->default_room.voice_relay = 1;
    cfg->default_room.keyword_threshold = AVD_KEYWORD_THRESHOLD;
    cfg->nrooms = 1;
    avd_room_config *r = &cfg->rooms[0];
    r->name = strdup("lobby");
    r->controller = strdup(cfg->default_room.controller);
    r->model = strdup(cfg->default_room.model);
    r->voice_relay = 1;
    r->keyword_threshold = AVD_KEYWORD_THRESHOLD;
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

/* ==== Sections ==== */

static int load_room(loader *L, json_t *o, const char *ctx, avd_room_config *r)
{
    if (!json_is_object(o))
        return av_error_set(L->err, "%s: '%s' must be an object", L->path, ctx);
    const char *k;
    json_t *v;
    char key[256];
    json_object_foreach(o, k, v) {
        snprintf(key, sizeof key, "%s.%s", ctx, k);
        int rc;
        if (strcmp(k, "controller") == 0)
            rc = get_path(L, v, key, &r->controller);
        else if (strcmp(k, "model") == 0)
            rc = get_path(L, v, key, &r->model);
        else if (strcmp(k, "library") == 0)
            rc = get_path(L, v, key, &r->library);
        else if (strcmp(k, "voice_relay") == 0)
            rc = get_bool(L, v, key, &r->voice_relay);
        else if (strcmp(k, "keywords") == 0)
            rc = get_keywords(L, v, key, r);
        else if (strcmp(k, "keyword_threshold") == 0)
            rc = get_threshold(L, v, key, &r->keyword_threshold);
        else if (strcmp(k, "keyword_thresholds") == 0)
            rc = 0; /* after the loop: they name words of "keywords" */
        else
            rc = av_error_set(L->err, "%s: unknown key '%s'", L->path, key);
        if (rc)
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
        r->voice_relay = 1;
        r->keyword_threshold = AVD_KEYWORD_THRESHOLD;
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

static int load_limits(loader *L, json_t *o, avd_config *cfg)
{
    if (!json_is_object(o))
        return av_error_set(L->err, "%s: 'limits' must be an object", L->path);
    const char *k;
    json_t *v;
    json_object_foreach(o, k, v) {
        char key[128];
        snprintf(key, sizeof key, "limits.%s", k);
        int rc;
        if (strcmp(k, "max_connections") == 0)
            rc = get_int(L, v, key, 1, 1000000, &cfg->max_connections);
        else if (strcmp(k, "max_speakers_per_room") == 0)
            rc = get_int(L, v, key, 1, 100000, &cfg->max_speakers_per_room);
        else if (strcmp(k, "max_message_bytes") == 0)
            /* not below the protocol's floor: a hello must always fit (PROTOCOL.md) */
            rc = get_int(L, v, key, AVP_MESSAGE_MIN, 16 << 20, &cfg->max_message_bytes);
        else if (strcmp(k, "send_queue_bytes") == 0)
            rc = get_int(L, v, key, 4096, 1 << 30, &cfg->send_queue_bytes);
        else if (strcmp(k, "hello_timeout_ms") == 0)
            rc = get_int(L, v, key, 100, 600000, &cfg->hello_timeout_ms);
        else if (strcmp(k, "audio_burst_ms") == 0)
            rc = get_int(L, v, key, 100, 60000, &cfg->audio_burst_ms);
        else if (strcmp(k, "idle_timeout_s") == 0)
            rc = get_int(L, v, key, 1, 86400, &cfg->idle_timeout_s);
        else if (strcmp(k, "connections_per_ip") == 0)
            rc = get_int(L, v, key, 1, 100000, &cfg->connections_per_ip);
        else
            rc = av_error_set(L->err, "%s: unknown key '%s'", L->path, key);
        if (rc)
            return -1;
    }
    return 0;
}

static int load_auth(loader *L, json_t *o, avd_config *cfg)
{
    if (!json_is_object(o))
        return av_error_set(L->err, "%s: 'auth' must be an object", L->path);
    const char *k;
    json_t *v;
    json_object_foreach(o, k, v) {
        int rc;
        if (strcmp(k, "enabled") == 0)
            rc = get_bool(L, v, "auth.enabled", &cfg->auth_enabled);
        else if (strcmp(k, "secret") == 0)
            rc = get_str(L, v, "auth.secret", &cfg->auth_secret);
        else
            rc = av_error_set(L->err, "%s: unknown key 'auth.%s'", L->path, k);
        if (rc)
            return -1;
    }
    if (cfg->auth_enabled && (!cfg->auth_secret || strlen(cfg->auth_secret) < 16))
        return av_error_set(L->err, "%s: auth is enabled but 'auth.secret' is missing or "
                            "shorter than 16 characters", L->path);
    return 0;
}

static int load_tls(loader *L, json_t *o, avd_config *cfg)
{
    if (!json_is_object(o))
        return av_error_set(L->err, "%s: 'tls' must be an object", L->path);
    const char *k;
    json_t *v;
    json_object_foreach(o, k, v) {
        int rc;
        if (strcmp(k, "cert") == 0)
            rc = get_path(L, v, "tls.cert", &cfg->tls_cert);
        else if (strcmp(k, "key") == 0)
            rc = get_path(L, v, "tls.key", &cfg->tls_key);
        else
            rc = av_error_set(L->err, "%s: unknown key 'tls.%s'", L->path, k);
        if (rc)
            return -1;
    }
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

static int load_cluster(loader *L, json_t *o, avd_config *cfg)
{
    if (!json_is_object(o))
        return av_error_set(L->err, "%s: 'cluster' must be an object", L->path);
    avd_cluster_config *c = &cfg->cluster;
    const char *k;
    json_t *v;
    json_object_foreach(o, k, v) {
        char key[128];
        snprintf(key, sizeof key, "cluster.%s", k);
        int rc;
        if (strcmp(k, "enabled") == 0)
            rc = get_bool(L, v, key, &c->enabled);
        else if (strcmp(k, "redis") == 0)
            rc = get_str(L, v, key, &c->redis);
        else if (strcmp(k, "node") == 0)
            rc = get_str(L, v, key, &c->node);
        else if (strcmp(k, "node_id") == 0)
            rc = get_int(L, v, key, 0, 1023, &c->node_id);
        else if (strcmp(k, "presence_ttl_s") == 0)
            rc = get_int(L, v, key, 2, 3600, &c->presence_ttl_s);
        else if (strcmp(k, "state_ttl_s") == 0)
            rc = get_int(L, v, key, 10, 30 * 86400, &c->state_ttl_s);
        else
            rc = av_error_set(L->err, "%s: unknown key '%s'", L->path, key);
        if (rc)
            return -1;
    }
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

/* "rtp": {"listen": ["HOST:PORT", ...]} (rtp_ingest.h; issue 20). The
 * addresses are checked when bound, with the message naming the one. */
static int load_rtp(loader *L, json_t *o, avd_config *cfg)
{
    if (!json_is_object(o))
        return av_error_set(L->err, "%s: 'rtp' must be an object", L->path);
    const char *k;
    json_t *v;
    json_object_foreach(o, k, v) {
        if (strcmp(k, "listen") != 0)
            return av_error_set(L->err, "%s: unknown key 'rtp.%s'", L->path, k);
        if (!json_is_array(v) || json_array_size(v) > 8)
            return av_error_set(L->err, "%s: 'rtp.listen' must be an array of up to 8 "
                                "\"HOST:PORT\" strings", L->path);
        for (int i = 0; i < cfg->nrtp_listen; i++)
            free(cfg->rtp_listen[i]);
        cfg->nrtp_listen = 0;
        for (size_t i = 0; i < json_array_size(v); i++) {
            json_t *a = json_array_get(v, i);
            if (!json_is_string(a))
                return av_error_set(L->err, "%s: rtp.listen[%zu] must be a \"HOST:PORT\" string",
                                    L->path, i);
            cfg->rtp_listen[cfg->nrtp_listen++] = strdup(json_string_value(a));
        }
    }
    return 0;
}

static int load_top(loader *L, const char *k, json_t *v, avd_config *cfg)
{
    if (strcmp(k, "listen") == 0)
        return get_str(L, v, k, &cfg->listen);
    if (strcmp(k, "port") == 0)
        return get_int(L, v, k, 0, 65535, &cfg->port);
    if (strcmp(k, "workers") == 0)
        return get_int(L, v, k, 0, 256, &cfg->workers);
    if (strcmp(k, "web_root") == 0)
        return get_path(L, v, k, &cfg->web_root);
    if (strcmp(k, "look_ahead_ms") == 0)
        return get_int(L, v, k, 0, 2000, &cfg->look_ahead_ms);
    if (strcmp(k, "event_batch_ms") == 0)
        return get_int(L, v, k, 0, 1000, &cfg->event_batch_ms);
    if (strcmp(k, "log_level") == 0) {
        if (!json_is_string(v) || avd_log_level_parse(json_string_value(v), &cfg->log_level))
            return av_error_set(L->err, "%s: key 'log_level' must be error, warn, info or debug",
                                L->path);
        return 0;
    }
    if (strcmp(k, "create_rooms") == 0)
        return get_bool(L, v, k, &cfg->create_rooms);
    if (strcmp(k, "default_room") == 0)
        return load_room(L, v, "default_room", &cfg->default_room);
    if (strcmp(k, "rooms") == 0)
        return load_rooms(L, v, cfg);
    if (strcmp(k, "limits") == 0)
        return load_limits(L, v, cfg);
    if (strcmp(k, "auth") == 0)
        return load_auth(L, v, cfg);
    if (strcmp(k, "tls") == 0)
        return load_tls(L, v, cfg);
    if (strcmp(k, "cluster") == 0)
        return load_cluster(L, v, cfg);
    if (strcmp(k, "rtp") == 0)
        return load_rtp(L, v, cfg);
    if (strcmp(k, "allowed_origins") == 0) {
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
