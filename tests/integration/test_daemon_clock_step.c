/* test_daemon_clock_step: the daemon's timeouts run on CLOCK_MONOTONIC
 * (issue 23, item 15). avatard runs with clock_step.so preloaded: 3.5 s after
 * it starts, its wall clock jumps an hour ahead (NTP, an operator) while
 * the monotonic clock goes on. Across the step:
 *   - a listener stays (idle timeout 60 s; a wall-clock timeout saw an hour
 *     of silence and closed it 1001 idle at once);
 *   - a session that has not said hello yet is closed after its 5 s hello
 *     timeout, not at the step;
 *   - a speaker talking through the step is not announced as stopped (the
 *     0.5 s speaking timeout saw an hour without audio);
 * and after it, the same timeouts still work: end of talk, the speaking
 * timeout of a speaker that stops without END_OF_TALK, the hello timeout. */
#include "av_test.h"
#include "daemon_fixture.h"
#include "ws_client.h"

#include "av_proto.h"

static wsc_world world;

static int is_closed(void *ud) { return ((wsc_client *)ud)->closed; }

static const uint8_t PKT[3] = {0x08, 0xAA, 0x55}; /* a SILK 20 ms TOC; the content does not matter */

/* Talks (20 ms packets in real time) for `seconds`. */
static void talk(wsc_client *s, uint32_t *seq, double seconds)
{
    double end = wsc_now() + seconds;
    while (wsc_now() < end) {
        wsc_send_audio(s, PKT, sizeof PKT, (*seq)++, 0, 960);
        wsc_wait(&world, 0.02, NULL, NULL);
    }
}

/* `speaking` messages (not avatar objects, which carry the member too)
 * with this value. */
static int count(const wsc_client *c, const char *value)
{
    int n = 0;
    for (int i = 0; i < c->nmsgs; i++) {
        const char *m = (const char *)c->msgs[i].data;
        n += !c->msgs[i].binary && strstr(m, "\"type\":\"speaking\"") && strstr(m, value);
    }
    return n;
}

static void wall_clock_steps(void)
{
    const char *lib = getenv("AVATAR_CLOCK_STEP_LIB");
    CHECK(lib && access(lib, R_OK) == 0, "the clock-step library is built (%s)", lib ? lib : "unset");
    if (!lib)
        return;
    setenv("LD_PRELOAD", lib, 1);
    setenv("AVATAR_CLOCK_STEP_AT_S", "3.5", 1);
    setenv("AVATAR_CLOCK_STEP_S", "3600", 1);
    daemon_proc d;
    double t0 = wsc_now();
    int started = daemon_start_lobby(&d, "clock_step", "\"limits\": {\"idle_timeout_s\": 60, "
                                     "\"hello_timeout_ms\": 5000}, ") == 0;
    unsetenv("LD_PRELOAD");
    CHECK(started, "the daemon starts with its wall clock to be stepped");
    if (!started)
        return;
    wsc_world_init(&world, d.port);
    wsc_client l, s, p;
    wsc_connect(&world, &l, NULL);
    wsc_send_text(&l, "{\"type\":\"hello\",\"room\":\"lobby\",\"role\":\"listener\"}");
    wsc_connect(&world, &s, NULL);
    wsc_send_text(&s, "{\"type\":\"hello\",\"room\":\"lobby\",\"role\":\"speaker\",\"avatar\":\"sam\"}");
    wsc_wait(&world, 0.5, NULL, NULL);
    uint32_t seq = 1;
    talk(&s, &seq, 2.3 - (wsc_now() - t0) > 0 ? 2.3 - (wsc_now() - t0) : 0.1);
    wsc_connect(&world, &p, NULL); /* says nothing */
    double p_at = wsc_now();
    talk(&s, &seq, 6.0 - (wsc_now() - t0)); /* through the step at 3.5 s */
    CHECK(!l.closed, "the listener is still there after the wall clock's hour (close %d %s)",
          l.close_code, l.close_reason);
    CHECK(!p.closed, "the session without hello is not timed out at the step (%.1f s after it "
          "connected; close %d)", wsc_now() - p_at, p.close_code);
    CHECK(count(&l, "\"speaking\":true") == 1 && count(&l, "\"speaking\":false") == 0,
          "talking through the step: one speaking:true, no speaking:false (%d, %d)",
          count(&l, "\"speaking\":true"), count(&l, "\"speaking\":false"));

    /* The timeouts still work after the step. */
    wsc_send_audio(&s, PKT, sizeof PKT, seq++, 1, 960); /* END_OF_TALK */
    wsc_wait(&world, 0.5, NULL, NULL);
    CHECK(count(&l, "\"speaking\":false") == 1, "end of talk: speaking:false");
    talk(&s, &seq, 0.5); /* then silence without END_OF_TALK */
    double quiet = wsc_now();
    while (count(&l, "\"speaking\":false") < 2 && wsc_now() - quiet < 3)
        wsc_wait(&world, 0.05, NULL, NULL);
    double after = wsc_now() - quiet;
    CHECK(count(&l, "\"speaking\":false") == 2 && after > 0.3 && after < 1.5,
          "a speaker that stops without END_OF_TALK stops speaking after the 0.5 s timeout "
          "(%.2f s)", after);
    wsc_wait(&world, 5.0 - (wsc_now() - p_at) + 2.0, is_closed, &p);
    double p_took = wsc_now() - p_at;
    CHECK(p.closed && p.close_code == 4000 + AVP_ERR_HELLO_TIMEOUT && p_took > 4.5 && p_took < 7.5,
          "the silent session is closed with hello_timeout 5 s after it connected (%.1f s, %d)",
          p_took, p.close_code);
    CHECK(!l.closed, "the listener is still there");
    wsc_close(&l);
    wsc_close(&s);
    wsc_wait(&world, 0.3, NULL, NULL);
    wsc_client_free(&l);
    wsc_client_free(&s);
    wsc_client_free(&p);
    wsc_world_free(&world);
    CHECK(daemon_stop(&d, NULL) == 0, "the daemon stops cleanly");
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(wall_clock_steps)};
    return AV_TEST_RUN(argc, argv, cases);
}
