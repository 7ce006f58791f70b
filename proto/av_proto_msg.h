/* av_proto_msg: the JSON control messages of avatar.v1 (text frames).
 *
 * Every text frame is one JSON object whose "type" names the message
 * (PROTOCOL.md, "Messages"). avp_msg_parse checks a received text the way
 * the protocol says: required fields present, every field of its type and
 * range, unknown fields ignored, an optional field given as null taken as
 * absent; a failure carries AVP_ERR_BAD_MESSAGE (or AVP_ERR_UNKNOWN_TYPE) and
 * a message naming the message type and the field's path, e.g.
 * "welcome: field 'room.avatars[1].name' is missing".
 *
 * avp_msg_json and avp_msg_dump build the canonical JSON of a message from
 * the struct (fields in a fixed order, optional fields only when set) and
 * check it with the same validator, so what one side builds the other
 * accepts. Times are integer microseconds on the server clock, below 2^53.
 */
#ifndef AV_PROTO_MSG_H
#define AV_PROTO_MSG_H

#include "av_proto.h"

#include <jansson.h>

#define AVP_CLIENT_MAX 128       /* bytes of hello's client string */
#define AVP_TEXT_MAX 1024        /* URLs, hashes, error messages */
#define AVP_STYLES_MAX 32        /* weights in one style message */
#define AVP_LIST_MAX 1024        /* names in a welcome list */
#define AVP_ROOM_AVATARS_MAX 65535
#define AVP_DELAY_MAX 10000000   /* µs: look-ahead and playout delay, 10 s */
#define AVP_MESSAGE_MIN 4096     /* the least max_message_bytes: a hello, an audio frame fit */
#define AVP_REQUEST_ID_MAX 64    /* bytes of a request's id (a label), echoed by its error */
#define AVP_NUMBER_TEXT_MAX 64   /* bytes of a number's text echoed verbatim (ping → pong) */

typedef enum avp_msg_type {
    /* client → server */
    AVP_MSG_HELLO = 1,
    AVP_MSG_STYLE,
    AVP_MSG_GESTURE,
    AVP_MSG_PING,
    /* server → client */
    AVP_MSG_WELCOME,
    AVP_MSG_JOINED,
    AVP_MSG_LEFT,
    AVP_MSG_SPEAKING,
    AVP_MSG_KEYWORD,
    AVP_MSG_PONG,
    AVP_MSG_ERROR,
    /* gateways (PROTOCOL.md, "Gateways and RTP") */
    AVP_MSG_DECLARE,         /* client → server */
    AVP_MSG_UNDECLARE,       /* client → server */
    AVP_MSG_DECLARED,        /* server → client */
} avp_msg_type;

/* "hello" for AVP_MSG_HELLO; NULL for anything else. */
const char *avp_msg_type_name(avp_msg_type type);

typedef struct avp_hello {
    const char *room;        /* identifier */
    avp_role role;
    const char *avatar;      /* label; required unless role is listener */
    const char *token;       /* NULL when the server runs without auth */
    const char *client;      /* NULL, or "name/version" */
    int telemetry;           /* 1: send me telemetry frames */
    int batch;               /* 1: my text frames may hold an array of messages */
} avp_hello;

typedef struct avp_weight {
    const char *name;        /* identifier: a tone */
    double weight;           /* [0, 1] */
} avp_weight;

typedef struct avp_style {
    size_t count;            /* 0: neutral */
    const avp_weight *weights;
    const char *id;          /* NULL, or the request's id: an error answering it echoes it */
    int has_ssrc;            /* a gateway's request for its stream ssrc's avatar */
    uint32_t ssrc;
} avp_style;

typedef struct avp_gesture {
    const char *name;        /* identifier: a gesture of the library */
    const char *id;          /* NULL, or the request's id (as style's) */
    int has_ssrc;            /* as style's */
    uint32_t ssrc;
} avp_gesture;

#define AVP_SOURCE_MAX 64    /* bytes of a declared stream's "host:port" */

/* A gateway's RTP stream: its packets, from source with this SSRC and
 * payload type, are the voice of `avatar` in `room`. */
typedef struct avp_declare {
    uint32_t ssrc;
    const char *room;        /* identifier; NULL: the gateway's own room */
    const char *avatar;      /* label */
    uint32_t payload_type;   /* 0..127 */
    const char *source;      /* "IPv4:port" or "[IPv6]:port", port 1..65535 */
    const char *id;          /* NULL, or the request's id */
} avp_declare;

typedef struct avp_undeclare {
    uint32_t ssrc;
    const char *id;
} avp_undeclare;

typedef struct avp_declared {
    uint32_t ssrc;
    uint32_t avatar_id;
    const char *avatar;
    const char *room;
    const char *id;          /* the declare's id, when it had one */
} avp_declared;

typedef struct avp_ping {
    double client_time;      /* any unit; echoed in pong */
    /* set by avp_msg_parse: client_time's JSON text as received (e.g. a
     * 19-digit integer no double holds), for the pong to echo unchanged */
    const char *client_time_text;
} avp_ping;

/* An avatar in a room; its current segment when has_state. */
typedef struct avp_avatar {
    uint32_t id;
    const char *name;
    int speaking;
    int has_state;
    uint32_t segment, frame;
    uint64_t start_time;
} avp_avatar;

typedef struct avp_library_info {
    const char *name;
    const char *url;         /* the library directory; manifest at url + "manifest.json" */
    const char *hash;        /* opaque; changes when any library file does */
    double fps;
    uint32_t segments;       /* valid segment ids are 0 .. segments - 1 */
} avp_library_info;

