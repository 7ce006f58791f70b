/* av_corpus: (motion, speech) pairs on the time grid (see av_corpus.h). */
#include "av_corpus.h"
#include "av_audio_file.h"
#include "av_fileio.h"

#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define AUDIO_CHUNK 4096

/* ==== Syllables of a recording ==== */

int av_corpus_syllables(const char *audio, const av_prosody_options *opt, av_syllable **syl,
                        int *nsyl, double *seconds, av_error *err)
{
    if (opt->f0 == AV_F0_OPUS)
        return av_error_set(err, "%s: offline syllables need the PCM pitch tracker or none",
                            audio);
    av_audio_file *f = av_audio_open(audio, opt->rate, err);
    if (!f)
        return -1;
    av_syllable_list l = {0};
    av_prosody *p = av_prosody_new(opt, av_syllable_list_add, &l, err);
    float *buf = malloc(AUDIO_CHUNK * sizeof *buf);
    long long total = 0;
    int rc = p && buf ? 0 : -1;
    if (p && !buf)
        av_error_set(err, "%s: out of memory", audio);
    while (rc == 0) {
        long k = av_audio_read(f, buf, AUDIO_CHUNK, err);
        if (k <= 0) {
            rc = k < 0 ? -1 : 0;
            break;
        }
        total += k;
        rc = av_prosody_feed_pcm(p, buf, (size_t)k, err);
    }
    if (rc == 0)
        av_prosody_flush(p);
    if (rc == 0 && l.failed)
        rc = av_error_set(err, "%s: out of memory for syllables", audio);
    if (rc != 0 && err && strstr(err->msg, audio) == NULL)
        av_error_prefix(err, "%s", audio);
    av_prosody_free(p);
    av_audio_close(f);
    free(buf);
    if (rc != 0) {
        free(l.v);
        return -1;
    }
    *syl = l.v;
    *nsyl = l.n;
    *seconds = (double)total / opt->rate;
    return 0;
}

/* ==== Loading ==== */

int av_corpus_split(int n, double holdout)
{
    int held = (int)floor(holdout * n + 0.5);
    return n - (held < n ? held : n);
}

static int check_inputs(const av_pair *pairs, int npairs, const av_corpus_options *opt,
                        av_error *err)
{
    if (npairs < 1)
        return av_error_set(err, "corpus: no (motion, audio) pairs");
    if (!(opt->holdout >= 0 && opt->holdout <= 1))
        return av_error_set(err, "corpus: holdout %g is not in [0, 1]", opt->holdout);
    if (!(opt->grid.dt > 0 && opt->grid.dt <= 1))
        return av_error_set(err, "corpus: step %g s is not in (0, 1]", opt->grid.dt);
    int speech = 0;
    for (int i = 0; i < npairs; i++) {
        const char *files[2] = {pairs[i].motion, pairs[i].audio};
        speech += pairs[i].audio != NULL;
        for (int k = 0; k < 2; k++) {
            struct stat st;
            if (!files[k] && k == 1)
                continue; /* a motion-only take */
            if (!files[k])
                return av_error_set(err, "pair %d: no motion file", i + 1);
            if (stat(files[k], &st) != 0)
                return av_error_set(err, "%s: %s", files[k], strerror(errno));
            if (!S_ISREG(st.st_mode))
                return av_error_set(err, "%s: not a regular file (a pair is one BVH and one "
                                    "recording)", files[k]);
        }
    }
    if (speech == 0)
        return av_error_set(err, "corpus: motion-only takes need at least one (motion, audio) "
                            "pair beside them");
    return 0;
}

static void library_progress(void *ud, int done, int total, const char *what)
{
    void **p = ud;
    if (p[0])
        ((av_corpus_progress_fn)p[0])(p[1], "reading motion", done, total, what);
}

