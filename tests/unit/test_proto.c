/* test_proto: the C codec of avatar.v1 against the shared test vectors
 * (proto/vectors/vectors.json, computed from the spec by an independent
 * generator), plus properties no list of cases covers: every truncation and
 * random garbage is rejected without reading out of bounds (buffers are
 * allocated at their exact size, so ASan sees any overread), the Opus TOC
 * rule agrees with libopus for every TOC byte, every one-character change to
 * a token breaks it, and the error-code table is consistent.
 */
#include "av_test.h"
#include "av_proto.h"
#include "av_proto_msg.h"
#include "av_token.h"

#include <jansson.h>
#include <math.h>
#include <opus.h>

/* ==== Helpers ==== */

static const char *case_name = "";

/* Numbers compare by value (5 == 5.0), the rest structurally. */
static int same_json(json_t *a, json_t *b)
{
    if (json_is_number(a) && json_is_number(b))
        return json_number_value(a) == json_number_value(b);
    if (json_is_object(a) && json_is_object(b)) {
        if (json_object_size(a) != json_object_size(b))
            return 0;
        const char *k;
        json_t *v;
        json_object_foreach(a, k, v) {
            json_t *w = json_object_get(b, k);
            if (!w || !same_json(v, w))
                return 0;
        }
        return 1;
    }
    if (json_is_array(a) && json_is_array(b)) {
        if (json_array_size(a) != json_array_size(b))
            return 0;
        for (size_t i = 0; i < json_array_size(a); i++)
            if (!same_json(json_array_get(a, i), json_array_get(b, i)))
                return 0;
        return 1;
    }
    return json_equal(a, b);
}

static void check_same(json_t *got, json_t *want, const char *what)
{
    int ok = same_json(got, want);
    if (!ok) {
        char *g = json_dumps(got, JSON_COMPACT), *w = json_dumps(want, JSON_COMPACT);
        CHECK(ok, "%s: %s:\n  got  %s\n  want %s", case_name, what, g, w);
        free(g);
        free(w);
    } else {
        CHECK(ok, "%s", what);
    }
}

/* Hex to a malloc'd buffer of exactly the decoded size (NULL for none). */
static uint8_t *unhex(const char *hex, size_t *len)
{
    size_t n = strlen(hex) / 2;
    uint8_t *b = n ? malloc(n) : NULL;
    for (size_t i = 0; i < n; i++)
        sscanf(hex + 2 * i, "%2hhx", &b[i]);
    *len = n;
    return b;
}

static char *tohex(const uint8_t *b, size_t n)
{
    char *s = malloc(2 * n + 1);
    for (size_t i = 0; i < n; i++)
        sprintf(s + 2 * i, "%02x", b[i]);
    s[2 * n] = '\0';
    return s;
}

static avp_dir case_dir(json_t *c)
{
    const char *d = json_string_value(json_object_get(c, "dir"));
    if (!d)
        return AVP_ANY_DIR;
    return strcmp(d, "to_server") == 0 ? AVP_TO_SERVER : AVP_TO_CLIENT;
}

static uint64_t u(json_t *o, const char *k) { return (uint64_t)json_number_value(json_object_get(o, k)); }

static void check_error(const avp_error *err, json_t *c)
{
    const char *want = json_string_value(json_object_get(c, "error"));
    const char *mentions = json_string_value(json_object_get(c, "mentions"));
    CHECK(avp_code_name(err->code) && strcmp(avp_code_name(err->code), want) == 0,
          "%s: error %s (%s), expected %s", case_name, avp_code_name(err->code) ?: "?", err->msg,
          want);
    if (mentions)
        CHECK(strstr(err->msg, mentions), "%s: error '%s' lacks '%s'", case_name, err->msg,
              mentions);
}

/* ==== Binary frames: struct <-> the vectors' decoded JSON ==== */

static json_t *packet_json(const uint8_t *p, size_t n)
{
    char *h = tohex(p, n);
    json_t *s = json_string(h);
    free(h);
    return s;
}

static json_t *event_json(const avp_event *e)
{
    return json_pack("{s:I, s:I, s:I, s:I, s:I, s:I}", "avatar", (json_int_t)e->avatar,
                     "segment", (json_int_t)e->segment, "frame", (json_int_t)e->frame,
                     "audio_seq", (json_int_t)e->audio_seq, "start_time",
                     (json_int_t)e->start_time, "flags", (json_int_t)e->flags);
}

