/* test_gesture_due: av_gesture_next_due, which lets the daemon's workers
 * skip a controller on the ticks where it has nothing to do. Two
 * controllers hear the same voice on a 5 ms tick, as a worker runs them:
 * talk, a silence the speaker does not announce (the grace path), talk
 * ended with end-of-talk, silence, talk with a requested gesture. One is
 * advanced on every tick; the other only on the ticks where it was fed or
 * where next_due says something is due. Both must make the same decisions
 * at the same stream times, with the same belief at the end, while the
 * second is advanced on far fewer ticks. */
#include "gesture_fixture.h"

#define TICK_S 0.005
#define END_S 20.0
#define MAXEV 512

/* Whether the packet starting at t is audio, and where talk spurts end. */
static int talking(double t)
{
    return t < 3.0 || (t >= 4.5 && t < 7.0) || (t >= 9.0 && t < 10.0);
}

static int ends_spurt(double t)
{
    return (t < 7.0 && t + 0.02 >= 7.0) || (t < 10.0 && t + 0.02 >= 10.0); /* not at 3.0 */
}

typedef struct run {
    av_gesture *g;
    av_gesture_event ev[MAXEV];
    int n, calls;
    double due;
} run;

static void advance(run *r, double now)
{
    r->n += av_gesture_advance(r->g, now, r->ev + r->n, MAXEV - r->n);
    r->due = av_gesture_next_due(r->g);
    r->calls++;
}

static int same_event(const av_gesture_event *a, const av_gesture_event *b)
{
    return a->segment == b->segment && a->frame == b->frame && a->start_s == b->start_s &&
           a->decided_s == b->decided_s && a->speaking == b->speaking && a->flags == b->flags &&
           a->gesture == b->gesture;
}

int main(void)
{
    const char *ctl = getenv("AVATAR_FIXTURE_CONTROLLER"), *model = getenv("AVATAR_FIXTURE_MODEL");
    if (!ctl || !model) {
        fprintf(stderr, "FAIL: run through meson (the fixture paths are unset)\n");
        return 1;
    }
    files f;
    if (load(&f, ctl, model) != 0)
        return av_test_end();
    av_gesture_options go = AV_GESTURE_OPTIONS_DEFAULT;
    go.pitch_from_opus = 0;
    av_error err;
    run every = {0}, lazy = {0};
    every.g = av_gesture_new(&f.model, &f.ctl, &f.lib, &go, &err);
    lazy.g = av_gesture_new(&f.model, &f.ctl, &f.lib, &go, &err);
    if (!every.g || !lazy.g) {
        CHECK(0, "controllers start: %s", err.msg);
        return av_test_end();
    }
    CHECK(av_gesture_next_due(lazy.g) == -INFINITY, "a new controller is due at once");
    CHECK(av_controller_gesture_count(&f.ctl) > 0, "the fixture controller has gestures");
    float pcm[320];
    int ticks = (int)(END_S / TICK_S), requested = 0;
    for (int i = 1; i <= ticks; i++) {
        double now = i * TICK_S;
        int fed = 0;
        if (i % 4 == 0) { /* the packet that started 20 ms ago is in */
            double t = now - 0.02;
            if (talking(t)) {
                voice(pcm, t);
                fed = av_gesture_feed_pcm(every.g, pcm, 320, t, &err) == 0 &&
                      av_gesture_feed_pcm(lazy.g, pcm, 320, t, &err) == 0;
                CHECK(fed, "feed at %.2f s: %s", t, err.msg);
                if (ends_spurt(t)) {
                    av_gesture_end_of_talk(every.g);
                    av_gesture_end_of_talk(lazy.g);
                }
            }
        }
        if (i == (int)(9.5 / TICK_S)) {
            int gi = 0;
            CHECK(av_gesture_request(every.g, &gi, 1, AV_GESTURE_SRC_REQUEST, now, &err) == 0 &&
                      av_gesture_request(lazy.g, &gi, 1, AV_GESTURE_SRC_REQUEST, now, &err) == 0,
                  "request: %s", err.msg);
            requested = 1;
            fed = 1; /* a command: the worker advances it at this tick */
        }
        advance(&every, now);
        if (fed || now >= lazy.due)
            advance(&lazy, now);
    }
    advance(&every, END_S + TICK_S); /* both up to date, for the belief */
    advance(&lazy, END_S + TICK_S);
    CHECK(requested && every.n > 12, "decisions made (%d)", every.n); /* enough to compare */
    int first_diff = -1;
    for (int i = 0; i < every.n && i < lazy.n && first_diff < 0; i++)
        if (!same_event(&every.ev[i], &lazy.ev[i]))
            first_diff = i;
    CHECK(every.n == lazy.n && first_diff < 0,
          "the same %d decisions at the same times (lazy made %d; first difference at %d)",
          every.n, lazy.n, first_diff);
    int served = 0;
    for (int i = 0; i < lazy.n; i++)
        served |= (lazy.ev[i].flags & AV_GESTURE_EV_REQUESTED) != 0;
    CHECK(served, "the requested gesture was served");
    int K1, K2;
    const double *b1 = av_gesture_belief(every.g, &K1), *b2 = av_gesture_belief(lazy.g, &K2);
    CHECK(K1 == K2 && memcmp(b1, b2, (size_t)K1 * sizeof *b1) == 0, "the same belief at the end");
    CHECK(lazy.calls * 3 < every.calls, "advanced on %d of %d ticks", lazy.calls, every.calls);
    printf("gesture_due: %d decisions; advanced on %d of %d ticks\n", lazy.n, lazy.calls,
           every.calls);
    av_gesture_free(every.g);
    av_gesture_free(lazy.g);
    unload(&f);
    return av_test_end();
}