static int read_motion(av_corpus *c, const av_pair *pairs, int npairs,
                       const av_corpus_options *opt, av_corpus_progress_fn progress, void *ud,
                       av_error *err)
{
    const char **paths = malloc((size_t)npairs * sizeof *paths);
    if (!paths)
        return av_error_set(err, "corpus: out of memory");
    for (int i = 0; i < npairs; i++)
        paths[i] = pairs[i].motion;
    av_library_options lo = {0};
    lo.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
    lo.smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
    lo.norm = opt->norm;
    lo.name = "corpus";
    void *pud[2] = {(void *)progress, ud};
    int rc = av_library_build(paths, npairs, &lo, library_progress, pud, &c->lib, err);
    free(paths);
    if (rc == 0 && c->lib.nclips != npairs) {
        int got = c->lib.nclips;
        av_library_free(&c->lib);
        return av_error_set(err, "corpus: %d motion files gave %d clips", npairs, got);
    }
    return rc;
}

static int check_durations(const av_corpus_pair *p, const av_pair *in, double fraction,
                           av_error *err)
{
    double a = p->motion_seconds, b = p->audio_seconds;
    double longer = a > b ? a : b, tol = fraction * longer;
    if (tol < 1.0)
        tol = 1.0;
    if (fabs(a - b) > tol)
        return av_error_set(err, "%s (%.2f s of motion) and %s (%.2f s of audio) differ by "
                            "more than %.2f s: not the same take?", in->motion, a, in->audio,
                            b, tol);
    return 0;
}

/* The silence intensity from the syllables that lie in the training parts. */
static int resolve_silence(av_corpus *c, av_syllable *const *syl, const av_corpus_options *opt,
                           av_error *err)
{
    c->grid = opt->grid;
    if (!isnan(opt->grid.silence_db))
        return 0;
    double lo = INFINITY;
    for (int i = 0; i < c->npairs; i++) {
        const av_corpus_pair *p = &c->pairs[i];
        if (!syl[i])
            continue; /* motion only */
        double end = p->ntrain * opt->grid.dt;
        for (int s = 0; s < p->nsyllables; s++)
            if (syl[i][s].end <= end) {
                double db = av_grid_silence_db(&syl[i][s], 1, &opt->grid);
                lo = db < lo ? db : lo;
            }
    }
    if (!isfinite(lo))
        return av_error_set(err, "corpus: no syllables in the training part of any recording "
                            "(silent audio?)");
    c->grid.silence_db = lo;
    return 0;
}

/* A motion-only take on the grid: y alone (x stays NULL). */
static int motion_grid(av_grid *g, const av_library *lib, int clip, const av_grid_options *opt,
                       av_error *err)
{
    const av_clip *c = &lib->clips[clip];
    memset(g, 0, sizeof *g);
    g->dt = opt->dt;
    g->n = av_grid_steps(c->nframes * c->frame_time, opt->dt);
    g->y = malloc((size_t)(g->n ? g->n : 1) * AV_NPARAMS * sizeof *g->y);
    g->segment = malloc((size_t)(g->n ? g->n : 1) * sizeof *g->segment);
    if (!g->y || !g->segment)
        return av_error_set(err, "out of memory");
    return av_grid_kinematics(lib, clip, opt, g->n, g->y, g->segment, err);
}

static int build_grids(av_corpus *c, const av_pair *pairs, av_syllable *const *syl,
                       const av_corpus_options *opt, av_error *err)
{
    for (int i = 0; i < c->npairs; i++) {
        av_corpus_pair *p = &c->pairs[i];
        if (!pairs[i].audio) {
            if (motion_grid(&p->grid, &c->lib, i, &c->grid, err) != 0)
                return av_error_prefix(err, "%s", pairs[i].motion);
            p->ntrain = p->grid.n; /* all of it trains the HMM; nothing to evaluate on */
            continue;
        }
        if (av_grid_build(&p->grid, &c->lib, i, syl[i], p->nsyllables, p->audio_seconds,
                          c->grid.silence_db, &c->grid, err) != 0)
            return av_error_prefix(err, "%s + %s", pairs[i].motion, pairs[i].audio);
        p->ntrain = av_corpus_split(p->grid.n, opt->holdout);
    }
    return 0;
}