/* Decodes a frame into the vectors' JSON form; NULL with err on failure. */
static json_t *decode_frame(const uint8_t *b, size_t n, avp_dir dir, avp_error *err)
{
    int type = avp_frame_type(b, n, dir, err);
    if (type == AVP_FRAME_AUDIO) {
        avp_audio a;
        if (avp_audio_decode(b, n, &a, err))
            return NULL;
        return json_pack("{s:s, s:i, s:i, s:I, s:o}", "type", "audio", "flags", a.flags,
                         "duration", a.duration, "seq", (json_int_t)a.seq, "opus",
                         packet_json(a.opus, a.opus_len));
    }
    if (type == AVP_FRAME_EVENTS) {
        avp_event ev[AVP_EVENTS_MAX];
        size_t count;
        if (avp_events_decode(b, n, ev, AVP_EVENTS_MAX, &count, err))
            return NULL;
        json_t *list = json_array();
        for (size_t i = 0; i < count; i++)
            json_array_append_new(list, event_json(&ev[i]));
        return json_pack("{s:s, s:o}", "type", "events", "events", list);
    }
    if (type == AVP_FRAME_RELAY) {
        avp_relay r;
        if (avp_relay_decode(b, n, &r, err))
            return NULL;
        return json_pack("{s:s, s:i, s:i, s:I, s:I, s:I, s:o}", "type", "relay", "flags",
                         r.flags, "duration", r.duration, "avatar", (json_int_t)r.avatar, "time",
                         (json_int_t)r.time, "seq", (json_int_t)r.seq, "opus",
                         packet_json(r.opus, r.opus_len));
    }
    if (type == AVP_FRAME_TELEMETRY) {
        static avp_telemetry t;
        if (avp_telemetry_decode(b, n, &t, err))
            return NULL;
        json_t *belief = json_array();
        for (int i = 0; i < t.nstates; i++)
            json_array_append_new(belief, json_real(t.belief[i]));
        return json_pack("{s:s, s:i, s:I, s:I, s:f, s:f, s:o}", "type", "telemetry", "flags",
                         t.flags, "avatar", (json_int_t)t.avatar, "time", (json_int_t)t.time,
                         "pitch", (double)t.pitch, "intensity", (double)t.intensity, "belief",
                         belief);
    }
    return NULL;
}

/* Encodes the vectors' JSON form of a frame; returns the byte count (0 on error). */
static size_t encode_frame(json_t *d, uint8_t *buf, size_t cap, avp_error *err)
{
    const char *type = json_string_value(json_object_get(d, "type"));
    size_t plen = 0, n = 0;
    uint8_t *packet = NULL;
    if (json_object_get(d, "opus"))
        packet = unhex(json_string_value(json_object_get(d, "opus")), &plen);
    if (strcmp(type, "audio") == 0) {
        avp_audio a = {(uint8_t)u(d, "flags"), (uint16_t)u(d, "duration"), (uint32_t)u(d, "seq"),
                       packet, plen};
        n = avp_audio_encode(&a, buf, cap, err);
    } else if (strcmp(type, "events") == 0) {
        json_t *list = json_object_get(d, "events");
        size_t count = json_array_size(list);
        avp_event *ev = calloc(count ? count : 1, sizeof *ev);
        for (size_t i = 0; i < count; i++) {
            json_t *e = json_array_get(list, i);
            ev[i] = (avp_event){(uint32_t)u(e, "avatar"), (uint32_t)u(e, "segment"),
                                (uint32_t)u(e, "frame"), (uint32_t)u(e, "audio_seq"),
                                u(e, "start_time"), (uint16_t)u(e, "flags")};
        }
        n = avp_events_encode(ev, count, buf, cap, err);
        free(ev);
    } else if (strcmp(type, "relay") == 0) {
        avp_relay r = {(uint8_t)u(d, "flags"), (uint16_t)u(d, "duration"), (uint32_t)u(d, "avatar"),
                       u(d, "time"), (uint32_t)u(d, "seq"), packet, plen};
        n = avp_relay_encode(&r, buf, cap, err);
    } else if (strcmp(type, "telemetry") == 0) {
        static avp_telemetry t;
        json_t *belief = json_object_get(d, "belief");
        t.flags = (uint8_t)u(d, "flags");
        t.avatar = (uint32_t)u(d, "avatar");
        t.time = u(d, "time");
        t.pitch = (float)json_number_value(json_object_get(d, "pitch"));
        t.intensity = (float)json_number_value(json_object_get(d, "intensity"));
        t.nstates = (uint16_t)json_array_size(belief);
        for (int i = 0; i < t.nstates; i++)
            t.belief[i] = (float)json_number_value(json_array_get(belief, (size_t)i));
        n = avp_telemetry_encode(&t, buf, cap, err);
    }
    free(packet);
    return n;
}

