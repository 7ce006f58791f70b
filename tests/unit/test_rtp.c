/* test_rtp: RTP + Opus parsing (server/rtp_packet.h), the reorder window
 * and the RTP clock (server/rtp_jitter.h).
 *
 * The payloads are real Opus packets (libopus, 20 ms of a tone with FEC
 * on), so the parser's Opus check and the window's FEC hand-over see what a
 * sender sends. The window is checked against what it must release: every
 * packet once, in order, across the 16-bit wrap; duplicates and packets too
 * late dropped; a hole given up after AVD_JITTER_DEPTH packets behind it or
 * after the hold time, with the next packet lent for FEC. */
#include "av_test.h"
#include "rtp_jitter.h"
#include "rtp_packet.h"

#include <math.h>
#include <opus.h>
#include <string.h>

#define NPKT 64

static uint8_t opus_pkt[NPKT][400];
static int opus_len[NPKT];

static void encode_packets(void)
{
    int e;
    OpusEncoder *enc = opus_encoder_create(48000, 1, OPUS_APPLICATION_VOIP, &e);
    opus_encoder_ctl(enc, OPUS_SET_INBAND_FEC(1));
    opus_encoder_ctl(enc, OPUS_SET_PACKET_LOSS_PERC(20));
    float pcm[960];
    for (int p = 0; p < NPKT; p++) {
        for (int i = 0; i < 960; i++)
            pcm[i] = 0.3f * sinf((float)(p * 960 + i) * 2 * 3.14159f * 180 / 48000);
        opus_len[p] = opus_encode_float(enc, pcm, 960, opus_pkt[p], sizeof opus_pkt[p]);
    }
    opus_encoder_destroy(enc);
}

/* An RTP datagram: header, optional CSRCs, extension and padding. */
static size_t make_rtp(uint8_t *buf, uint16_t seq, uint32_t ts, uint32_t ssrc, int marker,
                       int ncsrc, int ext_words, int pad, const uint8_t *pl, size_t n)
{
    size_t k = 0;
    buf[k++] = (uint8_t)(0x80 | (pad ? 0x20 : 0) | (ext_words >= 0 ? 0x10 : 0) | ncsrc);
    buf[k++] = (uint8_t)((marker ? 0x80 : 0) | 111);
    buf[k++] = (uint8_t)(seq >> 8), buf[k++] = (uint8_t)seq;
    for (int i = 3; i >= 0; i--)
        buf[k++] = (uint8_t)(ts >> (8 * i));
    for (int i = 3; i >= 0; i--)
        buf[k++] = (uint8_t)(ssrc >> (8 * i));
    for (int c = 0; c < ncsrc * 4; c++)
        buf[k++] = 0xcc;
    if (ext_words >= 0) {
        buf[k++] = 0xbe, buf[k++] = 0xde, buf[k++] = 0, buf[k++] = (uint8_t)ext_words;
        for (int c = 0; c < ext_words * 4; c++)
            buf[k++] = 0xee;
    }
    memcpy(buf + k, pl, n);
    k += n;
    for (int c = 0; c < pad; c++)
        buf[k++] = c == pad - 1 ? (uint8_t)pad : 0;
    return k;
}

