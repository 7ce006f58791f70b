/* test_send_queue: one client's send queue (server/send_queue.c) without a
 * daemon or a socket: events frames merge at the tail, a batch client's
 * text joins as a JSON array, past the byte limit queued events coalesce
 * into one snapshot of the room (text stays, in order), and a queue still
 * over the limit after the grace second is cut (emptied, told CUT).
 */
#include "av_test.h"
#include "send_queue.h"

#include "av_proto.h"

#include <stdlib.h>
#include <string.h>

/* An encoded events frame of n events of `avatar`, segments first.. */
static uint8_t *events(int n, uint32_t avatar, uint32_t first, size_t *len)
{
    avp_event ev[64];
    for (int i = 0; i < n; i++)
        ev[i] = (avp_event){.avatar = avatar, .segment = first + (uint32_t)i, .frame = 0,
                            .start_time = 1000u * (first + (uint32_t)i)};
    *len = avp_events_size((size_t)n);
    uint8_t *buf = malloc(*len);
    avp_error e;
    CHECK(avp_events_encode(ev, (size_t)n, buf, *len, &e) == *len, "encode: %s", e.msg);
    return buf;
}

static int frames(const avd_send_queue *q)
{
    int n = 0;
    for (const avd_out *o = q->head; o; o = o->next)
        n++;
    return n;
}

/* How many events an events frame holds. */
static size_t count_events(avd_out *o)
{
    avp_event ev[AVP_EVENTS_MAX];
    size_t n = 0;
    avp_error e;
    CHECK(avp_events_decode(avd_sq_data(o), o->len, ev, AVP_EVENTS_MAX, &n, &e) == 0,
          "decode: %s", e.msg);
    return n;
}

static void test_merge(void)
{
    avd_send_queue q = {0};
    size_t len;
    uint8_t *a = events(2, 7, 10, &len);
    CHECK(avd_sq_append(&q, a, len, 1, 1) == 0, "append");
    uint8_t *b = events(3, 7, 20, &len);
    CHECK(avd_sq_append(&q, b, len, 1, 1) == 0, "append");
    CHECK(frames(&q) == 1, "two events frames at the tail are one (%d frames)", frames(&q));
    CHECK(count_events(q.head) == 5, "the merged frame holds both (%zu events)",
          count_events(q.head));
    CHECK(q.bytes == avp_events_size(5), "it counts what it holds: %zu bytes", q.bytes);
    /* text between: a later events frame does not jump over it */
    CHECK(avd_sq_append(&q, "{\"type\":\"x\"}", 12, 0, 0) == 0, "append text");
    CHECK(avd_sq_append(&q, a, avp_events_size(2), 1, 1) == 0, "append");
    CHECK(frames(&q) == 3, "events after text are a frame of their own (%d)", frames(&q));
    avd_sq_pop(&q);
    CHECK(frames(&q) == 2 && !q.head->binary, "pop takes the head: text is next");
    avd_sq_clear(&q);
    CHECK(!q.head && !q.tail && q.bytes == 0, "clear empties it");
    free(a);
    free(b);
}

static void test_batch_text(void)
{
    avd_send_queue q = {.batch_text = 1};
    const char *x = "{\"type\":\"joined\"}", *y = "{\"type\":\"left\"}";
    avd_sq_append(&q, x, strlen(x), 0, 0);
    avd_sq_append(&q, y, strlen(y), 0, 0);
    avd_sq_append(&q, x, strlen(x), 0, 0);
    CHECK(frames(&q) == 1, "a batch client's waiting text is one frame (%d)", frames(&q));
    char text[256];
    snprintf(text, sizeof text, "%.*s", (int)q.head->len, (const char *)avd_sq_data(q.head));
    CHECK(strcmp(text, "[{\"type\":\"joined\"},{\"type\":\"left\"},{\"type\":\"joined\"}]") == 0,
          "as one JSON array: %s", text);
    CHECK(q.head->nmsgs == 3, "holding 3 messages (%u)", q.head->nmsgs);
    avd_sq_clear(&q);
    avd_send_queue plain = {0};
    avd_sq_append(&plain, x, strlen(x), 0, 0);
    avd_sq_append(&plain, y, strlen(y), 0, 0);
    CHECK(frames(&plain) == 2, "without hello.batch every message is its frame");
    avd_sq_clear(&plain);
}