static void binary_case(json_t *c)
{
    size_t n;
    uint8_t *bytes = unhex(json_string_value(json_object_get(c, "hex")), &n);
    avp_error err = {0};
    json_t *want = json_object_get(c, "decoded");
    json_t *got = decode_frame(bytes, n, case_dir(c), &err);
    if (want) {
        CHECK(got, "%s: decode failed: %s", case_name, err.msg);
        if (got)
            check_same(got, want, "decoded fields");
        if (!json_is_true(json_object_get(c, "decode_only"))) {
            static uint8_t buf[65536];
            size_t m = encode_frame(want, buf, sizeof buf, &err);
            char *hex = tohex(buf, m);
            CHECK(m == n && memcmp(buf, bytes, n) == 0, "%s: encoded %s (%s)", case_name, hex,
                  err.msg);
            free(hex);
            /* one byte short of the exact size must fail, not overflow */
            if (m > 0)
                CHECK(encode_frame(want, buf, m - 1, &err) == 0, "%s: short buffer", case_name);
        }
    } else {
        CHECK(!got, "%s: an invalid frame decoded", case_name);
        if (!got)
            check_error(&err, c);
    }
    json_decref(got);
    free(bytes);
}

/* ==== JSON messages ==== */

/* A ping's client_time comes back in the pong as the text received. */
static void check_echo(const avp_msg *ping, const char *text)
{
    CHECK(ping->type == AVP_MSG_PING && ping->ping.client_time_text &&
              strcmp(ping->ping.client_time_text, text) == 0,
          "%s: the ping keeps client_time's text %s (got %s)", case_name, text,
          ping->ping.client_time_text ? ping->ping.client_time_text : "none");
    avp_msg pong = {.type = AVP_MSG_PONG};
    pong.pong = (avp_pong){.client_time = ping->ping.client_time, .server_time = 77,
                           .client_time_text = ping->ping.client_time_text};
    avp_error err = {0};
    char *out = avp_msg_dump(&pong, &err), want[160];
    snprintf(want, sizeof want, "{\"type\":\"pong\",\"client_time\":%s,\"server_time\":77}", text);
    CHECK(out && strcmp(out, want) == 0, "%s: the pong echoes it: %s", case_name, out ? out : err.msg);
    avp_msg back;
    CHECK(out && avp_msg_parse(out, strlen(out), AVP_TO_CLIENT, &back, &err) == 0,
          "%s: the echoing pong parses: %s", case_name, err.msg);
    if (out && back.type)
        avp_msg_free(&back);
    free(out);
}

static void json_case(json_t *c)
{
    const char *text = json_string_value(json_object_get(c, "text"));
    json_t *want = json_object_get(c, "decoded");
    avp_msg m;
    avp_error err = {0};
    int rc = avp_msg_parse(text, strlen(text), case_dir(c), &m, &err);
    if (!want) {
        CHECK(rc != 0, "%s: an invalid message parsed", case_name);
        if (rc == 0)
            avp_msg_free(&m);
        else
            check_error(&err, c);
        return;
    }
    CHECK(rc == 0, "%s: parse failed: %s", case_name, err.msg);
    if (rc)
        return;
    json_t *built = avp_msg_json(&m, &err);
    CHECK(built, "%s: build failed: %s", case_name, err.msg);
    if (built)
        check_same(built, want, "canonical form");
    const char *echo = json_string_value(json_object_get(c, "client_time_text"));
    if (echo)
        check_echo(&m, echo);
    /* the builder's text parses back to the same message */
    char *again = avp_msg_dump(&m, &err);
    avp_msg m2;
    CHECK(again && avp_msg_parse(again, strlen(again), AVP_ANY_DIR, &m2, &err) == 0,
          "%s: the built text does not parse: %s", case_name, err.msg);
    if (again && m2.type) {
        json_t *b2 = avp_msg_json(&m2, &err);
        check_same(b2, want, "rebuilt from the built text");
        json_decref(b2);
        avp_msg_free(&m2);
    }
    free(again);
    json_decref(built);
    avp_msg_free(&m);
}

/* A batch frame (hello.batch): each element as its own message would be. */
static void batch_case(json_t *c)
{
    const char *text = json_string_value(json_object_get(c, "text"));
    json_t *want = json_object_get(c, "decoded");
    avp_msg *m = NULL;
    size_t n = 99;
    avp_error err = {0};
    int rc = avp_msgs_parse(text, strlen(text), case_dir(c), &m, &n, &err);
    if (!want) {
        CHECK(rc != 0 && !m && n == 0, "%s: an invalid batch parsed", case_name);
        if (rc == 0)
            avp_msgs_free(m, n);
        else
            check_error(&err, c);
        return;
    }
    CHECK(rc == 0 && n == json_array_size(want), "%s: parsed %d, %zu messages: %s", case_name,
          rc, n, err.msg);
    for (size_t i = 0; rc == 0 && i < n && i < json_array_size(want); i++) {
        json_t *built = avp_msg_json(&m[i], &err);
        CHECK(built, "%s: build failed: %s", case_name, err.msg);
        if (built)
            check_same(built, json_array_get(want, i), "batch element");
        json_decref(built);
    }
    avp_msgs_free(m, n);
}

