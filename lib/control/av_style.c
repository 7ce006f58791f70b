/* av_style: fitting tones from styled motion, tone files, toned states
 * (see av_style.h). */
#include "av_style.h"
#include "av_fileio.h"
#include "av_linalg.h"

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define D AV_NPARAMS
#define RIDGE 1e-4

/* ==== Gaussians ==== */

int av_style_gaussian(const double *rows, const double *weight, int n, double *mu,
                      double *chol, av_error *err)
{
    double wsum = 0;
    memset(mu, 0, D * sizeof *mu);
    for (int r = 0; r < n; r++) {
        wsum += weight[r];
        for (int p = 0; p < D; p++)
            mu[p] += weight[r] * rows[r * D + p];
    }
    if (n < D + 1 || !(wsum > 0))
        return av_error_set(err, "%d segments are too few to fit a %d-D Gaussian", n, D);
    for (int p = 0; p < D; p++)
        mu[p] /= wsum;
    memset(chol, 0, D * D * sizeof *chol);
    for (int r = 0; r < n; r++)
        for (int p = 0; p < D; p++)
            for (int q = 0; q < D; q++)
                chol[p * D + q] += weight[r] * (rows[r * D + p] - mu[p]) *
                                   (rows[r * D + q] - mu[q]) / wsum;
    double tr = 0;
    for (int p = 0; p < D; p++)
        tr += chol[p * D + p];
    for (int p = 0; p < D; p++)
        chol[p * D + p] += RIDGE * tr / D + 1e-9;
    if (av_chol(chol, D) != 0)
        return av_error_set(err, "covariance of %d segments is not positive definite", n);
    return 0;
}

/* ==== Which file is which style ==== */

static const char *const ALIASES[][2] = {
    {"exhausted", "tired"}, {"elderly", "old"}, {"masculinity", "masculine"},
};

/* DATASET_CONTENT_STYLE_NNN.bvh → dataset and (canonical) style; 0 if the
 * name does not have that shape. */
static int parse_name(const char *path, char *dataset, char *style, size_t cap)
{
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    char tok[4][64];
    int n = 0;
    for (const char *p = base; n < 4;) {
        size_t len = strcspn(p, "_.");
        snprintf(tok[n++], sizeof tok[0], "%.*s", (int)(len < 63 ? len : 63), p);
        if (p[len] != '_')
            break;
        p += len + 1;
    }
    if (n < 4)
        return 0;
    snprintf(dataset, cap, "%s", tok[0]);
    snprintf(style, cap, "%s", tok[2]);
    for (size_t a = 0; a < sizeof ALIASES / sizeof ALIASES[0]; a++)
        if (strcmp(style, ALIASES[a][0]) == 0)
            snprintf(style, cap, "%s", ALIASES[a][1]);
    return 1;
}

typedef struct group {
    char dataset[64], style[64];
    char **files;
    int nfiles;
    double *rows, *weight; /* raw parameters and frame counts of its segments */
    int nrows;
} group;

typedef struct fit_ctx {
    group *g;
    int ng;
    const av_norm *norm;
    av_style_progress_fn progress;
    void *ud;
} fit_ctx;

static group *find_group(fit_ctx *f, const char *dataset, const char *style)
{
    for (int i = 0; i < f->ng; i++)
        if (!strcmp(f->g[i].dataset, dataset) && !strcmp(f->g[i].style, style))
            return &f->g[i];
    return NULL;
}

static int group_files(fit_ctx *f, char **paths, int n, av_error *err)
{
    f->g = calloc((size_t)(n ? n : 1), sizeof *f->g);
    if (!f->g)
        return av_error_set(err, "out of memory");
    for (int i = 0; i < n; i++) {
        char ds[64], st[64];
        if (!parse_name(paths[i], ds, st, sizeof ds))
            continue;
        group *g = find_group(f, ds, st);
        if (!g) {
            g = &f->g[f->ng++];
            snprintf(g->dataset, sizeof g->dataset, "%s", ds);
            snprintf(g->style, sizeof g->style, "%s", st);
            g->files = calloc((size_t)n, sizeof *g->files);
            if (!g->files)
                return av_error_set(err, "out of memory");
        }
        g->files[g->nfiles++] = paths[i];
    }
    return 0;
}

