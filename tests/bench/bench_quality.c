/* bench_quality: how the synthesized motion compares with the real one, on
 * the BEAT2 take's held-out last quarter (METHOD.md §8).
 *
 * The first three quarters train everything: the motion library is built from
 * them, the model is trained on them (K = 6 states, C = 6 clusters, W = 4), and
 * the controller is built for that pair. The held-out speech is then animated
 * offline (DP) and online (the daemon's controller), and by random selection
 * with the same smoothness cost and no speech (at each end point the next
 * choice is drawn with probability ∝ exp(−S)). Each is compared with the real
 * held-out motion: Hellinger distance of hand-speed histograms, mean jerk,
 * largest hand jump at a transition (for the real take, the largest per-frame
 * hand jump), and beat alignment against the speech's syllable peaks, next to
 * the same score against the speech shifted by 1.7 s (the baseline METHOD.md
 * asks for). Prints a table; never fails on quality. W_POSE and P_INT in the
 * environment override the transition cost weights (w_pose, interrupt
 * penalty), for tuning them.
 */
#include "av_test.h"
#include "av_audio_file.h"
#include "av_fileio.h"
#include "av_motion_stats.h"
#include "av_synth.h"
#include "av_train.h"

#include <math.h>

static av_error err;
#define TRY(x) do { if ((x) != 0) { fprintf(stderr, "%s: %s\n", #x, err.msg); exit(1); } } while (0)

static void cut_bvh(const av_bvh *b, int from, int to, const char *path)
{
    av_bvh c = *b;
    c.nframes = to - from;
    c.motion = b->motion + (size_t)from * b->nchannels;
    TRY(av_bvh_save(&c, path, &err));
}

/* Random selection with the same smoothness cost. */
static int random_plays(const av_controller *ctl, const av_succ *succ, const av_library *lib,
                        double seconds, double step, av_play **out)
{
    unsigned long r = 12345;
    int cap = 1024, n = 0;
    av_play *p = malloc((size_t)cap * sizeof *p);
    double t = 0;
    int a = 0, k = 0, first = lib->segments[0].first;
    double *w = malloc((size_t)(ctl->N + 1) * sizeof *w);
    while (t < seconds && n < cap) {
        const int *ef = ctl->policy.end_frame + a * AV_MAX_ENDPOINTS;
        double ft = lib->clips[lib->segments[a].clip].frame_time;
        double total = 0;
        int can_continue = k + 1 < ctl->policy.nend[a];
        for (int b = 0; b < ctl->N; b++)
            total += w[b] = exp(-av_succ_switch(succ, a, k, b));
        w[ctl->N] = can_continue ? 1.0 : 0.0; /* continuing costs 0 */
        total += w[ctl->N];
        r = r * 6364136223846793005UL + 1442695040888963407UL;
        double u = (double)(r >> 11) / 9007199254740992.0 * total;
        int pick = 0;
        while (pick < ctl->N && (u -= w[pick]) > 0)
            pick++;
        if (pick == ctl->N) {
            k++;
            continue;
        }
        double dur = (ef[k] - first + 1) * ft;
        p[n++] = (av_play){a, first, ef[k], (int)lround(t / step), (int)lround((t + dur) / step) - 1};
        t += dur;
        a = pick;
        k = 0;
        first = lib->segments[a].first;
    }
    free(w);
    *out = p;
    return n;
}

typedef struct row { const char *name; av_motion_stats st; double jump_cm, beat, beat_shifted; int plays; } row;

static void measure(const char *name, const av_library *lib, const char *dir, const av_play *plays,
                    int np, const av_bvh *real, const double *onsets, int nons,
                    const double *shifted, row *out)
{
    av_bvh anim;
    const av_bvh *b = real;
    if (plays) {
        TRY(av_synth_render(lib, dir, plays, np, &anim, &err));
        b = &anim;
    }
    av_traj t;
    TRY(av_traj_compute(b, NULL, name, &t, &err));
    out->name = name;
    out->plays = np;
    av_motion_stats_compute(&t, 0, t.nframes - 1, &out->st);
    out->jump_cm = 100 * out->st.max_jump_m; /* real motion: largest per-frame jump */
    if (plays) {
        /* Largest hand jump where one play hands over to the next. */
        double worst = 0;
        long f = 0;
        for (int i = 0; i + 1 < np; i++) {
            f += plays[i].last_frame - plays[i].first_frame + 1;
            for (int e = 0; e < t.neff; e++) {
                const double *x = &t.pos[((size_t)(f - 1) * t.neff + e) * 3];
                const double *y = &t.pos[((size_t)f * t.neff + e) * 3];
                double d = sqrt((x[0] - y[0]) * (x[0] - y[0]) + (x[1] - y[1]) * (x[1] - y[1]) +
                                (x[2] - y[2]) * (x[2] - y[2]));
                worst = d > worst ? d : worst;
            }
        }
        out->jump_cm = 100 * worst;
    }
    double *beats;
    int nb = av_motion_beats(&t, 0, t.nframes - 1, &beats);
    out->beat = av_beat_alignment(beats, nb, onsets, nons, 0.1);
    out->beat_shifted = av_beat_alignment(beats, nb, shifted, nons, 0.1);
    free(beats);
    av_traj_free(&t);
    if (plays)
        av_bvh_free(&anim);
}