typedef struct avp_welcome {
    const char *session;
    uint64_t server_time;
    uint32_t lookahead_us;
    uint32_t playout_delay_us;
    uint32_t max_message_bytes;
    avp_role role;
    int has_avatar_id;       /* set for speaker and both */
    uint32_t avatar_id;
    int relay;               /* voice relay on in this room */
    const char *room;
    size_t navatars;
    const avp_avatar *avatars;
    avp_library_info library;
    size_t nstyles, ngestures, nkeywords;
    const char *const *styles;    /* identifiers */
    const char *const *gestures;  /* identifiers */
    const char *const *keywords;  /* labels */
} avp_welcome;

typedef struct avp_joined {
    avp_avatar avatar;
} avp_joined;

typedef struct avp_left {
    uint32_t avatar;
} avp_left;

typedef struct avp_speaking {
    uint32_t avatar;
    int speaking;
    uint64_t time;
} avp_speaking;

typedef struct avp_keyword {
    uint32_t avatar;
    const char *word;        /* label */
    uint64_t time, end_time; /* the word's start and end */
} avp_keyword;

typedef struct avp_pong {
    double client_time;
    uint64_t server_time;
    /* builders: when set, client_time is written as this text (the ping's,
     * a JSON number), not from the double; the parser leaves it NULL */
    const char *client_time_text;
} avp_pong;

typedef struct avp_errmsg {
    int code;                /* avp_code, or a later version's number */
    const char *name;
    const char *message;
    int fatal;
    const char *id;          /* NULL, or the id of the request this answers (style, gesture) */
    int has_seq;             /* it answers the audio frame of sequence number seq */
    uint32_t seq;
} avp_errmsg;

/* What an error message says about the request it answers. */
typedef struct avp_error_reply {
    int fatal;               /* 1: fatal whatever the code (a bad hello ends the session) */
    const char *id;          /* the request's id, or NULL */
    int has_seq;             /* an audio frame's sequence number */
    uint32_t seq;
} avp_error_reply;

typedef struct avp_msg {
    avp_msg_type type;
    union {
        avp_hello hello;
        avp_style style;
        avp_gesture gesture;
        avp_ping ping;
        avp_welcome welcome;
        avp_joined joined;
        avp_left left;
        avp_speaking speaking;
        avp_keyword keyword;
        avp_pong pong;
        avp_errmsg error;
        avp_declare declare;
        avp_undeclare undeclare;
        avp_declared declared;
    };
    /* set by the parser: the strings and arrays above point into these */
    json_t *json_;
    void *mem_[4];
} avp_msg;

/* Splits a declare's source "host:port" ("[v6]:port" for IPv6): host
 * (brackets removed) into host_out (cap bytes), the port into *port.
 * 0, or -1 when it is not of that form. */
int avp_source_split(const char *source, char *host_out, size_t cap, unsigned *port);

/* Parses a text frame meant for `dir` (a server passes AVP_TO_SERVER: a
 * server message from a client is AVP_ERR_UNKNOWN_TYPE). On success call
 * avp_msg_free. On failure *out needs no freeing. */
int avp_msg_parse(const char *text, size_t len, avp_dir dir, avp_msg *out, avp_error *err);
/* A text frame as a client that said `batch` in its hello receives it: one
 * message or a JSON array of 1..AVP_BATCH_MAX of them, checked each as
 * avp_msg_parse does (an error names the element). On success *out holds
 * *n messages in order, freed with avp_msgs_free. */
#define AVP_BATCH_MAX 1024
int avp_msgs_parse(const char *text, size_t len, avp_dir dir, avp_msg **out, size_t *n,
                   avp_error *err);
void avp_msgs_free(avp_msg *m, size_t n);
/* Appends the message text `msg` (n bytes, one JSON object as the builders
 * write it) to the text frame at `frame` (len bytes, room for cap) holding
 * *count messages: "X" becomes "[X,Y]", "[X,Y]" becomes "[X,Y,Z]". Returns
 * the new length and counts the message, or 0 (frame unchanged) when it
 * would not fit in cap or exceed AVP_BATCH_MAX. Lets a server join the text
 * still waiting for a client that said hello.batch. */
size_t avp_batch_append(char *frame, size_t len, size_t cap, unsigned *count, const char *msg,
                        size_t n);
/* The same on a parsed JSON value (borrowed; *out keeps its own reference). */
int avp_msg_from_json(json_t *root, avp_dir dir, avp_msg *out, avp_error *err);
/* Frees what a parse allocated; never call it on a message you filled in. */
void avp_msg_free(avp_msg *m);

/* The canonical JSON of a message (new reference), or NULL with err. */
json_t *avp_msg_json(const avp_msg *m, avp_error *err);
/* The same as compact text (free() it). */
char *avp_msg_dump(const avp_msg *m, avp_error *err);
/* The error message for an avp_error, fatal as avp_code_fatal says. */
char *avp_msg_dump_error(const avp_error *e);
/* The same, answering a request (reply may be NULL: as avp_msg_dump_error). */
char *avp_msg_dump_error_reply(const avp_error *e, const avp_error_reply *reply);
/* The text of the top-level member `key` of the JSON object in text, when
 * its value is a number: copied NUL-terminated into out (cap bytes).
 * Returns 0, or -1 (not found, not a number, too long). With duplicate keys
 * the last one counts, as for the parser. */
int avp_json_number_text(const char *text, size_t len, const char *key, char *out, size_t cap);

#endif
