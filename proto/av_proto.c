/* av_proto: error codes, names and the binary frames of avatar.v1 (see
 * av_proto.h and PROTOCOL.md). Multi-byte fields are little-endian and read
 * byte by byte, so the code is independent of the host's order and alignment.
 */
#include "av_proto.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

/* ==== Errors ==== */

typedef struct code_info {
    const char *name;
    int fatal;
    const char *meaning;
} code_info;

/* Indexed by avp_code; PROTOCOL.md's table is this one. */
static const code_info CODES[AVP_NCODES] = {
    [AVP_OK] = {"ok", 0, "no error"},
    [AVP_ERR_BAD_MESSAGE] = {"bad_message", 0,
        "a text frame is not a JSON object, or a field is missing, of the wrong type or "
        "out of range (fatal for hello)"},
    [AVP_ERR_UNKNOWN_TYPE] = {"unknown_type", 0,
        "a JSON type or binary frame type this side does not know; dropped"},
    [AVP_ERR_BAD_FRAME] = {"bad_frame", 0,
        "a binary frame's length, field or Opus TOC is wrong; dropped"},
    [AVP_ERR_MESSAGE_TOO_LARGE] = {"message_too_large", 1,
        "a message exceeds the welcome's max_message_bytes"},
    [AVP_ERR_BINARY_BEFORE_HELLO] = {"binary_before_hello", 1,
        "a binary frame arrived before the session's hello"},
    [AVP_ERR_HELLO_EXPECTED] = {"hello_expected", 1,
        "a JSON message other than hello arrived before hello"},
    [AVP_ERR_DUPLICATE_HELLO] = {"duplicate_hello", 0, "a second hello; ignored"},
    [AVP_ERR_HELLO_TIMEOUT] = {"hello_timeout", 1, "no hello within the server's time limit"},
    [AVP_ERR_BAD_TOKEN] = {"bad_token", 1, "the token is missing, malformed or its MAC is wrong"},
    [AVP_ERR_TOKEN_EXPIRED] = {"token_expired", 1, "the token's expiry time has passed"},
    [AVP_ERR_WRONG_ROOM] = {"wrong_room", 1, "the token is for another room"},
    [AVP_ERR_WRONG_AVATAR] = {"wrong_avatar", 1, "the token is for another avatar"},
    [AVP_ERR_WRONG_ROLE] = {"wrong_role", 1, "the token does not grant the role asked for"},
    [AVP_ERR_NO_SUCH_ROOM] = {"no_such_room", 1,
        "the room does not exist and the server does not create rooms on join"},
    [AVP_ERR_AVATAR_TAKEN] = {"avatar_taken", 1,
        "another session already speaks for this avatar in this room"},
    [AVP_ERR_ROOM_FULL] = {"room_full", 1, "the room has its maximum number of speakers"},
    [AVP_ERR_SERVER_FULL] = {"server_full", 1, "the server has its maximum number of sessions"},
    [AVP_ERR_NOT_SPEAKER] = {"not_speaker", 0,
        "audio, style or gesture from a session that joined as listener; dropped"},
    [AVP_ERR_BAD_AUDIO] = {"bad_audio", 0, "the Opus decoder rejected the packet; dropped"},
    [AVP_ERR_RATE_LIMITED] = {"rate_limited", 0,
        "audio or messages faster than real time allows; dropped"},
    [AVP_ERR_UNKNOWN_STYLE] = {"unknown_style", 0,
        "a style weight names a tone the room's controller lacks; that weight is ignored"},
    [AVP_ERR_UNKNOWN_GESTURE] = {"unknown_gesture", 0,
        "a requested gesture the room's library lacks; ignored"},
    [AVP_ERR_SLOW_CONSUMER] = {"slow_consumer", 1,
        "the client stayed over its send-queue limit after coalescing"},
    [AVP_ERR_SHUTTING_DOWN] = {"shutting_down", 1, "the server is stopping"},
    [AVP_ERR_INTERNAL] = {"internal", 1, "a server fault; not the client's doing"},
    [AVP_ERR_BAD_STREAM] = {"bad_stream", 0,
        "a gateway's declare or undeclare the server cannot take (RTP ingest off, not a "
        "gateway, another room, the stream or avatar taken, the room full, no such stream); "
        "nothing changed"},
};

int avp_error_set(avp_error *err, avp_code code, const char *fmt, ...)
{
    if (err) {
        err->code = code;
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->msg, sizeof err->msg, fmt, ap);
        va_end(ap);
    }
    return -1;
}

const char *avp_code_name(int code)
{
    return code > 0 && code < AVP_NCODES ? CODES[code].name : NULL;
}

