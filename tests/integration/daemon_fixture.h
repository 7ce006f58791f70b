/* daemon_fixture: what the integration tests of the daemon share, once: a
 * config builder, the hello message, and the real speech as a voice client
 * sends it.
 *
 * daemon_harness.h starts, reaches and stops a daemon; ws_client.h is the
 * WebSocket client. This file sits on both, so a test builds its daemon's
 * config, says hello and talks the same way as every other test (before, three
 * hello() and four load_speech() helpers had drifted apart). Every integration
 * test links the same dependencies (tests/meson.build), so any may use it.
 */
#ifndef DAEMON_FIXTURE_H
#define DAEMON_FIXTURE_H

#include "daemon_harness.h"
#include "speech_fixture.h"
#include "ws_client.h"

#include "av_audio_file.h"
#include "av_opus.h"

#include <stdarg.h>

/* ==== Config builder ==== */

/* A daemon config being written: top-level members, then the rooms. */
typedef struct fx_config {
    char top[16384];   /* "\"port\": 0, ..." */
    char rooms[16384]; /* "\"lobby\": {...}, ..." */
    char path[4200];   /* where fx_config_write put it */
} fx_config;

static inline void fx__append(char *buf, size_t cap, const char *fmt, va_list ap)
{
    size_t n = strlen(buf);
    if (n && n + 2 < cap) {
        strcpy(buf + n, ", ");
        n += 2;
    }
    int w = vsnprintf(buf + n, cap - n, fmt, ap);
    if (w < 0 || (size_t)w >= cap - n) {
        fprintf(stderr, "FAIL: a test's config is longer than %zu bytes\n", cap);
        exit(1);
    }
}

/* A config listening on any free port (--port 0 too), with no rooms yet. */
static inline void fx_config_begin(fx_config *c)
{
    snprintf(c->top, sizeof c->top, "\"port\": 0");
    c->rooms[0] = c->path[0] = '\0';
}

/* Top-level members, as JSON text: fx_config_add(&c, "\"workers\": %d", 2). */
__attribute__((format(printf, 2, 3))) static inline void fx_config_add(fx_config *c,
                                                                       const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fx__append(c->top, sizeof c->top, fmt, ap);
    va_end(ap);
}

/* A room on the fixture controller and model; `extra` is more of the room's
 * members (NULL or "" for none; e.g. "\"voice_relay\": false"). */
static inline void fx_config_room(fx_config *c, const char *name, const char *extra)
{
    char room[8192];
    snprintf(room, sizeof room, "\"%s\": {\"controller\": \"%s\", \"model\": \"%s\"%s%s}", name,
             daemon_fixture("AVATAR_FIXTURE_CONTROLLER"), daemon_fixture("AVATAR_FIXTURE_MODEL"),
             extra && extra[0] ? ", " : "", extra ? extra : "");
    size_t n = strlen(c->rooms);
    snprintf(c->rooms + n, sizeof c->rooms - n, "%s%s", n ? ", " : "", room);
}

/* Writes it to the test's tmpdir as NAME.json; returns the path (in c). */
static inline const char *fx_config_write(fx_config *c, const char *name)
{
    char text[33000];
    snprintf(c->path, sizeof c->path, "%s/%s.json", av_test_tmpdir(), name);
    snprintf(text, sizeof text, "{%s%s%s%s%s}", c->top, c->rooms[0] ? ", " : "",
             c->rooms[0] ? "\"rooms\": {" : "", c->rooms, c->rooms[0] ? "}" : "");
    av_test_write(c->path, text);
    return c->path;
}

/* Starts a daemon on the config (written as NAME.json) with --config. */
static inline int fx_daemon_start(daemon_proc *d, fx_config *c, const char *name)
{
    const char *args[] = {"--config", fx_config_write(c, name), NULL};
    return daemon_start(d, args);
}

/* Starts a daemon on a free port with one room, lobby, on the fixture
 * controller and model; `extra` is more top-level config JSON members (""
 * or e.g. "\"workers\": 2, "). The config is written to the test's tmpdir
 * as name.json. */
static inline int daemon_start_lobby(daemon_proc *d, const char *name, const char *extra)
{
    fx_config c;
    fx_config_begin(&c);
    char members[8192];
    snprintf(members, sizeof members, "%s", extra ? extra : "");
    size_t n = strlen(members);
    while (n && (members[n - 1] == ' ' || members[n - 1] == ','))
        members[--n] = '\0'; /* the old form's trailing ", " */
    if (n)
        fx_config_add(&c, "%s", members);
    fx_config_room(&c, "lobby", NULL);
    return fx_daemon_start(d, &c, name);
}

/* ==== Clients ==== */

/* Says hello: to `room` as `role`, as `avatar` (NULL: none), with `extra`
 * more members of the message (NULL or e.g. "\"telemetry\":true"). */
static inline void fx_hello(wsc_client *c, const char *room, const char *role, const char *avatar,
                            const char *extra)
{
    char msg[4096];
    snprintf(msg, sizeof msg, "{\"type\":\"hello\",\"room\":\"%s\",\"role\":\"%s\"%s%s%s%s%s}",
             room, role, avatar ? ",\"avatar\":\"" : "", avatar ? avatar : "", avatar ? "\"" : "",
             extra ? "," : "", extra ? extra : "");
    wsc_send_text(c, msg);
}

/* ==== Speech ==== */

/* The real speech (speech_fixture.h) Opus-encoded like a voice client
 * (16 kHz, 24 kb/s, 20 ms), its first `max_s` seconds (0: all); exits
 * failing when it does not read or encode. */
static inline void fx_load_speech(av_opus_stream *out, double max_s)
{
    float *pcm;
    size_t n;
    int rate;
    av_error err;
    if (av_audio_read_all(speech_wav(), 16000, &pcm, &n, &rate, &err) != 0) {
        fprintf(stderr, "FAIL: %s\n", err.msg);
        exit(1);
    }
    if (max_s > 0 && n > (size_t)(max_s * 16000))
        n = (size_t)(max_s * 16000);
    av_opus_options o = AV_OPUS_OPTIONS_DEFAULT;
    if (av_opus_encode(pcm, n, &o, out, &err) != 0) {
        fprintf(stderr, "FAIL: %s\n", err.msg);
        exit(1);
    }
    free(pcm);
}

#endif
