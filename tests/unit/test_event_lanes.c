/* test_event_lanes: the queue behind a room's flush lanes (server/event_lanes.h).
 *
 * Random runs of pushes, lane flushes, avatar removals and drops against a
 * plain model (per lane, the list of events it still has to get): every lane
 * gets exactly the events pushed for it, in order, none twice; an avatar's
 * removed events reach no lane that had not had them; the queue holds no
 * more than the lane furthest behind needs. */
#include "av_test.h"
#include "event_lanes.h"

#include <stdlib.h>

#define MAXQ 4096

typedef struct model {
    uint32_t want[AVD_LANES][MAXQ]; /* per lane: ids (event.segment) still to send */
    int nwant[AVD_LANES];
} model;

static void model_push(model *m, uint32_t id)
{
    for (int l = 0; l < AVD_LANES; l++)
        if (m->nwant[l] < MAXQ)
            m->want[l][m->nwant[l]++] = id;
}

/* Ids are avatar * 100000 + sequence, so an avatar's are found by division. */
static void model_remove(model *m, uint32_t avatar)
{
    for (int l = 0; l < AVD_LANES; l++) {
        int k = 0;
        for (int i = 0; i < m->nwant[l]; i++)
            if (m->want[l][i] / 100000 != avatar)
                m->want[l][k++] = m->want[l][i];
        m->nwant[l] = k;
    }
}

static int check_flush(avd_lanes *q, model *m, int lane)
{
    int first, n = avd_lanes_unsent(q, lane, &first);
    int ok = n == m->nwant[lane] && first >= 0 && first + n == q->n;
    for (int i = 0; ok && i < n; i++)
        ok = q->ev[first + i].segment == m->want[lane][i];
    avd_lanes_mark_sent(q, lane);
    m->nwant[lane] = 0;
    return ok;
}

static int held_right(const avd_lanes *q, const model *m)
{
    int most = 0;
    for (int l = 0; l < AVD_LANES; l++)
        most = m->nwant[l] > most ? m->nwant[l] : most;
    return q->n == most;
}

static void random_runs(void)
{
    unsigned seed = 12345;
    int bad_flush = 0, bad_held = 0, bad_push = 0, flushes = 0, removes = 0;
    for (int run = 0; run < 200; run++) {
        avd_lanes q = {0};
        static model m;
        memset(&m, 0, sizeof m);
        uint32_t seq = 0;
        for (int step = 0; step < 600; step++) {
            int op = rand_r(&seed) % 100;
            if (op < 55) {
                uint32_t avatar = 1 + (uint32_t)(rand_r(&seed) % 5);
                avp_event ev = {.avatar = avatar, .segment = avatar * 100000 + ++seq};
                bad_push += avd_lanes_push(&q, &ev, (uint64_t)step) != 0;
                model_push(&m, ev.segment);
            } else if (op < 92) {
                bad_flush += !check_flush(&q, &m, rand_r(&seed) % AVD_LANES);
                flushes++;
            } else if (op < 99) {
                uint32_t avatar = 1 + (uint32_t)(rand_r(&seed) % 5);
                avd_lanes_remove_avatar(&q, avatar);
                model_remove(&m, avatar);
                removes++;
            } else {
                avd_lanes_drop_all(&q);
                for (int l = 0; l < AVD_LANES; l++)
                    m.nwant[l] = 0;
            }
            bad_held += !held_right(&q, &m);
        }
        for (int l = 0; l < AVD_LANES; l++)
            bad_flush += !check_flush(&q, &m, l);
        CHECK(q.n == 0, "run %d: empty once every lane is flushed (%d left)", run, q.n);
        avd_lanes_free(&q);
    }
    CHECK(bad_push == 0, "every push is queued (%d refused)", bad_push);
    CHECK(bad_flush == 0, "every flush sends the lane exactly its events in order (%d of %d "
          "wrong, with %d avatar removals)", bad_flush, flushes, removes);
    CHECK(bad_held == 0, "the queue holds what the lane furthest behind needs (%d wrong)",
          bad_held);
}

/* The cases by hand: lanes out of step, then a removal between their cursors. */
static void lanes_out_of_step(void)
{
    avd_lanes q = {0};
    for (uint32_t i = 1; i <= 4; i++) {
        avp_event ev = {.avatar = i % 2 ? 7 : 9, .segment = i};
        avd_lanes_push(&q, &ev, i);
    }
    avd_lanes_mark_sent(&q, 0);            /* lane 0 has 1..4 */
    avp_event e5 = {.avatar = 9, .segment = 5};
    avd_lanes_push(&q, &e5, 5);
    avd_lanes_remove_avatar(&q, 7);        /* 1 and 3 go: lane 0 had them, lane 1 not */
    int first, n = avd_lanes_unsent(&q, 1, &first);
    CHECK(n == 3 && q.ev[first].segment == 2 && q.ev[first + 1].segment == 4 &&
          q.ev[first + 2].segment == 5, "lane 1 still gets 2, 4, 5 (%d events)", n);
    n = avd_lanes_unsent(&q, 0, &first);
    CHECK(n == 1 && q.ev[first].segment == 5 && q.at_us[first] == 5,
          "lane 0 gets only 5, with its time (%d events)", n);
    for (int l = 0; l < AVD_LANES; l++)
        avd_lanes_mark_sent(&q, l);
    CHECK(q.n == 0 && q.base == 3, "all sent: nothing held, numbering goes on (base %llu)",
          (unsigned long long)q.base);
    avd_lanes_free(&q);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(lanes_out_of_step), AV_CASE(random_runs)};
    return AV_TEST_RUN(argc, argv, cases);
}