/* Segments of a group's files, measured like the model's corpus. */
static int measure_group(fit_ctx *f, group *g, av_error *err)
{
    if (g->rows)
        return 0;
    if (f->progress) {
        char what[160];
        snprintf(what, sizeof what, "%s %s: %d files", g->dataset, g->style, g->nfiles);
        f->progress(f->ud, what);
    }
    av_library_options opt = {0};
    opt.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
    opt.smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
    opt.norm = f->norm;
    opt.name = g->style;
    av_library lib;
    if (av_library_build((const char *const *)g->files, g->nfiles, &opt, NULL, NULL, &lib, err))
        return av_error_prefix(err, "style '%s' of %s", g->style, g->dataset);
    g->rows = malloc((size_t)lib.nsegments * D * sizeof *g->rows);
    g->weight = malloc((size_t)lib.nsegments * sizeof *g->weight);
    int rc = g->rows && g->weight ? 0 : av_error_set(err, "out of memory");
    for (int a = 0; rc == 0 && a < lib.nsegments; a++) {
        memcpy(g->rows + (size_t)a * D, lib.segments[a].raw, D * sizeof(double));
        g->weight[a] = lib.segments[a].last - lib.segments[a].first + 1;
    }
    g->nrows = rc == 0 ? lib.nsegments : 0;
    av_library_free(&lib);
    return rc;
}

/* Rows of every group of `style` (and, for neutral, of the datasets `like`
 * has the tone in), appended to rows/weight. */
static int gather(fit_ctx *f, const char *style, const char *tone, double **rows,
                  double **weight, int *n, int *files, av_error *err)
{
    for (int i = 0; i < f->ng; i++) {
        group *g = &f->g[i];
        if (strcmp(g->style, style) != 0 || !find_group(f, g->dataset, tone))
            continue;
        if (measure_group(f, g, err) != 0)
            return -1;
        double *r2 = realloc(*rows, (size_t)(*n + g->nrows) * D * sizeof **rows);
        double *w2 = r2 ? realloc(*weight, (size_t)(*n + g->nrows) * sizeof **weight) : NULL;
        if (r2)
            *rows = r2;
        if (!w2)
            return av_error_set(err, "out of memory");
        *weight = w2;
        memcpy(*rows + (size_t)*n * D, g->rows, (size_t)g->nrows * D * sizeof **rows);
        memcpy(*weight + *n, g->weight, (size_t)g->nrows * sizeof **weight);
        *n += g->nrows;
        *files += g->nfiles;
    }
    return 0;
}

static int fit_tone(fit_ctx *f, const char *name, av_tone *t, av_error *err)
{
    memset(t, 0, sizeof *t);
    snprintf(t->name, sizeof t->name, "%s", name);
    double *rows = NULL, *w = NULL, *rows0 = NULL, *w0 = NULL;
    int rc = gather(f, name, name, &rows, &w, &t->segments, &t->files, err);
    if (rc == 0)
        rc = gather(f, "normal", name, &rows0, &w0, &t->neutral_segments, &t->neutral_files, err);
    if (rc == 0 && (t->files == 0 || t->neutral_files == 0))
        rc = av_error_set(err, "tone '%s': no %s files (DATASET_CONTENT_STYLE_NNN.bvh) in "
                          "the style directories", name, t->files ? "\"normal\"" : "such");
    if (rc == 0 && av_style_gaussian(rows, w, t->segments, t->mu, t->chol, err) != 0)
        rc = av_error_prefix(err, "tone '%s'", name);
    if (rc == 0 && av_style_gaussian(rows0, w0, t->neutral_segments, t->mu0, t->chol0, err))
        rc = av_error_prefix(err, "tone '%s', neutral", name);
    free(rows); free(w); free(rows0); free(w0);
    return rc;
}