/* ==== Tokens ==== */

static void check_token_fields(const avp_token *t, json_t *d)
{
    const char *role = json_string_value(json_object_get(d, "role"));
    CHECK(strcmp(t->room, json_string_value(json_object_get(d, "room"))) == 0 &&
          strcmp(t->avatar, json_string_value(json_object_get(d, "avatar"))) == 0 &&
          strcmp(avp_role_name(t->role), role) == 0 && (uint64_t)t->expires == u(d, "expires"),
          "%s: token fields %s/%s/%s/%lld", case_name, t->room, t->avatar,
          avp_role_name(t->role), (long long)t->expires);
}

static void token_checks(const avp_token *t, json_t *checks)
{
    for (size_t i = 0; i < json_array_size(checks); i++) {
        json_t *k = json_array_get(checks, i);
        avp_role role;
        avp_role_parse(json_string_value(json_object_get(k, "role")), &role);
        avp_error err = {0};
        int rc = avp_token_check(t, json_string_value(json_object_get(k, "room")),
                                 json_string_value(json_object_get(k, "avatar")), role, &err);
        const char *want = json_string_value(json_object_get(k, "error"));
        if (!want)
            CHECK(rc == 0, "%s: check %zu refused: %s", case_name, i, err.msg);
        else
            CHECK(rc != 0 && strcmp(avp_code_name(err.code), want) == 0,
                  "%s: check %zu gave %s, expected %s", case_name, i,
                  rc ? avp_code_name(err.code) : "success", want);
    }
}

static void token_case(json_t *c)
{
    const char *tok = json_string_value(json_object_get(c, "token"));
    const char *secret = json_string_value(json_object_get(c, "secret"));
    int64_t now = (int64_t)u(c, "now");
    json_t *d = json_object_get(c, "decoded");
    const char *status = json_string_value(json_object_get(c, "status"));
    avp_token t;
    avp_error err = {0};
    avp_token_status st = avp_token_verify(tok, secret, strlen(secret), now, &t, &err);
    if (!status) {
        CHECK(st == AVP_TOKEN_OK, "%s: verify failed: %s", case_name, err.msg);
        if (st == AVP_TOKEN_OK) {
            check_token_fields(&t, d);
            token_checks(&t, json_object_get(c, "checks"));
        }
        if (json_is_true(json_object_get(c, "decode_only")))
            return; /* a payload in another spelling than the minter's */
        avp_token in = {0};
        snprintf(in.room, sizeof in.room, "%s", json_string_value(json_object_get(d, "room")));
        snprintf(in.avatar, sizeof in.avatar, "%s", json_string_value(json_object_get(d, "avatar")));
        avp_role_parse(json_string_value(json_object_get(d, "role")), &in.role);
        in.expires = (int64_t)u(d, "expires");
        char out[AVP_TOKEN_MAX + 1];
        int rc = avp_token_mint(&in, secret, strlen(secret), out, sizeof out, &err);
        CHECK(rc == 0 && strcmp(out, tok) == 0, "%s: minted %s (%s)", case_name,
              rc ? "nothing" : out, err.msg);
        return;
    }
    static const char *names[] = {"ok", "malformed", "bad_mac", "expired"};
    CHECK(strcmp(names[st], status) == 0, "%s: status %s (%s), expected %s", case_name, names[st],
          err.msg, status);
    check_error(&err, c);
    if (d && st == AVP_TOKEN_EXPIRED)
        check_token_fields(&t, d);
}

static void run_vectors(void)
{
    const char *path = getenv("AVATAR_PROTO_VECTORS");
    json_error_t jerr;
    json_t *doc = json_load_file(path ? path : "proto/vectors/vectors.json", 0, &jerr);
    CHECK(doc, "vectors: %s (line %d)", jerr.text, jerr.line);
    if (!doc)
        return;
    json_t *errors = json_object_get(doc, "errors");
    size_t i;
    json_t *e;
    json_array_foreach(errors, i, e) {
        int code = (int)json_integer_value(json_object_get(e, "code"));
        const char *name = avp_code_name(code);
        CHECK(name && strcmp(name, json_string_value(json_object_get(e, "name"))) == 0 &&
              avp_code_fatal(code) == json_is_true(json_object_get(e, "fatal")),
              "error %d: %s/%d differs from the protocol's table", code, name ?: "?",
              avp_code_fatal(code));
    }
    CHECK(json_array_size(errors) == AVP_NCODES - 1, "the table has every code");
    json_t *cases = json_object_get(doc, "cases");
    int counts[4] = {0};
    for (i = 0; i < json_array_size(cases); i++) {
        json_t *c = json_array_get(cases, i);
        const char *kind = json_string_value(json_object_get(c, "kind"));
        case_name = json_string_value(json_object_get(c, "name"));
        if (strcmp(kind, "binary") == 0)
            binary_case(c), counts[0]++;
        else if (strcmp(kind, "json") == 0)
            json_case(c), counts[1]++;
        else if (strcmp(kind, "token") == 0)
            token_case(c), counts[2]++;
        else if (strcmp(kind, "batch") == 0)
            batch_case(c), counts[3]++;
        else
            CHECK(0, "%s: unknown kind %s", case_name, kind);
    }
    printf("vectors: %d binary, %d json, %d token, %d batch cases\n", counts[0], counts[1],
           counts[2], counts[3]);
    CHECK(counts[0] >= 20 && counts[1] >= 20 && counts[2] >= 10 && counts[3] >= 6,
          "vectors cover every kind");
    json_decref(doc);
}

