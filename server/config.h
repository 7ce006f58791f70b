/* config: avatard's configuration, from the embedded default, a JSON file and
 * command-line flags, in that order of precedence (flags win).
 *
 * Every key is documented in configs/README.md; an unknown key, a value of the
 * wrong type or out of range fails the start with a message naming the key.
 * Relative paths in a config file are taken relative to the file's directory.
 * Owned by the loop thread; read-only once the daemon runs.
 */
#ifndef AVD_CONFIG_H
#define AVD_CONFIG_H

#include "av_error.h"

#include <stddef.h>

#define AVD_MAX_ROOMS 256

/* A spoken keyword and the library's gestures that carry its meaning (issue 10). */
typedef struct avd_keyword {
    char *word;           /* a dictionary word or phrase, as clients see it */
    double threshold;     /* its spotting threshold; 0: the room's keyword_threshold */
    int ngestures;
    char **gestures;      /* gesture names of the room's library */
} avd_keyword;

#define AVD_MAX_KEYWORDS 64
#define AVD_KEYWORD_THRESHOLD 1e-15

typedef struct avd_room_config {
    char *name;
    char *controller;     /* controller file */
    char *model;          /* model file the controller was built for */
    char *library;        /* library directory (default: the controller's) */
    int voice_relay;      /* relay speakers' Opus to listeners (default 1) */
    int nkeywords;        /* "keywords": word -> gestures; none: no spotting */
    avd_keyword *keywords;
    double keyword_threshold; /* default 1e-15 */
} avd_room_config;

/* Cluster mode (server/cluster.h): rooms shared by several daemons over Redis. */
typedef struct avd_cluster_config {
    int enabled;
    char *redis;          /* "redis://HOST:PORT" */
    char *redis_host;     /* parsed from it */
    int redis_port;
    char *node;           /* this daemon's name in the cluster, unique */
    int node_id;          /* 1-1023, the high bits of its avatar ids; 0: from the name */
    int presence_ttl_s;   /* a node silent this long is dead: its avatars leave */
    int state_ttl_s;      /* room state hashes expire this long after their last write */
} avd_cluster_config;

typedef enum avd_log_level { AVD_LOG_ERROR, AVD_LOG_WARN, AVD_LOG_INFO, AVD_LOG_DEBUG } avd_log_level;

typedef struct avd_config {
    char *listen;             /* address, default "127.0.0.1" */
    int port;                 /* default 8080; 0 = any free port */
    int workers;              /* controller threads, 0 = number of cores */
    char *web_root;           /* static files served at / */
    char *tls_cert;           /* PEM certificate and key: wss:// and https:// on the */
    char *tls_key;            /* same listener; both NULL: plain ws:// and http:// */
    int auth_enabled;
    char *auth_secret;
    int look_ahead_ms;        /* decisions this far ahead of their start, default 150 */
    int event_batch_ms;       /* most a room's events wait to share a frame, default 40 */
    avd_log_level log_level;
    int max_connections;
    int max_speakers_per_room;
    int max_message_bytes;
    int send_queue_bytes;     /* per client, before coalescing then disconnecting */
    int hello_timeout_ms;     /* a session must say hello within this */
    int audio_burst_ms;       /* audio accepted ahead of real time before throttling */
    int idle_timeout_s;       /* nothing received for this long: closed (1001 idle) */
    int connections_per_ip;   /* new connections per second from one address */
    int norigins;             /* browsers' Origin must be one of these (0: any) */
    char *origins[32];
    int create_rooms;         /* rooms not in the config are created on first join */
    avd_cluster_config cluster;
    int nrtp_listen;          /* rtp.listen: UDP HOST:PORT for RTP ingest (issue 20); */
    char *rtp_listen[8];      /* none: off (rtp_ingest.h) */
    avd_room_config default_room; /* template for created rooms (name unused) */
    int nrooms;
    avd_room_config rooms[AVD_MAX_ROOMS];
} avd_config;

/* One config key: the one description its default, parsing, validation and
 * configs/README.md follow (config.c's table). */
typedef enum avd_key_type {
    AVD_KEY_INT,       /* integer in [min, max] */
    AVD_KEY_BOOL,
    AVD_KEY_STRING,
    AVD_KEY_PATH,      /* non-empty; relative to the config file */
    AVD_KEY_THRESHOLD, /* number in (0, 1e100] */
    AVD_KEY_LOG_LEVEL, /* error, warn, info, debug */
    AVD_KEY_ORIGINS,   /* array of at most max strings */
    AVD_KEY_ADDRESSES, /* array of at most max "HOST:PORT" strings */
    AVD_KEY_KEYWORDS,  /* object: word -> array of gesture names */
    AVD_KEY_KEYWORD_THRESHOLDS, /* object: word of "keywords" -> threshold */
    AVD_KEY_ROOM,      /* a room object */
    AVD_KEY_ROOMS,     /* object: room name -> room object */
} avd_key_type;

typedef enum avd_key_scope {
    AVD_SCOPE_TOP,     /* a key of the file ("port") or of a section ("limits.max_connections") */
    AVD_SCOPE_ROOM,    /* a key of a room object ("controller") */
} avd_key_scope;

typedef struct avd_config_key {
    const char *name;     /* dotted for a section's keys */
    avd_key_scope scope;
    avd_key_type type;
    size_t offset;        /* of its field in avd_config, or in avd_room_config */
    long min, max;        /* bounds of an integer; most entries of a list */
    double def;           /* default of a number, boolean or log level */
    const char *def_str;  /* default of a string or path; NULL: none */
    const char *doc;      /* what it does, in a line (configs/README.md says more) */
} avd_config_key;

/* Every key, in configs/README.md's order. */
const avd_config_key *avd_config_keys(int *n);

/* The embedded default: 127.0.0.1:8080, a "lobby" room on the default
 * controller built by setup under the build directory. */
void avd_config_default(avd_config *cfg);
/* Overlays a JSON file onto cfg. */
int avd_config_load_file(avd_config *cfg, const char *path, av_error *err);
void avd_config_free(avd_config *cfg);
const avd_room_config *avd_config_room(const avd_config *cfg, const char *name);
const char *avd_log_level_name(avd_log_level l);
int avd_log_level_parse(const char *s, avd_log_level *out);

#endif