static void test_parse(void)
{
    uint8_t buf[600];
    avd_rtp_packet p;
    char why[200];
    size_t n = make_rtp(buf, 65535, 0xfffffff0u, 0xdeadbeefu, 1, 2, 1, 3, opus_pkt[0],
                        (size_t)opus_len[0]);
    CHECK(avd_rtp_parse(buf, n, &p, why, sizeof why) == 0, "a full header parses: %s", why);
    CHECK(p.seq == 65535 && p.timestamp == 0xfffffff0u && p.ssrc == 0xdeadbeefu && p.marker &&
          p.payload_type == 111, "header fields read");
    CHECK(p.payload_len == (size_t)opus_len[0] && memcmp(p.payload, opus_pkt[0], p.payload_len) == 0,
          "payload found past CSRCs and extension, padding cut");
    CHECK(p.samples == 960 && !p.dtx, "20 ms of Opus: %d samples", p.samples);

    CHECK(avd_rtp_parse(buf, 11, &p, why, sizeof why) != 0 && strstr(why, "12-byte"),
          "short packet refused: %s", why);
    buf[0] = (uint8_t)((buf[0] & 0x3f) | 0x40);
    CHECK(avd_rtp_parse(buf, n, &p, why, sizeof why) != 0 && strstr(why, "version 1"),
          "version 1 refused: %s", why);
    n = make_rtp(buf, 1, 1, 1, 0, 15, -1, 0, opus_pkt[0], 0);
    CHECK(avd_rtp_parse(buf, 20, &p, why, sizeof why) != 0 && strstr(why, "CSRC"),
          "CSRCs past the end refused: %s", why);
    n = make_rtp(buf, 1, 1, 1, 0, 0, 40, 0, opus_pkt[0], 0);
    CHECK(avd_rtp_parse(buf, 40, &p, why, sizeof why) != 0 && strstr(why, "extension"),
          "an extension past the end refused: %s", why);
    n = make_rtp(buf, 1, 1, 1, 0, 0, -1, 0, opus_pkt[0], (size_t)opus_len[0]);
    buf[0] |= 0x20;
    buf[n - 1] = 250;
    CHECK(avd_rtp_parse(buf, n, &p, why, sizeof why) != 0 && strstr(why, "padding"),
          "padding longer than the payload refused: %s", why);
    n = make_rtp(buf, 1, 1, 1, 0, 0, -1, 0, opus_pkt[0], 0);
    CHECK(avd_rtp_parse(buf, n, &p, why, sizeof why) != 0 && strstr(why, "empty"),
          "an empty payload refused: %s", why);
    const uint8_t bad_opus[] = {0x03, 0xff}; /* code 3, frame count 63 x 20 ms: too long */
    n = make_rtp(buf, 1, 1, 1, 0, 0, -1, 0, bad_opus, sizeof bad_opus);
    CHECK(avd_rtp_parse(buf, n, &p, why, sizeof why) != 0 && strstr(why, "Opus"),
          "a payload that is no Opus packet refused: %s", why);
    const uint8_t toc_only[] = {0x08}; /* SILK NB 20 ms, no frame data: libopus' DTX */
    n = make_rtp(buf, 1, 1, 1, 0, 0, -1, 0, toc_only, sizeof toc_only);
    CHECK(avd_rtp_parse(buf, n, &p, why, sizeof why) == 0 && p.dtx && p.samples == 960,
          "a TOC-only DTX frame is valid and flagged: %s", why);
    uint8_t rtcp[8] = {0x80, 200, 0, 1, 0, 0, 0, 1};
    uint8_t big[16] = {0};
    memcpy(big, rtcp, sizeof rtcp);
    CHECK(avd_rtp_parse(big, sizeof big, &p, why, sizeof why) != 0 && strstr(why, "RTCP"),
          "RTCP (sender report) told apart: %s", why);
}

/* What the window released, in order. */
typedef struct got {
    int n;
    uint16_t seq[512];
    int lost[512], samples[512];
    size_t fec_len[512];
    uint32_t ts[512];
} got;

static void collect(void *ud, const avd_jitter_out *o)
{
    got *g = ud;
    if (g->n >= 512)
        return;
    g->seq[g->n] = o->seq;
    g->lost[g->n] = o->lost;
    g->samples[g->n] = o->samples;
    g->fec_len[g->n] = o->lost ? o->payload_len : 0;
    g->ts[g->n] = o->timestamp;
    g->n++;
}

static avd_rtp_packet pkt_n(uint16_t seq, uint32_t ts, int which)
{
    return (avd_rtp_packet){.seq = seq, .timestamp = ts, .payload = opus_pkt[which % NPKT],
                            .payload_len = (size_t)opus_len[which % NPKT], .samples = 960};
}

static void test_in_order_across_wrap(void)
{
    avd_jitter j;
    avd_jitter_init(&j);
    got g = {0};
    uint16_t seq0 = 65500;
    for (int i = 0; i < 100; i++) {
        avd_rtp_packet p = pkt_n((uint16_t)(seq0 + i), 4294900000u + (uint32_t)i * 960, i);
        avd_jitter_push(&j, &p, (uint64_t)i * 20000, collect, &g);
    }
    int ok = g.n == 100;
    for (int i = 0; ok && i < 100; i++)
        ok = g.seq[i] == (uint16_t)(seq0 + i) && !g.lost[i];
    CHECK(ok, "100 packets across the 16-bit wrap come out at once, in order (%d)", g.n);
    CHECK(j.held == 0 && j.lost == 0, "nothing held, nothing lost");
    avd_jitter_free(&j);
}