int avp_code_from_name(const char *name)
{
    for (int c = 1; c < AVP_NCODES; c++)
        if (strcmp(CODES[c].name, name) == 0)
            return c;
    return -1;
}

int avp_code_fatal(int code)
{
    return code > 0 && code < AVP_NCODES ? CODES[code].fatal : 1;
}

const char *avp_code_meaning(int code)
{
    return code > 0 && code < AVP_NCODES ? CODES[code].meaning : NULL;
}

/* ==== Roles and names ==== */

const char *avp_role_name(avp_role role)
{
    switch (role) {
    case AVP_ROLE_LISTENER: return "listener";
    case AVP_ROLE_SPEAKER: return "speaker";
    case AVP_ROLE_BOTH: return "both";
    case AVP_ROLE_GATEWAY: return "gateway";
    case AVP_ROLE_GATEWAY_BIT: break;
    }
    return NULL;
}

int avp_role_parse(const char *s, avp_role *out)
{
    for (int r = AVP_ROLE_LISTENER; r <= AVP_ROLE_GATEWAY; r++)
        if (avp_role_name((avp_role)r) && strcmp(s, avp_role_name((avp_role)r)) == 0) {
            *out = (avp_role)r;
            return 0;
        }
    return -1;
}

int avp_ident_ok(const char *s)
{
    size_t n = 0;
    for (; s[n]; n++) {
        char c = s[n];
        int ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                 c == '_' || c == '.' || c == '-';
        if (!ok)
            return 0;
    }
    return n >= 1 && n <= AVP_NAME_MAX;
}

/* Length of the UTF-8 sequence at s (1..4), or 0 if it is not well formed
 * (RFC 3629: no overlong forms, no surrogates, nothing above U+10FFFF). */
static int utf8_seq(const unsigned char *s)
{
    unsigned c = s[0];
    if (c < 0x80)
        return 1;
    int n = c >= 0xf0 ? 4 : c >= 0xe0 ? 3 : c >= 0xc2 ? 2 : 0;
    if (n == 0 || c > 0xf4)
        return 0;
    for (int i = 1; i < n; i++)
        if ((s[i] & 0xc0) != 0x80)
            return 0;
    if ((c == 0xe0 && s[1] < 0xa0) || (c == 0xed && s[1] > 0x9f) ||
        (c == 0xf0 && s[1] < 0x90) || (c == 0xf4 && s[1] > 0x8f))
        return 0;
    return n;
}

int avp_label_ok(const char *s, size_t max)
{
    const unsigned char *u = (const unsigned char *)s;
    size_t n = 0;
    while (u[n]) {
        if (u[n] < 0x20 || u[n] == 0x7f)
            return 0;
        int k = utf8_seq(u + n);
        if (!k)
            return 0;
        n += (size_t)k;
    }
    return n >= 1 && n <= max;
}

/* ==== Little-endian fields ==== */

static uint16_t get16(const uint8_t *p) { return (uint16_t)(p[0] | p[1] << 8); }

static uint32_t get32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint64_t get64(const uint8_t *p) { return get32(p) | (uint64_t)get32(p + 4) << 32; }