static int snapshots;

static uint8_t *snapshot(void *ud, size_t *len)
{
    (void)ud;
    snapshots++;
    return events(1, 9, 99, len);
}

static void test_coalesce(void)
{
    avd_send_queue q = {0};
    size_t len;
    uint8_t *ev = events(10, 7, 0, &len);
    const char *t = "{\"type\":\"speaking\"}";
    /* events, text, events: three frames */
    avd_sq_append(&q, ev, len, 1, 1);
    avd_sq_append(&q, t, strlen(t), 0, 0);
    avd_sq_append(&q, ev, len, 1, 1);
    size_t limit = q.bytes - 1;
    snapshots = 0;
    CHECK(avd_sq_check(&q, limit, 1000, snapshot, NULL) == AVD_SQ_OK,
          "over the limit, coalescing brings it back");
    CHECK(snapshots == 1, "one snapshot of the room (%d)", snapshots);
    CHECK(frames(&q) == 2 && !q.head->binary && q.head->next->binary && !q.head->next->is_events,
          "the text stays first, the events became one snapshot after it, never coalesced "
          "again");
    CHECK(count_events(q.head->next) == 1, "the snapshot is the room's latest state");
    CHECK(q.over_since_us == 0, "not over any more");
    /* within the limit: nothing happens */
    snapshots = 0;
    CHECK(avd_sq_check(&q, 1 << 20, 2000, snapshot, NULL) == AVD_SQ_OK && snapshots == 0,
          "within the limit: no snapshot");
    avd_sq_clear(&q);
    free(ev);
}

static void test_slow_consumer_cut(void)
{
    avd_send_queue q = {0};
    char text[1000];
    memset(text, 'a', sizeof text);
    for (int i = 0; i < 8; i++) /* text cannot coalesce: the queue stays over */
        avd_sq_append(&q, text, sizeof text, 0, 0);
    size_t limit = 4000;
    uint64_t t0 = 5000000;
    CHECK(avd_sq_check(&q, limit, t0, snapshot, NULL) == AVD_SQ_OVER, "over: the grace starts");
    CHECK(q.over_since_us == t0, "over since t0");
    CHECK(avd_sq_check(&q, limit, t0 + AVD_SQ_SLOW_GRACE_US, snapshot, NULL) == AVD_SQ_OVER,
          "still within the grace second");
    CHECK(frames(&q) == 8, "nothing dropped meanwhile");
    CHECK(avd_sq_check(&q, limit, t0 + AVD_SQ_SLOW_GRACE_US + 1, snapshot, NULL) == AVD_SQ_CUT,
          "over for longer than the grace: cut");
    CHECK(!q.head && q.bytes == 0 && q.over_since_us == 0, "a cut client's queue is emptied");
    /* back under the limit in time: the grace starts afresh */
    for (int i = 0; i < 8; i++)
        avd_sq_append(&q, text, sizeof text, 0, 0);
    avd_sq_check(&q, limit, t0, snapshot, NULL);
    while (q.bytes > limit)
        avd_sq_pop(&q);
    CHECK(avd_sq_check(&q, limit, t0 + 10, snapshot, NULL) == AVD_SQ_OK && !q.over_since_us,
          "drained below the limit: no longer over");
    uint64_t t1 = t0 + 2 * AVD_SQ_SLOW_GRACE_US; /* over again, long after t0 */
    while (q.bytes <= limit)
        avd_sq_append(&q, text, sizeof text, 0, 0);
    CHECK(avd_sq_check(&q, limit, t1, snapshot, NULL) == AVD_SQ_OVER && q.over_since_us == t1,
          "over again later: a new grace from then, never cut for the earlier time over");
    avd_sq_clear(&q);
}

int main(void)
{
    test_merge();
    test_batch_text();
    test_coalesce();
    test_slow_consumer_cut();
    return av_test_end();
}