int main(void)
{
    const char *bvh_path = strdup(av_test_data("cospeech/beat2_scott_0_1_1.bvh"));
    const char *wav_path = strdup(av_test_data("cospeech/beat2_scott_0_1_1.wav"));
    const char *dir = strdup(av_test_tmpdir());
    av_bvh take;
    TRY(av_bvh_load(&take, bvh_path, &err));
    int q = take.nframes * 3 / 4;
    double split_s = q * take.frame_time;
    char train_bvh[4200], test_bvh[4200], libdir[4200];
    snprintf(train_bvh, sizeof train_bvh, "%s/train.bvh", dir);
    snprintf(test_bvh, sizeof test_bvh, "%s/heldout.bvh", dir);
    snprintf(libdir, sizeof libdir, "%s/lib", dir);
    cut_bvh(&take, 0, q, train_bvh);
    cut_bvh(&take, q, take.nframes, test_bvh);
    float *pcm;
    size_t n;
    int rate;
    TRY(av_audio_read_all(wav_path, 16000, &pcm, &n, &rate, &err));
    size_t nsplit = (size_t)(split_s * rate);

    /* Library and model from the first three quarters. */
    av_library_options lo = {0};
    lo.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
    lo.smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
    lo.name = "beat2-train";
    const char *in[] = {train_bvh};
    av_library lib;
    TRY(av_library_build(in, 1, &lo, NULL, NULL, &lib, &err));
    TRY(av_library_save(&lib, libdir, &err));
    av_syllable *syl;
    int nsyl;
    TRY(av_synth_syllables(pcm, nsplit, rate, &syl, &nsyl, &err));
    av_model m = {0};
    m.grid = (av_grid_options)AV_GRID_OPTIONS_DEFAULT;
    m.grid.silence_db = av_grid_silence_db(syl, nsyl, &m.grid);
    m.norm = lib.norm;
    av_grid g;
    TRY(av_grid_build(&g, &lib, 0, syl, nsyl, split_s, m.grid.silence_db, &m.grid, &err));
    av_train_options to = AV_TRAIN_OPTIONS_DEFAULT;
    to.K = 6;
    to.C = 6;
    to.W = 4;
    to.eval_windows = 0;
    av_train_seq seq = {g.n, g.x, g.y};
    TRY(av_train_model(&m, &seq, 1, &to, NULL, NULL, &err));
    TRY(av_model_finish(&m, &err));
    av_states st = av_model_state_space(&m);
    av_controller ctl;
    av_succ_params sp = AV_SUCC_DEFAULTS;
    if (getenv("W_POSE"))
        sp.w_pose = atof(getenv("W_POSE"));
    if (getenv("P_INT"))
        sp.interrupt_penalty = atof(getenv("P_INT"));
    TRY(av_controller_build(&ctl, &lib, libdir, "", &m.norm, &st, "", &sp, NULL, NULL, NULL, &err));
    printf("trained on the first %.1f s: %d segments, %d syllables, K=%d C=%d W=%d; "
           "controller %d sweeps, %.1f%% culled\n", split_s, lib.nsegments, nsyl, m.K, m.C, m.W,
           ctl.policy.sweeps,
           100.0 * (1 - (double)ctl.policy.entries_after / ctl.policy.entries_before));

    /* Held-out speech. */
    const float *hp = pcm + nsplit;
    size_t hn = n - nsplit;
    double held_s = (double)hn / rate;
    av_syllable *hs;
    int nhs;
    TRY(av_synth_syllables(hp, hn, rate, &hs, &nhs, &err));
    double *onsets = malloc((size_t)(nhs ? nhs : 1) * sizeof *onsets);
    double *shifted = malloc((size_t)(nhs ? nhs : 1) * sizeof *shifted);
    for (int i = 0; i < nhs; i++) {
        onsets[i] = hs[i].peak;
        shifted[i] = fmod(hs[i].peak + 1.7, held_s);
    }
    av_play *off, *on, *rnd;
    int noff, non;
    TRY(av_synth_offline(&m, &ctl, &lib, hp, hn, rate, &off, &noff, &err));
    TRY(av_synth_online(&m, &ctl, &lib, hp, hn, rate, 0.15, &on, &non, &err));
    av_succ succ;
    TRY(av_succ_init(&succ, &lib, &ctl.succ, &err));
    int nrnd = random_plays(&ctl, &succ, &lib, held_s, m.grid.dt, &rnd);
    av_bvh real;
    TRY(av_bvh_load(&real, test_bvh, &err));

    row rows[4];
    measure("real motion", &lib, libdir, NULL, 0, &real, onsets, nhs, shifted, &rows[0]);
    measure("offline (DP)", &lib, libdir, off, noff, &real, onsets, nhs, shifted, &rows[1]);
    measure("online (MDP)", &lib, libdir, on, non, &real, onsets, nhs, shifted, &rows[2]);
    measure("random, same S", &lib, libdir, rnd, nrnd, &real, onsets, nhs, shifted, &rows[3]);
    printf("held-out %.1f s, %d syllables\n", held_s, nhs);
    printf("%-16s %6s %10s %10s %10s %10s %8s %8s\n", "", "plays", "Hellinger", "speed m/s",
           "jerk m/s3", "jump cm", "beat", "shifted");
    for (int i = 0; i < 4; i++)
        printf("%-16s %6d %10.3f %10.3f %10.1f %10.2f %8.3f %8.3f\n", rows[i].name, rows[i].plays,
               av_hellinger(rows[i].st.speed_hist, rows[0].st.speed_hist, AV_SPEED_BINS),
               rows[i].st.mean_speed, rows[i].st.mean_jerk, rows[i].jump_cm, rows[i].beat,
               rows[i].beat_shifted);
    printf("(jump: the largest hand jump at a transition between plays; for the real motion, "
           "the largest per-frame hand jump)\n");
    return 0;
}
