/* av_proto: the avatar.v1 wire protocol — its error codes and binary frames.
 *
 * proto/PROTOCOL.md is the specification; this header is its C form, shared
 * by the daemon, the load tool and the tests (the JS twin is
 * proto/avatar-proto.js). Everything here is a pure function on buffers and
 * plain structs: no sockets, no allocation. Decoders check every length and
 * range before they read, and fail with a protocol error code (the very code
 * the daemon sends back in its `error` message) and a sentence naming the
 * frame and the field. Encoders check the same rules, so a peer never sends
 * what the other side would reject.
 *
 * The JSON control messages are in av_proto_msg.h, the auth tokens in
 * av_token.h.
 */
#ifndef AV_PROTO_H
#define AV_PROTO_H

#include <stddef.h>
#include <stdint.h>

#define AVP_SUBPROTOCOL "avatar.v1"
#define AVP_VERSION 1

/* ==== Error codes (PROTOCOL.md, "Errors") ==== */

/* Numbers are part of the protocol: never renumber, only append. A server
 * closing a session for code C uses the WebSocket close code 4000 + C. */
typedef enum avp_code {
    AVP_OK = 0,
    AVP_ERR_BAD_MESSAGE = 1,         /* text frame: not JSON, or a field wrong */
    AVP_ERR_UNKNOWN_TYPE = 2,        /* JSON type or binary frame type unknown here */
    AVP_ERR_BAD_FRAME = 3,           /* binary frame malformed */
    AVP_ERR_MESSAGE_TOO_LARGE = 4,
    AVP_ERR_BINARY_BEFORE_HELLO = 5,
    AVP_ERR_HELLO_EXPECTED = 6,
    AVP_ERR_DUPLICATE_HELLO = 7,
    AVP_ERR_HELLO_TIMEOUT = 8,
    AVP_ERR_BAD_TOKEN = 9,
    AVP_ERR_TOKEN_EXPIRED = 10,
    AVP_ERR_WRONG_ROOM = 11,
    AVP_ERR_WRONG_AVATAR = 12,
    AVP_ERR_WRONG_ROLE = 13,
    AVP_ERR_NO_SUCH_ROOM = 14,
    AVP_ERR_AVATAR_TAKEN = 15,
    AVP_ERR_ROOM_FULL = 16,
    AVP_ERR_SERVER_FULL = 17,
    AVP_ERR_NOT_SPEAKER = 18,
    AVP_ERR_BAD_AUDIO = 19,
    AVP_ERR_RATE_LIMITED = 20,
    AVP_ERR_UNKNOWN_STYLE = 21,
    AVP_ERR_UNKNOWN_GESTURE = 22,
    AVP_ERR_SLOW_CONSUMER = 23,
    AVP_ERR_SHUTTING_DOWN = 24,
    AVP_ERR_INTERNAL = 25,
    AVP_ERR_BAD_STREAM = 26,         /* a gateway's declare the server cannot take */
    AVP_NCODES
} avp_code;

#define AVP_CLOSE_BASE 4000

typedef struct avp_error {
    avp_code code;
    char msg[256];
} avp_error;

