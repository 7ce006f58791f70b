/* fuzz_rtp: the RTP + Opus parser (server/rtp_packet.h) on arbitrary
 * datagrams, and what it accepts through a stream's reorder window
 * (server/rtp_jitter.h), as the UDP listener does. The input is a run of
 * datagrams, each prefixed by a length byte, so the window sees reordering,
 * duplicates, wraps and holes; arrival times step 7 ms, with an expiry check
 * after each. Every released payload is read whole (ASan checks it stays in
 * its buffer). */
#include "fuzz_input.h"
#include "rtp_jitter.h"
#include "rtp_packet.h"

static unsigned long long sum;

static void consume(void *ud, const avd_jitter_out *o)
{
    (void)ud;
    for (size_t i = 0; i < o->payload_len; i++)
        sum += o->payload[i];
    sum += (unsigned)o->samples + o->seq;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t len)
{
    avd_jitter j;
    avd_jitter_init(&j);
    uint64_t now = 0;
    size_t at = 0;
    while (at < len) {
        size_t n = data[at++];
        if (n > len - at)
            n = len - at;
        avd_rtp_packet p;
        char why[160];
        if (avd_rtp_parse(data + at, n, &p, why, sizeof why) == 0)
            avd_jitter_push(&j, &p, now, consume, NULL);
        now += 7000;
        avd_jitter_expire(&j, now, 60000, consume, NULL);
        at += n;
    }
    avd_jitter_free(&j);
    return 0;
}