static void test_reorder_dup_late(void)
{
    avd_jitter j;
    avd_jitter_init(&j);
    got g = {0};
    /* 0 1 3 3 2 5 4 1 6: swaps, a duplicate of a held packet and one of a
     * released packet */
    const int order[] = {0, 1, 3, 3, 2, 5, 4, 1, 6};
    int dropped = 0;
    for (size_t i = 0; i < sizeof order / sizeof *order; i++) {
        avd_rtp_packet p = pkt_n((uint16_t)(65534 + order[i]), (uint32_t)order[i] * 960, order[i]);
        dropped += avd_jitter_push(&j, &p, i * 20000, collect, &g) == 1;
    }
    int ok = g.n == 7;
    for (int i = 0; ok && i < 7; i++)
        ok = g.seq[i] == (uint16_t)(65534 + i) && !g.lost[i];
    CHECK(ok, "reordered packets released once each, in order (%d released)", g.n);
    CHECK(dropped == 2 && j.duplicates == 2 && j.late == 0,
          "both duplicates dropped as such (dup %llu late %llu)",
          (unsigned long long)j.duplicates, (unsigned long long)j.late);
    avd_jitter_free(&j);
}

static void test_loss_fec(void)
{
    avd_jitter j;
    avd_jitter_init(&j);
    got g = {0};
    /* 2 lost: 3, 4, 5 come behind it, then it is given up, with 3's FEC */
    const int order[] = {0, 1, 3, 4, 5, 6};
    for (size_t i = 0; i < sizeof order / sizeof *order; i++) {
        avd_rtp_packet p = pkt_n((uint16_t)order[i], 1000 + (uint32_t)order[i] * 960, order[i]);
        avd_jitter_push(&j, &p, i * 20000, collect, &g);
    }
    CHECK(g.n == 7, "7 released (%d)", g.n);
    CHECK(g.n >= 3 && g.seq[2] == 2 && g.lost[2] && g.samples[2] == 960 &&
          g.fec_len[2] == (size_t)opus_len[3] && g.ts[2] == 1000 + 2 * 960,
          "packet 2 given up, 960 samples at its timestamp, packet 3 lent for FEC");
    CHECK(g.n == 7 && g.seq[3] == 3 && !g.lost[3] && g.seq[6] == 6, "then 3..6 in order");
    CHECK(j.lost == 1 && j.fec == 1, "counted lost 1, fec 1");
    /* the FEC really decodes: libopus takes the next packet with decode_fec */
    int e;
    OpusDecoder *dec = opus_decoder_create(48000, 1, &e);
    float pcm[960];
    for (int i = 0; i < 2; i++)
        CHECK(opus_decode_float(dec, opus_pkt[i], opus_len[i], pcm, 960, 0) == 960, "decoded");
    OpusDecoder *plc = opus_decoder_create(48000, 1, &e); /* the same history, then PLC */
    float concealed[960];
    for (int i = 0; i < 2; i++)
        CHECK(opus_decode_float(plc, opus_pkt[i], opus_len[i], concealed, 960, 0) == 960,
              "decoded");
    int n = opus_decode_float(dec, opus_pkt[3], opus_len[3], pcm, g.samples[2], 1);
    CHECK(n == 960, "opus_decode(decode_fec=1) of the lent packet gives 960 samples (%d)", n);
    CHECK(opus_decode_float(plc, NULL, 0, concealed, 960, 0) == 960 &&
              memcmp(pcm, concealed, sizeof pcm) != 0,
          "the lent packet's FEC is not what PLC would have made of the gap");
    opus_decoder_destroy(plc);
    opus_decoder_destroy(dec);
    avd_jitter_free(&j);
}