/* ==== Properties ==== */

/* The TOC rule (mono, 10..60 ms) agrees with libopus on every TOC byte and count. */
static void test_opus_toc(void)
{
    int disagree = 0;
    for (int toc = 0; toc < 256; toc++)
        for (int b1 = 0; b1 < 64; b1++) {
            uint8_t p[2] = {(uint8_t)toc, (uint8_t)b1};
            size_t len = (toc & 3) == 3 ? 2 : 1;
            int ours = avp_opus_samples(p, len);
            int theirs = opus_packet_get_nb_samples(p, (opus_int32)len, 48000);
            if (theirs <= 0 || theirs > 5760)
                theirs = -1;
            disagree += ours != theirs;
        }
    CHECK(disagree == 0, "avp_opus_samples disagrees with libopus on %d packets", disagree);
    CHECK(avp_opus_samples(NULL, 0) == -1, "empty packet");
}

static uint64_t rng = 0x9e3779b97f4a7c15u;
static uint32_t next_rand(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (uint32_t)(rng >> 16);
}

/* Two events frames merge into one that decodes as both, in order; anything
 * but two well-formed events frames, or too little room, leaves it alone. */
static void test_events_append(void)
{
    avp_event a[2] = {{1, 2, 3, 4, 5, AVP_EVENT_SPEAKING}, {6, 7, 8, 9, 10, 0}};
    avp_event b[1] = {{11, 12, 13, 14, 15, AVP_EVENT_HAS_AUDIO_SEQ}};
    uint8_t fa[256], fb[64], relay[64];
    avp_error err;
    size_t na = avp_events_encode(a, 2, fa, sizeof fa, &err);
    size_t nb = avp_events_encode(b, 1, fb, sizeof fb, &err);
    CHECK(avp_events_append(fa, na, avp_events_size(3) - 1, fb, nb) == 0, "appended without room");
    size_t n = avp_events_append(fa, na, sizeof fa, fb, nb);
    CHECK(n == avp_events_size(3), "merged frame is %zu bytes", n);
    avp_event out[4];
    size_t count = 0;
    CHECK(avp_events_decode(fa, n, out, 4, &count, &err) == 0, "merged frame: %s", err.msg);
    CHECK(count == 3 && out[0].avatar == 1 && out[1].avatar == 6 && out[2].avatar == 11 &&
              out[2].start_time == 15 && out[2].flags == AVP_EVENT_HAS_AUDIO_SEQ,
          "merged frame decodes as %zu events, not a then b", count);
    uint8_t pkt[4] = {0x48};
    avp_relay r = {0, 960, 3, 123456, 7, pkt, sizeof pkt};
    size_t nr = avp_relay_encode(&r, relay, sizeof relay, &err);
    CHECK(avp_events_append(fa, n, sizeof fa, relay, nr) == 0, "a relay frame was appended");
    CHECK(avp_events_append(fa, n - 1, sizeof fa, fb, nb) == 0, "a truncated frame was extended");
}