/* Sets err (when not NULL) and returns -1. */
int avp_error_set(avp_error *err, avp_code code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* "bad_frame" for AVP_ERR_BAD_FRAME; NULL for a number v1 does not define. */
const char *avp_code_name(int code);
/* The code of a name, or -1. */
int avp_code_from_name(const char *name);
/* 1 if the server ends the session after sending this error (PROTOCOL.md). */
int avp_code_fatal(int code);
/* What a one-line description says about the code, for help texts and docs. */
const char *avp_code_meaning(int code);

/* ==== Roles and names ==== */

/* A bit set: listener = receives the room, speaker = sends audio for an avatar;
 * gateway = a trusted backend that listens and declares RTP streams, each an
 * avatar speaking (PROTOCOL.md, "Gateways and RTP"; issue 20). */
typedef enum avp_role {
    AVP_ROLE_LISTENER = 1,
    AVP_ROLE_SPEAKER = 2,
    AVP_ROLE_BOTH = 3,
    AVP_ROLE_GATEWAY_BIT = 4,
    AVP_ROLE_GATEWAY = 5,          /* AVP_ROLE_GATEWAY_BIT | AVP_ROLE_LISTENER */
} avp_role;

const char *avp_role_name(avp_role role);        /* NULL if not a role */
int avp_role_parse(const char *s, avp_role *out); /* 0, or -1 */
/* Whether a token granting `granted` allows joining as `wanted`. */
static inline int avp_role_allows(avp_role granted, avp_role wanted)
{
    return ((unsigned)wanted & ~(unsigned)granted) == 0;
}

#define AVP_NAME_MAX 64     /* bytes: rooms, avatars, gestures, styles, words */
#define AVP_TOKEN_MAX 1024  /* bytes of a token (av_token.h) */

/* Identifier: 1..AVP_NAME_MAX bytes of [A-Za-z0-9_.-] (rooms, gestures, styles). */
int avp_ident_ok(const char *s);
/* Label: 1..max bytes of well-formed UTF-8 without control characters
 * (avatar names, keywords, client names). */
int avp_label_ok(const char *s, size_t max);

/* ==== Binary frames (PROTOCOL.md, "Binary frames") ==== */

/* Byte 0 of every binary frame. Client → server below 0x80, server → client above. */
enum {
    AVP_FRAME_AUDIO = 0x01,
    AVP_FRAME_EVENTS = 0x81,
    AVP_FRAME_RELAY = 0x82,
    AVP_FRAME_TELEMETRY = 0x83,
};

/* Who is reading: a server accepts only client frames and messages, and so on. */
typedef enum avp_dir {
    AVP_TO_SERVER = 1,
    AVP_TO_CLIENT = 2,
    AVP_ANY_DIR = 3,
} avp_dir;

#define AVP_AUDIO_END_OF_TALK 0x01   /* audio and relay flags */

#define AVP_EVENT_SPEAKING 0x0001     /* the avatar was talking when this was decided */
#define AVP_EVENT_INTERRUPT 0x0002    /* cuts the previous segment short */
#define AVP_EVENT_KEYWORD 0x0004      /* chosen for a spoken keyword */
#define AVP_EVENT_REQUESTED 0x0008    /* chosen for a requested gesture */
#define AVP_EVENT_HAS_AUDIO_SEQ 0x0010 /* audio_seq is meaningful */

#define AVP_TELEMETRY_VOICED 0x01
#define AVP_TELEMETRY_SPEAKING 0x02

#define AVP_AUDIO_HEADER 8
#define AVP_RELAY_HEADER 20
#define AVP_EVENTS_HEADER 4
#define AVP_EVENT_SIZE 28
#define AVP_TELEMETRY_HEADER 24

#define AVP_OPUS_MAX 4000            /* bytes in one packet */
#define AVP_DURATION_MIN 480         /* 10 ms, in 48 kHz samples */
#define AVP_DURATION_MAX 2880        /* 60 ms */
#define AVP_DURATION_STEP 120        /* 2.5 ms: every Opus duration is a multiple */
#define AVP_EVENTS_MAX 1024          /* events in one frame */
#define AVP_STATES_MAX 255           /* belief entries in one telemetry frame */
#define AVP_TIME_MAX ((UINT64_C(1) << 53) - 1) /* µs; exact in a JS Number */

/* Client → server: one Opus packet of the session's avatar. opus points into
 * the decoded buffer (no copy). An empty packet is allowed only as a bare
 * end-of-talk marker, with duration 0. */
typedef struct avp_audio {
    uint8_t flags;
    uint16_t duration;      /* 48 kHz samples, as the packet's TOC says */
    uint32_t seq;           /* +1 per packet over the session, wraps mod 2^32 */
    const uint8_t *opus;
    size_t opus_len;
} avp_audio;

/* Server → client: avatar plays `segment` from its frame `frame` (0 = the
 * segment's first frame) at server time start_time. */
typedef struct avp_event {
    uint32_t avatar;
    uint32_t segment;
    uint32_t frame;
    uint32_t audio_seq;     /* last audio packet the decision saw (HAS_AUDIO_SEQ) */
    uint64_t start_time;    /* µs, server clock */
    uint16_t flags;
} avp_event;

/* Server → client: a speaker's packet, stamped on the events' clock; play
 * it at time + the welcome's playout_delay_us. */
typedef struct avp_relay {
    uint8_t flags;
    uint16_t duration;
    uint32_t avatar;
    uint64_t time;          /* µs, server clock, of the packet's first sample */
    uint32_t seq;           /* the speaker's sequence number */
    const uint8_t *opus;
    size_t opus_len;
} avp_relay;

/* Server → client (if asked for in hello): what the controller hears. */
typedef struct avp_telemetry {
    uint8_t flags;
    uint16_t nstates;
    uint32_t avatar;
    uint64_t time;          /* µs, server clock, of the inference step */
    float pitch;            /* Hz, 0 when unvoiced */
    float intensity;        /* dB */
    float belief[AVP_STATES_MAX]; /* each in [0, 1] */
} avp_telemetry;

/* The frame's type byte if `dir` may receive it; else -1 with
 * AVP_ERR_BAD_FRAME (empty) or AVP_ERR_UNKNOWN_TYPE. */
int avp_frame_type(const uint8_t *buf, size_t len, avp_dir dir, avp_error *err);

/* 48 kHz samples in an Opus packet, from its TOC byte (RFC 6716 §3.1), or -1
 * if the packet is too short to say or longer than 120 ms. */
int avp_opus_samples(const uint8_t *packet, size_t len);

/* Encoders return the bytes written, or 0 with err set (a field out of range,
 * or cap too small). avp_*_size gives the exact size to reserve. */
size_t avp_audio_size(size_t opus_len);
size_t avp_audio_encode(const avp_audio *a, uint8_t *buf, size_t cap, avp_error *err);
int avp_audio_decode(const uint8_t *buf, size_t len, avp_audio *out, avp_error *err);

size_t avp_events_size(size_t count);
size_t avp_events_encode(const avp_event *ev, size_t count, uint8_t *buf, size_t cap,
                         avp_error *err);
/* Appends the events of the encoded frame `more` to the encoded frame at
 * `frame` (len bytes, room for cap): one frame says what both said. Returns
 * the new length, or 0 (frame unchanged) when either is not an events frame
 * or the sum would exceed cap or AVP_EVENTS_MAX. Lets a server merge events
 * still waiting for a slow socket instead of queueing one frame per batch. */
size_t avp_events_append(uint8_t *frame, size_t len, size_t cap, const uint8_t *more,
                         size_t more_len);
/* Decodes up to cap events; a frame holding more fails. *count gets the number. */
int avp_events_decode(const uint8_t *buf, size_t len, avp_event *out, size_t cap,
                      size_t *count, avp_error *err);

size_t avp_relay_size(size_t opus_len);
size_t avp_relay_encode(const avp_relay *r, uint8_t *buf, size_t cap, avp_error *err);
int avp_relay_decode(const uint8_t *buf, size_t len, avp_relay *out, avp_error *err);

size_t avp_telemetry_size(size_t nstates);
size_t avp_telemetry_encode(const avp_telemetry *t, uint8_t *buf, size_t cap, avp_error *err);
/* On failure *out may be partly written (it is large; decoded in place). */
int avp_telemetry_decode(const uint8_t *buf, size_t len, avp_telemetry *out, avp_error *err);

#endif
