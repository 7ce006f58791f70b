/* test_loop_guard: the online controller never loops (av_loop_guard.h).
 *
 * 1. The guard names exactly the segment that would complete a third copy
 *    of a cycle of 1..6 segments, and nothing for a sequence without one.
 * 2. The default controller on a voice that never changes (a steady syllable
 *    train for 40 s, then 30 s of silence), where a deterministic policy has
 *    nothing to follow: with the guard off it loops (the failure the guard
 *    exists for, asserted so this test cannot pass vacuously); with the
 *    guard on no cycle of up to 6 segments repeats more than twice in a row,
 *    and the guard changes nothing before the first entry it rules out: the
 *    two controllers enter the same segments up to there, and differ there. */
#include "gesture_fixture.h"
#include "av_loop_guard.h"

#define MAXEV 4096

static void feed(av_loop_guard *lg, const int *seq, int n)
{
    av_loop_guard_reset(lg);
    for (int i = 0; i < n; i++)
        av_loop_guard_enter(lg, seq[i]);
}

static int banned_has(const av_loop_guard *lg, int seg, int *nb)
{
    int out[AV_LOOP_MAX_PERIOD];
    *nb = av_loop_guard_banned(lg, out);
    for (int i = 0; i < *nb; i++)
        if (out[i] == seg)
            return 1;
    return 0;
}

static void guard_names_the_third_copy(void)
{
    av_loop_guard lg;
    int nb;
    static const int twice[] = {7, 7};
    feed(&lg, twice, 2);
    CHECK(banned_has(&lg, 7, &nb) && nb == 1, "7 7: 7 is banned (%d banned)", nb);
    static const int once[] = {3, 7};
    feed(&lg, once, 2);
    banned_has(&lg, 7, &nb);
    CHECK(nb == 0, "3 7: nothing banned (%d)", nb);
    static const int abab[] = {1, 2, 1, 2, 1};
    feed(&lg, abab, 5);
    CHECK(banned_has(&lg, 2, &nb) && nb == 1, "1 2 1 2 1: 2 is banned (%d banned)", nb);
    static const int six[] = {1, 2, 3, 4, 5, 6, 1, 2, 3, 4, 5, 6, 1, 2, 3, 4, 5};
    feed(&lg, six, 17);
    CHECK(banned_has(&lg, 6, &nb) && nb == 1, "two copies of a 6-cycle and 5 more: 6 banned");
    static const int seven[] = {1, 2, 3, 4, 5, 6, 7, 1, 2, 3, 4, 5, 6, 7, 1, 2, 3, 4, 5, 6};
    feed(&lg, seven, 20);
    banned_has(&lg, 7, &nb);
    CHECK(nb == 0, "a 7-cycle is longer than the guard looks (%d banned)", nb);
    static const int broken[] = {1, 2, 1, 3, 1};
    feed(&lg, broken, 5);
    banned_has(&lg, 2, &nb);
    CHECK(nb == 0, "1 2 1 3 1: no cycle (%d banned)", nb);
    /* far past the ring's length, the history still wraps correctly */
    av_loop_guard_reset(&lg);
    for (int i = 0; i < 1000; i++)
        av_loop_guard_enter(&lg, i % 2 ? 9 : 4 + i % 4);
    av_loop_guard_enter(&lg, 5);
    av_loop_guard_enter(&lg, 5);
    CHECK(banned_has(&lg, 5, &nb), "after 1002 entries, 5 5: 5 banned");
}

/* The most times any cycle of 1..6 segments repeats back to back in seg[]. */
static int worst_repeats(const int *seg, int n, int *period)
{
    int worst = 1;
    *period = 0;
    for (int P = 1; P <= 6; P++)
        for (int s = 0; s + P <= n; s++) {
            int r = 1;
            while (s + (r + 1) * P <= n && memcmp(seg + s, seg + s + r * P, P * sizeof *seg) == 0)
                r++;
            if (r > worst) {
                worst = r;
                *period = P;
            }
        }
    return worst;
}

/* The index of the first entry of seg[] that the guard would rule out (n: none). */
static int first_banned_entry(const int *seg, int n)
{
    av_loop_guard lg;
    av_loop_guard_reset(&lg);
    for (int j = 0; j < n; j++) {
        int nb;
        if (banned_has(&lg, seg[j], &nb))
            return j;
        av_loop_guard_enter(&lg, seg[j]);
    }
    return n;
}

/* Entered segments over 40 s of a steady voice then 30 s of silence. */
static int run(files *f, int guard, int *seg)
{
    av_gesture_options go = AV_GESTURE_OPTIONS_DEFAULT;
    go.pitch_from_opus = 0;
    go.loop_guard = guard;
    av_error err;
    av_gesture *g = av_gesture_new(&f->model, &f->ctl, &f->lib, &go, &err);
    if (!g) {
        CHECK(0, "controller: %s", err.msg);
        return 0;
    }
    static av_gesture_event ev[MAXEV];
    int n = 0;
    float pcm[320];
    for (double t = 0; t < 70.0 && n < MAXEV - 16; t += 0.02) {
        if (t < 40.0) {
            voice(pcm, t);
            CHECK(av_gesture_feed_pcm(g, pcm, 320, t, &err) == 0, "feed: %s", err.msg);
        } else if (t < 40.01) {
            av_gesture_end_of_talk(g);
        }
        n += av_gesture_advance(g, t + 0.02, ev + n, 16);
    }
    for (int i = 0; i < n; i++)
        seg[i] = ev[i].segment;
    av_gesture_free(g);
    return n;
}

static void controller_never_loops(void)
{
    files f;
    REQUIRE(load_fixture(&f) == 0, "the default controller, model and library load");
    static int off[MAXEV], on[MAXEV];
    int noff = run(&f, 0, off), non = run(&f, 1, on), poff, pon;
    int roff = worst_repeats(off, noff, &poff), ron = worst_repeats(on, non, &pon);
    printf("guard off: %d entries, a %d-cycle %d times in a row; on: %d entries, worst %dx%d\n",
           noff, poff, roff, non, pon, ron);
    CHECK(noff > 20 && non > 20, "the controllers decide (%d, %d entries)", noff, non);
    CHECK(roff > AV_LOOP_MAX_REPEATS, "without the guard the steady voice loops (%dx%d): "
          "the case the guard is for", roff, poff);
    CHECK(ron <= AV_LOOP_MAX_REPEATS, "with the guard no cycle repeats more than %d times "
          "(a %d-cycle %d times)", AV_LOOP_MAX_REPEATS, pon, ron);
    int j0 = first_banned_entry(off, noff);
    CHECK(j0 < noff && j0 < non && memcmp(on, off, (size_t)j0 * sizeof *on) == 0 &&
              on[j0] != off[j0],
          "the guard changes nothing before entry %d, the first it rules out, and that one "
          "(%d there without the guard, %d with it)", j0, j0 < noff ? off[j0] : -1,
          j0 < non ? on[j0] : -1);
    unload(&f);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(guard_names_the_third_copy),
                                         AV_CASE(controller_never_loops)};
    return AV_TEST_RUN(argc, argv, cases);
}