/* Every proper prefix of a fixed-size frame fails; garbage fails or re-encodes. */
static void test_truncation_and_garbage(void)
{
    avp_event ev[3] = {{1, 2, 3, 4, 5, AVP_EVENT_SPEAKING}, {6, 7, 8, 9, 10, 0}, {0}};
    uint8_t full[256];
    avp_error err;
    size_t n = avp_events_encode(ev, 3, full, sizeof full, &err);
    int prefix_ok = 0;
    for (size_t k = 0; k < n; k++) {
        uint8_t *b = malloc(k ? k : 1);
        memcpy(b, full, k);
        avp_event out[3];
        size_t count;
        prefix_ok += avp_events_decode(b, k, out, 3, &count, &err) == 0;
        free(b);
    }
    CHECK(prefix_ok == 0, "%d truncated events frames decoded", prefix_ok);

    /* valid seeds, so that mutations of a few bytes often stay valid */
    uint8_t seeds[4][64];
    size_t seed_len[4];
    uint8_t pkt[20] = {0x48};
    avp_audio a = {0, 960, 7, pkt, sizeof pkt};
    avp_relay r = {0, 960, 3, 123456, 7, pkt, sizeof pkt};
    avp_telemetry *t = calloc(1, sizeof *t);
    *t = (avp_telemetry){.avatar = 1, .time = 9, .pitch = 100, .nstates = 3,
                         .belief = {0.25f, 0.25f, 0.5f}};
    seed_len[0] = avp_audio_encode(&a, seeds[0], 64, &err);
    seed_len[1] = avp_relay_encode(&r, seeds[1], 64, &err);
    seed_len[2] = avp_telemetry_encode(t, seeds[2], 64, &err);
    seed_len[3] = avp_events_encode(ev, 1, seeds[3], 64, &err);
    free(t);

    int accepted = 0, mismatched = 0, wrong_code = 0;
    for (int round = 0; round < 40000; round++) {
        size_t len;
        uint8_t *b;
        if (round % 2) { /* random bytes, a known type byte most of the time */
            len = next_rand() % 64;
            b = malloc(len ? len : 1);
            for (size_t i = 0; i < len; i++)
                b[i] = (uint8_t)next_rand();
            if (len)
                b[0] = (uint8_t[]){AVP_FRAME_AUDIO, AVP_FRAME_EVENTS, AVP_FRAME_RELAY,
                                   AVP_FRAME_TELEMETRY, b[0]}[next_rand() % 5];
        } else { /* a seed with 1 to 3 bytes changed, maybe cut short or extended */
            int s = next_rand() % 4;
            len = seed_len[s];
            if (next_rand() % 4 == 0)
                len = next_rand() % (len + 8);
            b = calloc(len ? len : 1, 1);
            memcpy(b, seeds[s], len < seed_len[s] ? len : seed_len[s]);
            for (int k = next_rand() % 3 + 1; k > 0 && len; k--)
                b[next_rand() % len] = (uint8_t)next_rand();
        }
        json_t *got = decode_frame(b, len, AVP_ANY_DIR, &err);
        if (got) {
            accepted++;
            static uint8_t again[65536];
            size_t m = encode_frame(got, again, sizeof again, &err);
            /* events carry reserved bytes that re-encode as 0 */
            if (len && b[0] != AVP_FRAME_EVENTS)
                mismatched += m != len || memcmp(again, b, len) != 0;
            json_decref(got);
        } else {
            wrong_code += err.code != AVP_ERR_BAD_FRAME && err.code != AVP_ERR_UNKNOWN_TYPE;
        }
        free(b);
    }
    printf("garbage: %d of 40000 random or mutated frames were valid\n", accepted);
    CHECK(accepted > 1000, "mutations reach the accepting paths: %d", accepted);
    CHECK(mismatched == 0, "%d accepted garbage frames re-encode differently", mismatched);
    CHECK(wrong_code == 0, "%d rejections with a code other than bad_frame/unknown_type",
          wrong_code);
}

/* Every truncation of every valid message is rejected as bad_message. */
static void test_json_truncation(void)
{
    const char *text = "{\"type\":\"hello\",\"room\":\"lobby\",\"role\":\"both\",\"avatar\":\"Zoë\"}";
    size_t n = strlen(text);
    int parsed = 0, wrong = 0;
    for (size_t k = 0; k < n; k++) {
        char *b = malloc(k ? k : 1);
        memcpy(b, text, k);
        avp_msg m;
        avp_error err;
        if (avp_msg_parse(b, k, AVP_TO_SERVER, &m, &err) == 0) {
            parsed++;
            avp_msg_free(&m);
        } else {
            wrong += err.code != AVP_ERR_BAD_MESSAGE;
        }
        free(b);
    }
    CHECK(parsed == 0 && wrong == 0, "truncated hello: %d parsed, %d wrong codes", parsed, wrong);
}

