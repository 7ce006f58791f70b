/* test_gesture_switch: av_gesture_switch, the daemon's reload of a speaker's
 * controller. Two speakers hear the same synthetic voice; halfway, one is
 * switched to a second copy of the same files (the daemon loads new copies on
 * a reload). Its belief carries over unchanged (same model), the piece playing
 * ends where it would have, the next decision is a fresh start exactly at that
 * end, and decisions go on back to back; a controller that does not fit the
 * library is refused and changes nothing. */
#include "gesture_fixture.h"

int main(void)
{
    const char *ctl = getenv("AVATAR_FIXTURE_CONTROLLER"), *model = getenv("AVATAR_FIXTURE_MODEL");
    if (!ctl || !model) {
        fprintf(stderr, "FAIL: run through meson (the fixture paths are unset)\n");
        return 1;
    }
    files a, b;
    if (load(&a, ctl, model) != 0 || load(&b, ctl, model) != 0)
        return av_test_end();
    av_gesture_options go = AV_GESTURE_OPTIONS_DEFAULT;
    go.pitch_from_opus = 0;
    av_error err;
    av_gesture *kept = av_gesture_new(&a.model, &a.ctl, &a.lib, &go, &err);
    av_gesture *moved = av_gesture_new(&a.model, &a.ctl, &a.lib, &go, &err);
    if (!kept || !moved) {
        CHECK(0, "controllers start: %s", err.msg);
        return av_test_end();
    }
    float pcm[320];
    av_gesture_event ek[256], em[256];
    int nk = 0, nm = 0, at = -1, same_belief = 1;
    double end_before = 0;
    for (int chunk = 0; chunk < 600; chunk++) {
        double t = chunk * 0.02;
        voice(pcm, t);
        av_gesture_feed_pcm(kept, pcm, 320, t, &err);
        av_gesture_feed_pcm(moved, pcm, 320, t, &err);
        if (chunk == 200) {
            /* a controller for another library size is refused, nothing changes */
            b.ctl.N++;
            CHECK(av_gesture_switch(moved, &b.model, &b.ctl, &b.lib, &err) != 0 &&
                  strstr(err.msg, "does not fit"), "a mismatched controller is refused: %s",
                  err.msg);
            b.ctl.N--;
            CHECK(av_gesture_switch(moved, &b.model, &b.ctl, &b.lib, &err) == 0, "switch: %s",
                  err.msg);
            at = nm;
            end_before = nm ? em[nm - 1].start_s : 0;
        }
        nk += av_gesture_advance(kept, t + 0.02, ek + nk, 256 - nk);
        nm += av_gesture_advance(moved, t + 0.02, em + nm, 256 - nm);
        int K1, K2;
        const double *b1 = av_gesture_belief(kept, &K1), *b2 = av_gesture_belief(moved, &K2);
        same_belief &= K1 == K2 && memcmp(b1, b2, (size_t)K1 * sizeof *b1) == 0;
    }
    CHECK(same_belief, "the belief carries over unchanged (same model)");
    CHECK(at > 0 && nm > at + 3, "decisions before (%d) and after (%d) the switch", at, nm - at);
    /* Until the switch both chose alike. */
    int alike = 1;
    for (int i = 0; i < at && i < nk; i++)
        alike &= ek[i].segment == em[i].segment && ek[i].start_s == em[i].start_s;
    CHECK(alike, "the same decisions before the switch");
    int j = 0;
    while (j < nk && ek[j].start_s <= end_before)
        j++;
    /* The piece playing at the switch ends at one of its segment's end points,
     * no later than the unswitched speaker's next event (it may continue). */
    CHECK(at < nm && j < nk && em[at].start_s > end_before && em[at].start_s <= ek[j].start_s + 1e-9
          && em[at].frame == 0,
          "the first new decision starts at the old piece's end (%.3f s; unswitched: %.3f s), "
          "from frame 0", at < nm ? em[at].start_s : -1, j < nk ? ek[j].start_s : -1);
    int ok = 1;
    for (int i = 1; i < nm; i++)
        ok &= em[i].start_s > em[i - 1].start_s && em[i].segment < b.lib.nsegments;
    CHECK(ok, "decisions go on back to back, real segments");
    av_gesture_free(kept);
    av_gesture_free(moved);
    unload(&a);
    unload(&b);
    return av_test_end();
}