int av_style_fit(const char *const *dirs, int ndirs, const char *tones, const av_norm *norm,
                 av_style_progress_fn progress, void *ud, av_toneset *out, av_error *err)
{
    memset(out, 0, sizeof *out);
    char **paths = NULL;
    int npaths = 0;
    if (av_collect_motion(dirs, ndirs, &paths, &npaths, err) != 0)
        return -1;
    fit_ctx f = {.norm = norm, .progress = progress, .ud = ud};
    int rc = group_files(&f, paths, npaths, err);
    const char *list = tones ? tones : AV_STYLE_DEFAULT_TONES;
    out->tones = calloc(strlen(list) / 2 + 2, sizeof *out->tones);
    out->h_rest = norm->h_rest;
    if (rc == 0 && !out->tones)
        rc = av_error_set(err, "out of memory");
    for (const char *p = list; rc == 0 && *p;) {
        size_t len = strcspn(p, ",");
        char name[AV_TONE_NAME_MAX];
        snprintf(name, sizeof name, "%.*s", (int)(len < sizeof name ? len : sizeof name - 1), p);
        if (len)
            rc = fit_tone(&f, name, &out->tones[out->n++], err);
        p += len + (p[len] == ',');
    }
    for (int i = 0; i < f.ng; i++) {
        free(f.g[i].files);
        free(f.g[i].rows);
        free(f.g[i].weight);
    }
    free(f.g);
    av_free_paths(paths, npaths);
    if (rc != 0)
        av_toneset_free(out);
    return rc;
}

void av_toneset_free(av_toneset *ts)
{
    free(ts->tones);
    free(ts->provenance);
    memset(ts, 0, sizeof *ts);
}

/* ==== Tone files ==== */

static json_t *reals(const double *v, int n)
{
    json_t *a = json_array();
    for (int i = 0; i < n; i++)
        json_array_append_new(a, json_real(v[i]));
    return a;
}

int av_toneset_save(const av_toneset *ts, const char *path, av_error *err)
{
    json_t *o = json_object(), *arr = json_array();
    json_object_set_new(o, "format", json_string("avatar-tones"));
    json_object_set_new(o, "version", json_integer(1));
    json_object_set_new(o, "h_rest", json_real(ts->h_rest));
    json_object_set_new(o, "provenance", json_string(ts->provenance ? ts->provenance : ""));
    for (int m = 0; m < ts->n; m++) {
        const av_tone *t = &ts->tones[m];
        json_t *j = json_object();
        json_object_set_new(j, "name", json_string(t->name));
        json_object_set_new(j, "files", json_integer(t->files));
        json_object_set_new(j, "segments", json_integer(t->segments));
        json_object_set_new(j, "neutral_files", json_integer(t->neutral_files));
        json_object_set_new(j, "neutral_segments", json_integer(t->neutral_segments));
        json_object_set_new(j, "mu", reals(t->mu, D));
        json_object_set_new(j, "chol", reals(t->chol, D * D));
        json_object_set_new(j, "neutral_mu", reals(t->mu0, D));
        json_object_set_new(j, "neutral_chol", reals(t->chol0, D * D));
        json_array_append_new(arr, j);
    }
    json_object_set_new(o, "tones", arr);
    char *text = json_dumps(o, JSON_INDENT(1) | JSON_REAL_PRECISION(12));
    json_decref(o);
    if (!text)
        return av_error_set(err, "%s: out of memory", path);
    size_t n = strlen(text);
    text[n] = '\n'; /* json_dumps leaves room for the NUL we overwrite */
    int rc = av_file_write_atomic(path, text, n + 1, err);
    free(text);
    return rc;
}

static int read_reals(json_t *a, double *v, int n)
{
    if (!json_is_array(a) || (int)json_array_size(a) != n)
        return -1;
    for (int i = 0; i < n; i++) {
        json_t *x = json_array_get(a, (size_t)i);
        if (!json_is_number(x) || !isfinite(json_number_value(x)))
            return -1;
        v[i] = json_number_value(x);
    }
    return 0;
}

static int read_tone(json_t *j, av_tone *t)
{
    const char *name = json_string_value(json_object_get(j, "name"));
    if (!name || !name[0] || strlen(name) >= sizeof t->name)
        return -1;
    snprintf(t->name, sizeof t->name, "%s", name);
    t->files = (int)json_integer_value(json_object_get(j, "files"));
    t->segments = (int)json_integer_value(json_object_get(j, "segments"));
    t->neutral_files = (int)json_integer_value(json_object_get(j, "neutral_files"));
    t->neutral_segments = (int)json_integer_value(json_object_get(j, "neutral_segments"));
    if (read_reals(json_object_get(j, "mu"), t->mu, D) ||
        read_reals(json_object_get(j, "chol"), t->chol, D * D) ||
        read_reals(json_object_get(j, "neutral_mu"), t->mu0, D) ||
        read_reals(json_object_get(j, "neutral_chol"), t->chol0, D * D))
        return -1;
    for (int p = 0; p < D; p++)
        if (!(t->chol[p * D + p] > 0) || !(t->chol0[p * D + p] > 0))
            return -1;
    return 0;
}