static void test_builders(void)
{
    avp_error err;
    avp_msg m = {.type = AVP_MSG_HELLO};
    m.hello.role = AVP_ROLE_LISTENER;
    char *s = avp_msg_dump(&m, &err);
    CHECK(!s, "a hello without room is not built");
    if (!s)
        CHECK_ERR(err.msg, "'room'");
    free(s);

    avp_weight w[2] = {{"happy", 0.5}, {"sad", 2.0}};
    m = (avp_msg){.type = AVP_MSG_STYLE};
    m.style.count = 2;
    m.style.weights = w;
    s = avp_msg_dump(&m, &err);
    CHECK(!s && err.code == AVP_ERR_BAD_MESSAGE, "a weight of 2 is not built");
    if (!s)
        CHECK_ERR(err.msg, "'weights.sad'");
    free(s);

    avp_error e;
    avp_error_set(&e, AVP_ERR_SLOW_CONSUMER, "send queue over %d bytes", 1 << 20);
    s = avp_msg_dump_error(&e);
    avp_msg back;
    CHECK(s && avp_msg_parse(s, strlen(s), AVP_TO_CLIENT, &back, &err) == 0, "error message");
    if (s && back.type == AVP_MSG_ERROR) {
        CHECK(back.error.code == AVP_ERR_SLOW_CONSUMER && back.error.fatal &&
              strcmp(back.error.name, "slow_consumer") == 0 &&
              strstr(back.error.message, "1048576"), "error fields: %s", s);
        avp_msg_free(&back);
    }
    free(s);

    avp_audio a = {0, 960, 1, (const uint8_t[]){0x48, 1, 2}, 3};
    uint8_t buf[16];
    CHECK(avp_audio_encode(&a, buf, sizeof buf, &err) == 11, "audio encodes");
    a.duration = 480;
    CHECK(avp_audio_encode(&a, buf, sizeof buf, &err) == 0 && err.code == AVP_ERR_BAD_FRAME,
          "an audio frame whose duration disagrees with its TOC is not encoded");
}

static void test_codes(void)
{
    int ok = 1;
    for (int c = 1; c < AVP_NCODES; c++) {
        const char *name = avp_code_name(c);
        ok &= name && avp_code_from_name(name) == c && avp_code_meaning(c) != NULL;
    }
    CHECK(ok, "every code has a unique name and a meaning");
    CHECK(avp_code_name(0) == NULL && avp_code_name(AVP_NCODES) == NULL, "out of range");
    CHECK(avp_code_fatal(AVP_ERR_BAD_TOKEN) && !avp_code_fatal(AVP_ERR_BAD_FRAME) &&
          avp_code_fatal(AVP_ERR_SLOW_CONSUMER) && !avp_code_fatal(AVP_ERR_NOT_SPEAKER),
          "fatality");
    CHECK(avp_role_allows(AVP_ROLE_BOTH, AVP_ROLE_SPEAKER) &&
          !avp_role_allows(AVP_ROLE_LISTENER, AVP_ROLE_BOTH) &&
          avp_role_allows(AVP_ROLE_SPEAKER, AVP_ROLE_SPEAKER), "role grants");
}

/* A token verifies until its expiry second, and any one-character change breaks it. */
static void test_token_properties(void)
{
    uint8_t secret[32];
    for (int i = 0; i < 32; i++)
        secret[i] = (uint8_t)next_rand();
    avp_token t = {.room = "lobby", .avatar = "alice", .role = AVP_ROLE_SPEAKER, .expires = 2000};
    char tok[AVP_TOKEN_MAX + 1];
    avp_error err;
    CHECK(avp_token_mint(&t, secret, sizeof secret, tok, sizeof tok, &err) == 0, "mint: %s",
          err.msg);
    avp_token out;
    CHECK(avp_token_verify(tok, secret, sizeof secret, 1999, &out, &err) == AVP_TOKEN_OK,
          "valid one second before expiry");
    CHECK(avp_token_verify(tok, secret, sizeof secret, 2000, &out, &err) == AVP_TOKEN_EXPIRED &&
          err.code == AVP_ERR_TOKEN_EXPIRED, "expired at its expiry second");
    secret[0] ^= 1;
    CHECK(avp_token_verify(tok, secret, sizeof secret, 0, &out, &err) == AVP_TOKEN_BAD_MAC,
          "one bit of secret changed");
    secret[0] ^= 1;
    static const char alphabet[] = "ABCabc019-_.+/=";
    int verified = 0;
    size_t n = strlen(tok);
    for (size_t i = 0; i < n; i++)
        for (const char *a = alphabet; *a; a++) {
            if (*a == tok[i])
                continue;
            char changed[AVP_TOKEN_MAX + 1];
            memcpy(changed, tok, n + 1);
            changed[i] = *a;
            verified += avp_token_verify(changed, secret, sizeof secret, 0, &out, &err) == AVP_TOKEN_OK;
        }
    CHECK(verified == 0, "%d one-character changes still verify", verified);

    char small[40];
    CHECK(avp_token_mint(&t, secret, sizeof secret, small, sizeof small, &err) == -1,
          "mint into a small buffer fails");
    CHECK(avp_token_mint(&t, secret, 0, tok, sizeof tok, &err) == -1, "an empty secret is refused");
    avp_token bad = {.room = "a room", .avatar = "x", .role = AVP_ROLE_LISTENER, .expires = 1};
    CHECK(avp_token_mint(&bad, secret, sizeof secret, tok, sizeof tok, &err) == -1,
          "a bad room name is refused");
    avp_token latin1 = {.room = "lobby", .avatar = "Zo\xeb", .role = AVP_ROLE_SPEAKER, .expires = 1};
    CHECK(avp_token_mint(&latin1, secret, sizeof secret, tok, sizeof tok, &err) == -1,
          "an avatar name that is not UTF-8 is refused");
    CHECK(avp_token_check(&t, "lobby", "alice", (avp_role)0, &err) == -1 &&
          err.code == AVP_ERR_WRONG_ROLE, "role 0 is no role");
}