static float getf32(const uint8_t *p)
{
    uint32_t u = get32(p);
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

static void put16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static void put32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

static void put64(uint8_t *p, uint64_t v)
{
    put32(p, (uint32_t)v);
    put32(p + 4, (uint32_t)(v >> 32));
}

static void putf32(uint8_t *p, float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    put32(p, u);
}

/* ==== Frame types and Opus packets ==== */

int avp_frame_type(const uint8_t *buf, size_t len, avp_dir dir, avp_error *err)
{
    if (len == 0)
        return avp_error_set(err, AVP_ERR_BAD_FRAME, "binary frame: empty, no type byte");
    int t = buf[0];
    int to_server = t == AVP_FRAME_AUDIO;
    int to_client = t == AVP_FRAME_EVENTS || t == AVP_FRAME_RELAY || t == AVP_FRAME_TELEMETRY;
    if ((to_server && (dir & AVP_TO_SERVER)) || (to_client && (dir & AVP_TO_CLIENT)))
        return t;
    return avp_error_set(err, AVP_ERR_UNKNOWN_TYPE, "binary frame: type 0x%02x is unknown to the %s",
                         t, dir == AVP_TO_SERVER ? "server" : dir == AVP_TO_CLIENT ? "client" : "protocol");
}

int avp_opus_samples(const uint8_t *packet, size_t len)
{
    if (len < 1)
        return -1;
    int config = packet[0] >> 3;
    int frame; /* 48 kHz samples per frame */
    if (config < 12)
        frame = (int[]){480, 960, 1920, 2880}[config & 3];    /* SILK: 10/20/40/60 ms */
    else if (config < 16)
        frame = (config & 1) ? 960 : 480;                    /* hybrid: 10/20 ms */
    else
        frame = 120 << (config & 3);                         /* CELT: 2.5/5/10/20 ms */
    int count;
    switch (packet[0] & 3) {
    case 0: count = 1; break;
    case 1:
    case 2: count = 2; break;
    default:
        if (len < 2)
            return -1;
        count = packet[1] & 0x3f;
    }
    int samples = count * frame;
    return count >= 1 && samples <= 5760 ? samples : -1;
}

/* The rules audio and relay frames share: duration and packet agree. */
static int check_packet(const char *what, uint8_t flags, uint16_t duration, const uint8_t *opus,
                        size_t opus_len, avp_error *err)
{
    if (opus_len > AVP_OPUS_MAX)
        return avp_error_set(err, AVP_ERR_BAD_FRAME,
                             "%s frame: opus packet of %zu bytes, more than %d", what, opus_len,
                             AVP_OPUS_MAX);
    if (opus_len == 0) {
        if (!(flags & AVP_AUDIO_END_OF_TALK) || duration != 0)
            return avp_error_set(err, AVP_ERR_BAD_FRAME,
                                 "%s frame: empty opus packet without end-of-talk and duration 0",
                                 what);
        return 0;
    }
    if (duration < AVP_DURATION_MIN || duration > AVP_DURATION_MAX ||
        duration % AVP_DURATION_STEP)
        return avp_error_set(err, AVP_ERR_BAD_FRAME,
                             "%s frame: duration %u is not a multiple of %d from %d to %d "
                             "samples (10 to 60 ms at 48 kHz)", what, duration,
                             AVP_DURATION_STEP, AVP_DURATION_MIN, AVP_DURATION_MAX);
    if (opus[0] & 0x04)
        return avp_error_set(err, AVP_ERR_BAD_FRAME,
                             "%s frame: opus packet is stereo (TOC byte 0x%02x), mono expected",
                             what, opus[0]);
    int samples = avp_opus_samples(opus, opus_len);
    if (samples != duration)
        return avp_error_set(err, AVP_ERR_BAD_FRAME,
                             "%s frame: duration %u disagrees with the opus TOC (%d samples)",
                             what, duration, samples);
    return 0;
}

/* Length and type byte common to every decoder. */
static int check_head(const char *what, int type, const uint8_t *buf, size_t len, size_t header,
                      avp_error *err)
{
    if (len < header)
        return avp_error_set(err, AVP_ERR_BAD_FRAME,
                             "%s frame: %zu bytes, shorter than its %zu-byte header", what, len,
                             header);
    if (buf[0] != type)
        return avp_error_set(err, AVP_ERR_BAD_FRAME,
                             "%s frame: type byte 0x%02x, expected 0x%02x", what, buf[0], type);
    return 0;
}

static int check_time(const char *what, const char *field, uint64_t t, avp_error *err)
{
    if (t > AVP_TIME_MAX)
        return avp_error_set(err, AVP_ERR_BAD_FRAME,
                             "%s frame: %s %llu us is beyond 2^53 - 1", what, field,
                             (unsigned long long)t);
    return 0;
}

static size_t check_cap(const char *what, size_t need, size_t cap, avp_error *err)
{
    if (need > cap) {
        avp_error_set(err, AVP_ERR_INTERNAL, "%s frame: needs %zu bytes, buffer has %zu", what,
                      need, cap);
        return 0;
    }
    return need;
}

/* ==== Audio (client → server) ==== */

size_t avp_audio_size(size_t opus_len) { return AVP_AUDIO_HEADER + opus_len; }

size_t avp_audio_encode(const avp_audio *a, uint8_t *buf, size_t cap, avp_error *err)
{
    if (check_packet("audio", a->flags, a->duration, a->opus, a->opus_len, err))
        return 0;
    size_t n = check_cap("audio", avp_audio_size(a->opus_len), cap, err);
    if (!n)
        return 0;
    buf[0] = AVP_FRAME_AUDIO;
    buf[1] = a->flags;
    put16(buf + 2, a->duration);
    put32(buf + 4, a->seq);
    if (a->opus_len)
        memcpy(buf + AVP_AUDIO_HEADER, a->opus, a->opus_len);
    return n;
}

int avp_audio_decode(const uint8_t *buf, size_t len, avp_audio *out, avp_error *err)
{
    if (check_head("audio", AVP_FRAME_AUDIO, buf, len, AVP_AUDIO_HEADER, err))
        return -1;
    avp_audio a = {
        .flags = buf[1],
        .duration = get16(buf + 2),
        .seq = get32(buf + 4),
        .opus = buf + AVP_AUDIO_HEADER,
        .opus_len = len - AVP_AUDIO_HEADER,
    };
    if (check_packet("audio", a.flags, a.duration, a.opus, a.opus_len, err))
        return -1;
    *out = a;
    return 0;
}

/* ==== Gesture events (server → client) ==== */

size_t avp_events_size(size_t count) { return AVP_EVENTS_HEADER + count * AVP_EVENT_SIZE; }

static int check_count(size_t count, avp_error *err)
{
    if (count < 1 || count > AVP_EVENTS_MAX)
        return avp_error_set(err, AVP_ERR_BAD_FRAME,
                             "events frame: count %zu is not from 1 to %d", count, AVP_EVENTS_MAX);
    return 0;
}

size_t avp_events_encode(const avp_event *ev, size_t count, uint8_t *buf, size_t cap,
                         avp_error *err)
{
    if (check_count(count, err))
        return 0;
    for (size_t i = 0; i < count; i++)
        if (check_time("events", "start_time", ev[i].start_time, err))
            return 0;
    size_t n = check_cap("events", avp_events_size(count), cap, err);
    if (!n)
        return 0;
    buf[0] = AVP_FRAME_EVENTS;
    buf[1] = 0;
    put16(buf + 2, (uint16_t)count);
    for (size_t i = 0; i < count; i++) {
        uint8_t *p = buf + AVP_EVENTS_HEADER + i * AVP_EVENT_SIZE;
        put32(p, ev[i].avatar);
        put32(p + 4, ev[i].segment);
        put32(p + 8, ev[i].frame);
        put32(p + 12, ev[i].audio_seq);
        put64(p + 16, ev[i].start_time);
        put16(p + 24, ev[i].flags);
        put16(p + 26, 0);
    }
    return n;
}

/* The event count of a well-formed events frame, else 0. */
static size_t events_count(const uint8_t *buf, size_t len)
{
    if (len < AVP_EVENTS_HEADER || buf[0] != AVP_FRAME_EVENTS)
        return 0;
    size_t n = (size_t)buf[2] | (size_t)buf[3] << 8;
    return avp_events_size(n) == len ? n : 0;
}

size_t avp_events_append(uint8_t *frame, size_t len, size_t cap, const uint8_t *more,
                         size_t more_len)
{
    size_t a = events_count(frame, len), b = events_count(more, more_len);
    if (!a || !b || a + b > AVP_EVENTS_MAX || avp_events_size(a + b) > cap)
        return 0;
    memcpy(frame + len, more + AVP_EVENTS_HEADER, b * AVP_EVENT_SIZE);
    put16(frame + 2, (uint16_t)(a + b));
    return avp_events_size(a + b);
}

int avp_events_decode(const uint8_t *buf, size_t len, avp_event *out, size_t cap,
                      size_t *count, avp_error *err)
{
    if (check_head("events", AVP_FRAME_EVENTS, buf, len, AVP_EVENTS_HEADER, err))
        return -1;
    size_t n = get16(buf + 2);
    if (check_count(n, err))
        return -1;
    if (len != avp_events_size(n))
        return avp_error_set(err, AVP_ERR_BAD_FRAME,
                             "events frame: %zu bytes, but count %zu needs %zu", len, n,
                             avp_events_size(n));
    if (n > cap)
        return avp_error_set(err, AVP_ERR_INTERNAL,
                             "events frame: count %zu, room for %zu", n, cap);
    for (size_t i = 0; i < n; i++) {
        const uint8_t *p = buf + AVP_EVENTS_HEADER + i * AVP_EVENT_SIZE;
        avp_event e = {
            .avatar = get32(p),
            .segment = get32(p + 4),
            .frame = get32(p + 8),
            .audio_seq = get32(p + 12),
            .start_time = get64(p + 16),
            .flags = get16(p + 24),
        };
        if (check_time("events", "start_time", e.start_time, err))
            return -1;
        out[i] = e;
    }
    *count = n;
    return 0;
}

/* ==== Relayed audio (server → client) ==== */

size_t avp_relay_size(size_t opus_len) { return AVP_RELAY_HEADER + opus_len; }

size_t avp_relay_encode(const avp_relay *r, uint8_t *buf, size_t cap, avp_error *err)
{
    if (check_packet("relay", r->flags, r->duration, r->opus, r->opus_len, err) ||
        check_time("relay", "time", r->time, err))
        return 0;
    size_t n = check_cap("relay", avp_relay_size(r->opus_len), cap, err);
    if (!n)
        return 0;
    buf[0] = AVP_FRAME_RELAY;
    buf[1] = r->flags;
    put16(buf + 2, r->duration);
    put32(buf + 4, r->avatar);
    put64(buf + 8, r->time);
    put32(buf + 16, r->seq);
    if (r->opus_len)
        memcpy(buf + AVP_RELAY_HEADER, r->opus, r->opus_len);
    return n;
}

int avp_relay_decode(const uint8_t *buf, size_t len, avp_relay *out, avp_error *err)
{
    if (check_head("relay", AVP_FRAME_RELAY, buf, len, AVP_RELAY_HEADER, err))
        return -1;
    avp_relay r = {
        .flags = buf[1],
        .duration = get16(buf + 2),
        .avatar = get32(buf + 4),
        .time = get64(buf + 8),
        .seq = get32(buf + 16),
        .opus = buf + AVP_RELAY_HEADER,
        .opus_len = len - AVP_RELAY_HEADER,
    };
    if (check_time("relay", "time", r.time, err) ||
        check_packet("relay", r.flags, r.duration, r.opus, r.opus_len, err))
        return -1;
    *out = r;
    return 0;
}

/* ==== Telemetry (server → client) ==== */

size_t avp_telemetry_size(size_t nstates) { return AVP_TELEMETRY_HEADER + 4 * nstates; }

static int check_telemetry(const avp_telemetry *t, avp_error *err)
{
    if (t->nstates > AVP_STATES_MAX)
        return avp_error_set(err, AVP_ERR_BAD_FRAME,
                             "telemetry frame: nstates %u, more than %d", t->nstates,
                             AVP_STATES_MAX);
    if (check_time("telemetry", "time", t->time, err))
        return -1;
    if (!isfinite(t->pitch) || t->pitch < 0)
        return avp_error_set(err, AVP_ERR_BAD_FRAME,
                             "telemetry frame: pitch %g is not a finite number >= 0", t->pitch);
    if (!isfinite(t->intensity))
        return avp_error_set(err, AVP_ERR_BAD_FRAME, "telemetry frame: intensity is not finite");
    for (int i = 0; i < t->nstates; i++)
        if (!(t->belief[i] >= 0 && t->belief[i] <= 1))
            return avp_error_set(err, AVP_ERR_BAD_FRAME,
                                 "telemetry frame: belief[%d] = %g is not in [0, 1]", i,
                                 t->belief[i]);
    return 0;
}

size_t avp_telemetry_encode(const avp_telemetry *t, uint8_t *buf, size_t cap, avp_error *err)
{
    if (check_telemetry(t, err))
        return 0;
    size_t n = check_cap("telemetry", avp_telemetry_size(t->nstates), cap, err);
    if (!n)
        return 0;
    buf[0] = AVP_FRAME_TELEMETRY;
    buf[1] = t->flags;
    put16(buf + 2, t->nstates);
    put32(buf + 4, t->avatar);
    put64(buf + 8, t->time);
    putf32(buf + 16, t->pitch);
    putf32(buf + 20, t->intensity);
    for (int i = 0; i < t->nstates; i++)
        putf32(buf + AVP_TELEMETRY_HEADER + 4 * i, t->belief[i]);
    return n;
}

int avp_telemetry_decode(const uint8_t *buf, size_t len, avp_telemetry *out, avp_error *err)
{
    if (check_head("telemetry", AVP_FRAME_TELEMETRY, buf, len, AVP_TELEMETRY_HEADER, err))
        return -1;
    size_t k = get16(buf + 2);
    if (k > AVP_STATES_MAX)
        return avp_error_set(err, AVP_ERR_BAD_FRAME,
                             "telemetry frame: nstates %zu, more than %d", k, AVP_STATES_MAX);
    if (len != avp_telemetry_size(k))
        return avp_error_set(err, AVP_ERR_BAD_FRAME,
                             "telemetry frame: %zu bytes, but nstates %zu needs %zu", len, k,
                             avp_telemetry_size(k));
    out->flags = buf[1];
    out->nstates = (uint16_t)k;
    out->avatar = get32(buf + 4);
    out->time = get64(buf + 8);
    out->pitch = getf32(buf + 16);
    out->intensity = getf32(buf + 20);
    for (size_t i = 0; i < k; i++)
        out->belief[i] = getf32(buf + AVP_TELEMETRY_HEADER + 4 * i);
    return check_telemetry(out, err);
}