int av_toneset_load(av_toneset *ts, const char *path, av_error *err)
{
    memset(ts, 0, sizeof *ts);
    json_error_t je;
    json_t *o = json_load_file(path, 0, &je);
    if (!o)
        return av_error_set(err, "%s:%d: %s", path, je.line, je.text);
    json_t *arr = json_object_get(o, "tones");
    const char *fmt = json_string_value(json_object_get(o, "format"));
    int rc = 0;
    if (!fmt || strcmp(fmt, "avatar-tones") != 0 || !json_is_array(arr))
        rc = av_error_set(err, "%s: not a tone file (format \"avatar-tones\")", path);
    else if (json_integer_value(json_object_get(o, "version")) != 1)
        rc = av_error_set(err, "%s: tone file version %lld; this build reads version 1", path,
                          (long long)json_integer_value(json_object_get(o, "version")));
    if (rc == 0) {
        ts->n = (int)json_array_size(arr);
        ts->tones = calloc((size_t)(ts->n ? ts->n : 1), sizeof *ts->tones);
        ts->h_rest = json_number_value(json_object_get(o, "h_rest"));
        const char *prov = json_string_value(json_object_get(o, "provenance"));
        ts->provenance = strdup(prov ? prov : "");
        if (!ts->tones || !ts->provenance)
            rc = av_error_set(err, "%s: out of memory", path);
    }
    for (int m = 0; rc == 0 && m < ts->n; m++)
        if (read_tone(json_array_get(arr, (size_t)m), &ts->tones[m]) != 0)
            rc = av_error_set(err, "%s: tone %d: missing or bad name, mu or chol", path, m);
    json_decref(o);
    if (rc != 0)
        av_toneset_free(ts);
    return rc;
}

/* ==== Toned states ==== */

void av_style_affine(const av_tone *t, const av_norm *norm, double *A, double *b)
{
    /* Raw space: x' = μ_m + M (x − μ_0), M = L_m L_0⁻¹ (row p of M solves
     * m_p L_0 = row p of L_m). With y = W x + B: A = W M W⁻¹,
     * b = W μ_m + B − W M (μ_0 + W⁻¹ B). */
    double M[D * D];
    for (int p = 0; p < D; p++) {
        double row[D];
        memcpy(row, t->chol + p * D, sizeof row);
        av_solve_lower_t(t->chol0, D, row, M + p * D);
    }
    double shift[D];
    for (int q = 0; q < D; q++)
        shift[q] = t->mu0[q] + norm->B[q] / norm->W[q];
    for (int p = 0; p < D; p++) {
        double s = 0;
        for (int q = 0; q < D; q++) {
            A[p * D + q] = norm->W[p] * M[p * D + q] / norm->W[q];
            s += M[p * D + q] * shift[q];
        }
        b[p] = norm->W[p] * (t->mu[p] - s) + norm->B[p];
    }
}

void av_style_states(const av_tone *t, const av_norm *norm, const av_states *st,
                     double *out_mu, double *out_cov, av_states *out)
{
    double A[D * D], b[D];
    av_style_affine(t, norm, A, b);
    for (int i = 0; i < st->K; i++) {
        const double *mu = st->mu + (size_t)i * D, *cov = st->cov + (size_t)i * D * D;
        double *m2 = out_mu + (size_t)i * D, *c2 = out_cov + (size_t)i * D * D, AS[D * D];
        for (int p = 0; p < D; p++) {
            m2[p] = b[p];
            for (int q = 0; q < D; q++) {
                m2[p] += A[p * D + q] * mu[q];
                double s = 0;
                for (int r = 0; r < D; r++)
                    s += A[p * D + r] * cov[r * D + q];
                AS[p * D + q] = s;
            }
        }
        for (int p = 0; p < D; p++)
            for (int q = 0; q < D; q++) {
                double s = 0;
                for (int r = 0; r < D; r++)
                    s += AS[p * D + r] * A[q * D + r];
                c2[p * D + q] = s;
            }
        for (int p = 0; p < D; p++) /* exact symmetry for the Cholesky in av_delta */
            for (int q = 0; q < p; q++)
                c2[p * D + q] = c2[q * D + p] = 0.5 * (c2[p * D + q] + c2[q * D + p]);
    }
    *out = (av_states){st->K, st->dim, out_mu, out_cov, st->T};
}