int av_corpus_load(av_corpus *c, const av_pair *pairs, int npairs,
                   const av_corpus_options *opt, av_corpus_progress_fn progress, void *ud,
                   av_error *err)
{
    memset(c, 0, sizeof *c);
    if (check_inputs(pairs, npairs, opt, err) != 0)
        return -1;
    if (read_motion(c, pairs, npairs, opt, progress, ud, err) != 0)
        return -1;
    c->npairs = npairs;
    c->holdout = opt->holdout;
    c->pairs = calloc((size_t)npairs, sizeof *c->pairs);
    av_syllable **syl = calloc((size_t)npairs, sizeof *syl);
    int rc = c->pairs && syl ? 0 : av_error_set(err, "corpus: out of memory");
    for (int i = 0; i < npairs && rc == 0; i++) {
        av_corpus_pair *p = &c->pairs[i];
        const av_clip *clip = &c->lib.clips[i];
        p->motion_seconds = clip->nframes * clip->frame_time;
        if (!pairs[i].audio) {
            p->audio_seconds = NAN;
            continue;
        }
        rc = av_corpus_syllables(pairs[i].audio, &opt->prosody, &syl[i], &p->nsyllables,
                                 &p->audio_seconds, err);
        if (rc == 0)
            rc = check_durations(p, &pairs[i], opt->mismatch_fraction, err);
        if (rc == 0) {
            /* The split as the grid will make it, for the silence level. */
            int nm = av_grid_steps(p->motion_seconds, opt->grid.dt);
            int na = av_grid_steps(p->audio_seconds, opt->grid.dt);
            p->ntrain = av_corpus_split(nm < na ? nm : na, opt->holdout);
        }
        if (progress)
            progress(ud, "reading audio", i + 1, npairs, pairs[i].audio);
    }
    if (rc == 0)
        rc = resolve_silence(c, syl, opt, err);
    if (rc == 0)
        rc = build_grids(c, pairs, syl, opt, err);
    for (int i = 0; syl && i < npairs; i++)
        free(syl[i]);
    free(syl);
    if (rc != 0)
        av_corpus_free(c);
    return rc;
}

void av_corpus_free(av_corpus *c)
{
    for (int i = 0; c->pairs && i < c->npairs; i++)
        av_grid_free(&c->pairs[i].grid);
    free(c->pairs);
    av_library_free(&c->lib);
    memset(c, 0, sizeof *c);
}

/* ==== Views ==== */

static av_train_seq part(const av_grid *g, int from, int to)
{
    av_train_seq s = {to - from, g->x ? g->x + (size_t)from * AV_NX : NULL,
                      g->y + (size_t)from * AV_NPARAMS};
    return s;
}

int av_corpus_train_seqs(const av_corpus *c, av_train_seq *seqs)
{
    int k = 0;
    for (int i = 0; i < c->npairs; i++)
        if (c->pairs[i].ntrain > 0)
            seqs[k++] = part(&c->pairs[i].grid, 0, c->pairs[i].ntrain);
    return k;
}

int av_corpus_heldout_seqs(const av_corpus *c, av_train_seq *seqs)
{
    int k = 0;
    for (int i = 0; i < c->npairs; i++)
        if (c->pairs[i].grid.x && c->pairs[i].ntrain < c->pairs[i].grid.n)
            seqs[k++] = part(&c->pairs[i].grid, c->pairs[i].ntrain, c->pairs[i].grid.n);
    return k;
}

/* ==== Manifest ==== */

static char *resolve(const char *dir, const char *rel)
{
    if (rel[0] == '/' || !dir)
        return strdup(rel);
    return av_path_join(dir, rel);
}

static int manifest_number(json_t *root, const char *key, const char *path, double *out,
                           av_error *err)
{
    json_t *v = json_object_get(root, key);
    if (!v)
        return 0;
    if (!json_is_number(v))
        return av_error_set(err, "%s: \"%s\" must be a number", path, key);
    *out = json_number_value(v);
    return 0;
}