static void test_expire_and_gap(void)
{
    avd_jitter j;
    avd_jitter_init(&j);
    got g = {0};
    avd_rtp_packet p = pkt_n(10, 0, 0);
    avd_jitter_push(&j, &p, 0, collect, &g);
    p = pkt_n(12, 2 * 960, 2);
    avd_jitter_push(&j, &p, 40000, collect, &g);
    CHECK(g.n == 1 && j.held == 1, "12 held behind the hole at 11");
    avd_jitter_expire(&j, 60000, 60000, collect, &g);
    CHECK(g.n == 1, "not yet given up after 20 ms of 60");
    avd_jitter_expire(&j, 100000, 60000, collect, &g);
    CHECK(g.n == 3 && g.lost[1] && g.seq[1] == 11 && !g.lost[2] && g.seq[2] == 12,
          "after the hold time: 11 lost (with 12's FEC), 12 released");
    /* a jump past the window: a pause, not 500 packets of concealment */
    p = pkt_n(600, 590 * 960, 5);
    avd_jitter_push(&j, &p, 5000000, collect, &g);
    CHECK(g.n == 4 && g.seq[3] == 600 && !g.lost[3], "a jump of 587 starts over (no concealment)");
    p = pkt_n(590, 0, 5);
    CHECK(avd_jitter_push(&j, &p, 5000000, collect, &g) == 1 && j.late == 1 && j.duplicates == 0,
          "a packet from before the jump is late, not a duplicate");
    /* a sender that restarted far back */
    p = pkt_n(20, 7, 6);
    avd_jitter_push(&j, &p, 6000000, collect, &g);
    CHECK(g.n == 5 && g.seq[4] == 20 && j.resyncs == 1, "a restart far back starts over");
    avd_jitter_free(&j);
}

/* Random shuffles within the window with duplicates: every packet exactly
 * once, in order, none lost. */
static void test_random_shuffle(void)
{
    unsigned rng = 12345;
    for (int run = 0; run < 50; run++) {
        avd_jitter j;
        avd_jitter_init(&j);
        got g = {0};
        int order[300], k = 0;
        for (int i = 0; i < 150; i++)
            order[k++] = i;
        /* swap neighbours: at most one behind (never the first: it starts the window) */
        for (int i = 1; i + 1 < 150; i++) {
            rng = rng * 1103515245u + 12345u;
            if ((rng >> 16) % 3 == 0) {
                int t = order[i];
                order[i] = order[i + 1];
                order[i + 1] = t;
                i++;
            }
        }
        uint16_t base = (uint16_t)(rng >> 8);
        for (int i = 0; i < k; i++) {
            avd_rtp_packet p = pkt_n((uint16_t)(base + order[i]), (uint32_t)order[i] * 960, order[i]);
            avd_jitter_push(&j, &p, (uint64_t)i * 20000, collect, &g);
            if (i % 7 == 0)
                avd_jitter_push(&j, &p, (uint64_t)i * 20000, collect, &g); /* duplicate */
        }
        int ok = g.n == 150;
        for (int i = 0; ok && i < 150; i++)
            ok = g.seq[i] == (uint16_t)(base + i) && !g.lost[i];
        CHECK(ok, "run %d: 150 packets once each, in order, none lost (%d)", run, g.n);
        avd_jitter_free(&j);
    }
}

static void test_clock(void)
{
    avd_rtp_clock c = {0};
    uint64_t t0 = 1000000000u;
    CHECK(avd_rtp_clock_place(&c, 4294966336u, t0, 0) == t0, "first packet at its arrival");
    /* arrives 15 ms late but is placed by its timestamp, across the wrap */
    CHECK(avd_rtp_clock_place(&c, 4294966336u + 960, t0 + 35000, 0) == t0 + 20000,
          "next packet 20 ms on, whatever its arrival");
    CHECK(avd_rtp_clock_place(&c, 4294966336u + 2 * 960, t0 + 38000, 0) == t0 + 40000,
          "early one too");
    CHECK(avd_rtp_clock_place(&c, 4294966336u + 3 * 960, t0 + 500000, 0) == t0 + 500000,
          "more than 200 ms late: starts over at now");
    CHECK(avd_rtp_clock_place(&c, 4294966336u + 4 * 960, t0 + 505000, 1) == t0 + 505000,
          "a new spurt starts at now");
}

int main(void)
{
    encode_packets();
    CHECK(opus_len[0] > 2 && opus_len[NPKT - 1] > 2, "Opus packets encoded");
    test_parse();
    test_in_order_across_wrap();
    test_reorder_dup_late();
    test_loss_fec();
    test_expire_and_gap();
    test_random_shuffle();
    test_clock();
    return av_test_end();
}