/* Labels are well-formed UTF-8 without control characters. */
static void test_labels(void)
{
    CHECK(avp_label_ok("Zo\xc3\xab \xf0\x9f\x8e\xa4", 64), "UTF-8 with a 4-byte sequence");
    const char *bad[] = {"", "a\tb", "x\x7f", "\xc3", "\xc0\xaf", "\xed\xa0\x80",
                         "\xf4\x90\x80\x80", "\xe2\x82", "\xff"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        CHECK(!avp_label_ok(bad[i], 64), "label %zu is refused", i);
    CHECK(avp_label_ok("\xe2\x82\xac", 3) && !avp_label_ok("\xe2\x82\xac", 2),
          "the limit counts bytes");
    CHECK(avp_ident_ok("r.1_x-Y") && !avp_ident_ok("a b") && !avp_ident_ok(""), "identifiers");

    avp_msg m = {.type = AVP_MSG_PING};
    m.ping.client_time = NAN;
    avp_error err;
    char *s = avp_msg_dump(&m, &err);
    CHECK(!s, "a NaN client_time is not built");
    if (!s)
        CHECK_ERR(err.msg, "'client_time'");
    free(s);
}

/* avp_batch_append builds what avp_msgs_parse reads: the messages in order. */
static void test_batch_append(void)
{
    const char *msgs[] = {"{\"type\":\"joined\",\"avatar\":{\"id\":2,\"name\":\"bob\",\"speaking\":false}}",
                          "{\"type\":\"speaking\",\"avatar\":2,\"speaking\":true,\"time\":5120000}",
                          "{\"type\":\"left\",\"avatar\":2}"};
    static char frame[1 << 17];
    size_t len = strlen(msgs[0]);
    memcpy(frame, msgs[0], len);
    unsigned count = 1;
    for (int i = 1; i < 3; i++) {
        size_t n = avp_batch_append(frame, len, sizeof frame, &count, msgs[i], strlen(msgs[i]));
        CHECK(n > len && count == (unsigned)i + 1, "append %d: length %zu -> %zu, count %u", i,
              len, n, count);
        len = n;
    }
    avp_msg *m = NULL;
    size_t n = 0;
    avp_error err = {0};
    int rc = avp_msgs_parse(frame, len, AVP_TO_CLIENT, &m, &n, &err);
    CHECK(rc == 0 && n == 3 && m[0].type == AVP_MSG_JOINED && m[1].type == AVP_MSG_SPEAKING &&
              m[2].type == AVP_MSG_LEFT && m[1].speaking.time == 5120000,
          "a built batch parses back in order (%d, %zu: %s)", rc, n, err.msg);
    avp_msgs_free(m, n);
    /* no room: the frame is left as it was */
    static char before[sizeof frame];
    memcpy(before, frame, len);
    CHECK(avp_batch_append(frame, len, len + strlen(msgs[2]), &count, msgs[2], strlen(msgs[2])) == 0 &&
              count == 3 && memcmp(before, frame, len) == 0,
          "an append that does not fit changes nothing");
    unsigned zero = 0;
    CHECK(avp_batch_append(frame, len, sizeof frame, &zero, msgs[2], 4) == 0 && zero == 0,
          "a frame of no message takes none");
    /* up to AVP_BATCH_MAX, then no more */
    len = strlen(msgs[2]);
    memcpy(frame, msgs[2], len);
    count = 1;
    for (size_t k; (k = avp_batch_append(frame, len, sizeof frame, &count, msgs[2], strlen(msgs[2])));)
        len = k;
    CHECK(count == AVP_BATCH_MAX, "a batch stops at %d messages (%u)", AVP_BATCH_MAX, count);
    rc = avp_msgs_parse(frame, len, AVP_TO_CLIENT, &m, &n, &err);
    CHECK(rc == 0 && n == AVP_BATCH_MAX, "the full batch parses (%d, %zu: %s)", rc, n, err.msg);
    avp_msgs_free(m, n);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(run_vectors), AV_CASE(test_opus_toc),
                                         AV_CASE(test_events_append), AV_CASE(test_batch_append),
                                         AV_CASE(test_truncation_and_garbage),
                                         AV_CASE(test_json_truncation), AV_CASE(test_builders),
                                         AV_CASE(test_codes), AV_CASE(test_token_properties),
                                         AV_CASE(test_labels)};
    return AV_TEST_RUN(argc, argv, cases);
}