static int manifest_int(json_t *root, const char *key, const char *path, int *out,
                        av_error *err)
{
    json_t *v = json_object_get(root, key);
    if (!v)
        return 0;
    if (!json_is_integer(v) || json_integer_value(v) < 0 || json_integer_value(v) > 1 << 30)
        return av_error_set(err, "%s: \"%s\" must be a non-negative integer", path, key);
    *out = (int)json_integer_value(v);
    return 0;
}

static int manifest_pairs(av_manifest *m, json_t *arr, const char *dir, const char *path,
                          av_error *err)
{
    if (!json_is_array(arr) || json_array_size(arr) == 0)
        return av_error_set(err, "%s: \"pairs\" must be a non-empty array of {\"motion\": "
                            "..., \"audio\": ...}", path);
    size_t n = json_array_size(arr);
    m->pairs = calloc(n, sizeof *m->pairs);
    if (!m->pairs)
        return av_error_set(err, "%s: out of memory", path);
    for (size_t i = 0; i < n; i++) {
        json_t *e = json_array_get(arr, i);
        const char *mo = json_string_value(json_object_get(e, "motion"));
        const char *au = json_string_value(json_object_get(e, "audio"));
        if (!json_is_object(e) || !mo || !au)
            return av_error_set(err, "%s: pairs[%zu] needs string \"motion\" and \"audio\"",
                                path, i);
        m->npairs = (int)i + 1;
        m->pairs[i].motion = resolve(dir, mo);
        m->pairs[i].audio = resolve(dir, au);
        if (!m->pairs[i].motion || !m->pairs[i].audio)
            return av_error_set(err, "%s: out of memory", path);
    }
    return 0;
}

static char *dir_of(const char *path)
{
    const char *slash = strrchr(path, '/');
    if (!slash)
        return NULL;
    size_t n = slash == path ? 1 : (size_t)(slash - path);
    char *d = malloc(n + 1);
    if (d) {
        memcpy(d, path, n);
        d[n] = '\0';
    }
    return d;
}

int av_manifest_load(av_manifest *m, const char *path, av_error *err)
{
    memset(m, 0, sizeof *m);
    m->holdout = m->step = NAN;
    m->states = m->clusters = m->window = -1;
    m->seed = -1;
    json_error_t je;
    json_t *root = json_load_file(path, 0, &je);
    if (!root)
        return av_error_set(err, "%s:%d: %s", path, je.line, je.text);
    char *dir = dir_of(path);
    int rc = 0;
    if (!json_is_object(root))
        rc = av_error_set(err, "%s: a manifest is a JSON object with \"pairs\"", path);
    if (rc == 0)
        rc = manifest_pairs(m, json_object_get(root, "pairs"), dir, path, err);
    double seed = -1;
    if (rc == 0)
        rc = manifest_number(root, "holdout", path, &m->holdout, err) ||
             manifest_number(root, "step", path, &m->step, err) ||
             manifest_int(root, "states", path, &m->states, err) ||
             manifest_int(root, "clusters", path, &m->clusters, err) ||
             manifest_int(root, "window", path, &m->window, err) ||
             manifest_number(root, "seed", path, &seed, err) ? -1 : 0;
    if (rc == 0 && seed != -1) {
        if (!(seed >= 0 && seed == floor(seed) && seed < 9e15))
            rc = av_error_set(err, "%s: \"seed\" must be a non-negative integer", path);
        m->seed = (long long)seed;
    }
    free(dir);
    json_decref(root);
    if (rc != 0)
        av_manifest_free(m);
    return rc;
}

void av_manifest_free(av_manifest *m)
{
    for (int i = 0; m->pairs && i < m->npairs; i++) {
        free(m->pairs[i].motion);
        free(m->pairs[i].audio);
    }
    free(m->pairs);
    memset(m, 0, sizeof *m);
}
