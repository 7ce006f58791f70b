/* av_controller: building, saving and loading controllers (see av_controller.h). */
#include "av_controller.h"
#include "av_binfile.h"
#include "av_fileio.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define KIND_CONTROLLER AV_FOURCC('C', 'T', 'R', 'L')
#define SEC_META AV_FOURCC('M', 'E', 'T', 'A')
#define SEC_SEGS AV_FOURCC('S', 'E', 'G', 'S')
#define SEC_DELTA AV_FOURCC('D', 'E', 'L', 'T')
#define SEC_VALUES AV_FOURCC('V', 'A', 'L', 'U')
#define SEC_CANDS AV_FOURCC('C', 'A', 'N', 'D')
#define SEC_TONES AV_FOURCC('T', 'O', 'N', 'E')
#define SEC_GESTURES AV_FOURCC('G', 'E', 'S', 'T')
#define E AV_MAX_ENDPOINTS

/* ==== Build ==== */

/* The segments' parameters as the model sees them: the library's raw
 * parameters under the model's W, B (any library works with any model; one
 * built with --normalise-from MODEL gives the very values it stored). */
static void model_params(const av_library *lib, const av_norm *model_norm, double *y)
{
    for (int a = 0; a < lib->nsegments; a++) {
        if (model_norm)
            av_norm_apply(model_norm, lib->segments[a].raw, y + (size_t)a * AV_NPARAMS);
        else
            memcpy(y + (size_t)a * AV_NPARAMS, lib->segments[a].param, sizeof lib->segments[a].param);
    }
}

int av_controller_build(av_controller *ctl, const av_library *lib, const char *library_path,
                        const char *library_hash, const av_norm *model_norm,
                        const av_states *st, const char *model_hash,
                        const av_succ_params *succ, const av_mdp_params *mdp,
                        av_mdp_progress_fn progress, void *ud, av_error *err)
{
    memset(ctl, 0, sizeof *ctl);
    if (st->dim != AV_NPARAMS)
        return av_error_set(err, "the model's states are %d-dimensional, the library's "
                            "parameters %d-dimensional", st->dim, AV_NPARAMS);
    av_succ_params sdef = AV_SUCC_DEFAULTS;
    av_mdp_params mdef = AV_MDP_DEFAULTS;
    ctl->succ = succ ? *succ : sdef;
    ctl->mdp = mdp ? *mdp : mdef;
    ctl->N = lib->nsegments;
    ctl->K = st->K;
    ctl->library_path = strdup(library_path ? library_path : "");
    ctl->library_name = strdup(lib->name);
    snprintf(ctl->library_hash, sizeof ctl->library_hash, "%s", library_hash ? library_hash : "");
    snprintf(ctl->model_hash, sizeof ctl->model_hash, "%s", model_hash ? model_hash : "");
    double *y = malloc((size_t)ctl->N * AV_NPARAMS * sizeof *y);
    ctl->delta = malloc((size_t)ctl->N * ctl->K * sizeof *ctl->delta);
    if (!y || !ctl->delta || !ctl->library_path || !ctl->library_name) {
        free(y);
        av_controller_free(ctl);
        return av_error_set(err, "out of memory");
    }
    model_params(lib, model_norm, y);
    int rc = av_delta_compute(st, y, ctl->N, AV_DELTA_POINTS, ctl->delta, err);
    free(y);
    av_succ s;
    if (rc == 0)
        rc = av_succ_init(&s, lib, &ctl->succ, err);
    if (rc == 0) {
        rc = av_mdp_solve(&s, st, ctl->delta, &ctl->mdp, progress, ud, &ctl->policy, err);
        av_succ_free(&s);
    }
    if (rc != 0)
        av_controller_free(ctl);
    return rc;
}

/* ==== Gestures and tones ==== */

int av_controller_add_gestures(av_controller *ctl, const av_library *lib, const char *list,
                               const int *stroke_frame, double window_fraction,
                               av_error *err)
{
    if (lib->nsegments != ctl->N)
        return av_error_set(err, "library '%s' has %d segments, the controller %d", lib->name,
                            lib->nsegments, ctl->N);
    char (*names)[AV_SEM_NAME_MAX] = NULL;
    int n = 0;
    if (av_sem_parse_list(lib, list, &names, &n, err) != 0)
        return -1;
    av_succ s;
    int rc = av_succ_init(&s, lib, &ctl->succ, err);
    if (rc == 0) {
        av_semantic sem;
        rc = av_semantic_build(&sem, &s, names, n, stroke_frame, window_fraction, err);
        av_succ_free(&s);
        if (rc == 0) {
            av_semantic_free(&ctl->sem);
            ctl->sem = sem;
        }
    }
    free(names);
    return rc;
}

int av_controller_add_tones(av_controller *ctl, const av_library *lib, const av_states *st,
                            const av_norm *model_norm, const av_toneset *ts,
                            av_mdp_progress_fn progress, void *ud, av_error *err)
{
    int N = ctl->N, K = ctl->K, M = ts->n;
    if (ctl->ntones)
        return av_error_set(err, "the controller has tones already");
    if (M == 0)
        return 0;
    av_policy *tables = calloc((size_t)M + 1, sizeof *tables);
    double *mu = malloc((size_t)K * st->dim * sizeof *mu);
    double *cov = malloc((size_t)K * st->dim * st->dim * sizeof *cov);
    double *y = malloc((size_t)N * AV_NPARAMS * sizeof *y);
    ctl->tone_delta = malloc((size_t)M * N * K * sizeof *ctl->tone_delta);
    ctl->tone_names = calloc((size_t)M, sizeof *ctl->tone_names);
    av_succ s;
    int rc = tables && mu && cov && y && ctl->tone_delta && ctl->tone_names
                 ? 0 : av_error_set(err, "out of memory");
    if (rc == 0)
        rc = av_succ_init(&s, lib, &ctl->succ, err);
    int solved = 0;
    if (rc == 0) {
        model_params(lib, model_norm, y);
        tables[0] = ctl->policy;
        for (int m = 0; rc == 0 && m < M; m++) {
            av_states toned;
            av_style_states(&ts->tones[m], model_norm, st, mu, cov, &toned);
            double *dm = ctl->tone_delta + (size_t)m * N * K;
            rc = av_delta_compute(&toned, y, N, AV_DELTA_POINTS, dm, err);
            if (rc == 0)
                rc = av_mdp_solve(&s, st, dm, &ctl->mdp, progress, ud, &tables[m + 1], err);
            if (rc != 0)
                av_error_prefix(err, "tone '%s'", ts->tones[m].name);
            else
                solved++;
        }
        av_succ_free(&s);
    }
    if (rc == 0) {
        rc = av_policy_merge(tables, M + 1, &ctl->policy, err);
        for (int m = 0; m < M; m++)
            snprintf(ctl->tone_names[m], AV_TONE_NAME_MAX, "%s", ts->tones[m].name);
        ctl->ntones = rc == 0 ? M : 0;
    } else {
        for (int m = 1; m <= solved; m++)
            av_policy_free(&tables[m]);
    }
    if (rc != 0) { /* on a failed merge the neutral policy is gone too */
        free(ctl->tone_delta);
        free(ctl->tone_names);
        ctl->tone_delta = NULL;
        ctl->tone_names = NULL;
    }
    free(tables); free(mu); free(cov); free(y);
    return rc;
}

int av_controller_tone_count(const av_controller *ctl) { return ctl->ntones; }

const char *av_controller_tone_name(const av_controller *ctl, int m)
{
    return m >= 0 && m < ctl->ntones ? ctl->tone_names[m] : NULL;
}

int av_controller_tone_find(const av_controller *ctl, const char *name)
{
    for (int m = 0; m < ctl->ntones; m++)
        if (strcmp(ctl->tone_names[m], name) == 0)
            return m;
    return -1;
}

int av_controller_gesture_count(const av_controller *ctl) { return ctl->sem.ngestures; }

const char *av_controller_gesture_name(const av_controller *ctl, int g)
{
    return g >= 0 && g < ctl->sem.ngestures ? ctl->sem.names[g] : NULL;
}

int av_controller_gesture_find(const av_controller *ctl, const char *name)
{
    for (int g = 0; g < ctl->sem.ngestures; g++)
        if (strcmp(ctl->sem.names[g], name) == 0)
            return g;
    return -1;
}

/* ==== The records (one table each, for saving and loading) ==== */

static const av_bf_field meta_fields[] = {
    AV_BF_ONE(av_controller, library_path, AV_BF_STR),
    AV_BF_ONE(av_controller, library_name, AV_BF_STR),
    AV_BF_STRBUF(av_controller, library_hash),
    AV_BF_STRBUF(av_controller, model_hash),
    AV_BF_ONE(av_controller, succ.w_length, AV_BF_F64),
    AV_BF_ONE(av_controller, succ.w_pose, AV_BF_F64),
    AV_BF_ONE(av_controller, succ.w_signature, AV_BF_F64),
    AV_BF_ONE(av_controller, succ.interrupt_penalty, AV_BF_F64),
    AV_BF_ONE(av_controller, succ.missing_neighbour, AV_BF_F64),
    AV_BF_ONE(av_controller, mdp.eta, AV_BF_F64),
    AV_BF_ONE(av_controller, mdp.step_s, AV_BF_F64),
    AV_BF_ONE(av_controller, mdp.tolerance, AV_BF_F64),
    AV_BF_ONE(av_controller, N, AV_BF_I32),
    AV_BF_ONE(av_controller, K, AV_BF_I32),
    AV_BF_ONE(av_controller, policy.sweeps, AV_BF_I32),
    AV_BF_ONE(av_controller, policy.residual, AV_BF_F64),
    AV_BF_ONE(av_controller, policy.seconds, AV_BF_F64),
    AV_BF_ONE(av_controller, policy.entries_before, AV_BF_LONG_F64),
    AV_BF_ONE(av_controller, policy.entries_after, AV_BF_LONG_F64),
};

/* TONE: the count, a name per tone (a row), then every tone's δ. */
static const av_bf_field tone_name_fields[] = {
    AV_BF_STRCOLUMN(av_controller, tone_names, AV_TONE_NAME_MAX),
};
static size_t tone_cells(const void *c)
{
    const av_controller *ctl = c;
    return (size_t)ctl->ntones * (size_t)ctl->N * (size_t)ctl->K;
}
static const av_bf_field tone_delta_fields[] = {
    AV_BF_ARRAY(av_controller, tone_delta, AV_BF_F64, tone_cells),
};

/* SEGS: end points per segment (a row per segment), then per (segment, end
 * point) row its frame and sub-segment length. */
static const av_bf_field nend_fields[] = {AV_BF_COLUMN_OF(av_policy, nend, AV_BF_I32)};
static const av_bf_field endpoint_fields[] = {
    AV_BF_COLUMN_OF(av_policy, end_frame, AV_BF_I32),
    AV_BF_COLUMN_OF(av_policy, ell, AV_BF_I32),
};

static size_t delta_cells(const void *c)
{
    return (size_t)((const av_controller *)c)->N * (size_t)((const av_controller *)c)->K;
}
static const av_bf_field delta_fields[] = {
    AV_BF_ARRAY(av_controller, delta, AV_BF_F64, delta_cells),
};

static size_t policy_rows(const av_policy *p) { return (size_t)p->N * E; }
static size_t u_cells(const void *v)
{
    const av_policy *p = v;
    return (size_t)p->ntables * (size_t)p->N * (size_t)p->K;
}
static size_t cont_cells(const void *v)
{
    const av_policy *p = v;
    return (size_t)p->ntables * policy_rows(p) * (size_t)p->K;
}
static size_t cont_rows(const void *v) { return policy_rows(v); }
static const av_bf_field value_fields[] = {
    AV_BF_ARRAY(av_policy, U, AV_BF_F32, u_cells),
    AV_BF_ARRAY(av_policy, cont, AV_BF_F32, cont_cells),
    AV_BF_ARRAY(av_policy, cont_ok, AV_BF_BYTE, cont_rows),
};

/* CAND: the total, the offset of each row (rows + 1), each candidate. */
static const av_bf_field row_start_fields[] = {
    AV_BF_COLUMN_OF(av_policy, row_start, AV_BF_I64_U32),
};
static const av_bf_field cand_fields[] = {
    AV_BF_COLUMN_OF(av_policy, cand, AV_BF_I32),
    AV_BF_COLUMN_OF(av_policy, cand_S, AV_BF_F32),
};

/* GEST: the counts, a name per gesture, where each gesture's instances
 * start (gestures + 1), the instances, the entry table (rows × instances). */
static const av_bf_field gesture_head_fields[] = {
    AV_BF_ONE(av_semantic, ngestures, AV_BF_I32),
    AV_BF_ONE(av_semantic, ninst, AV_BF_I32),
    AV_BF_ONE(av_semantic, nrows, AV_BF_I32),
    AV_BF_ONE(av_semantic, window_fraction, AV_BF_F64),
};
static const av_bf_field gesture_name_fields[] = {
    AV_BF_STRCOLUMN(av_semantic, names, AV_SEM_NAME_MAX),
};
static const av_bf_field inst_start_fields[] = {
    AV_BF_COLUMN_OF(av_semantic, inst_start, AV_BF_I32),
};
static const av_bf_field instance_fields[] = {
    AV_BF_ONE(av_sem_instance, gesture, AV_BF_I32),
    AV_BF_ONE(av_sem_instance, clip, AV_BF_I32),
    AV_BF_ONE(av_sem_instance, stroke_frame, AV_BF_I32),
    AV_BF_ONE(av_sem_instance, stroke_segment, AV_BF_I32),
    AV_BF_ONE(av_sem_instance, window_first, AV_BF_I32),
};
static const av_bf_field entry_fields[] = {
    AV_BF_COLUMN_OF(av_semantic, entry_frame, AV_BF_I32),
    AV_BF_COLUMN_OF(av_semantic, entry_S, AV_BF_F32),
};

#define PUT_ROW(w, table, rec, row) av_bfw_record(w, table, AV_BF_NFIELDS(table), rec, row)
#define GET_ROW(c, table, rec, row) \
    av_bfc_record(c, table, AV_BF_NFIELDS(table), rec, row, 0, NULL)
#define BYTES(table, rec) av_bf_record_bytes(table, AV_BF_NFIELDS(table), rec)

/* ==== Save ==== */

static void write_gestures(av_bfw *w, const av_semantic *sem)
{
    av_bfw_section(w, SEC_GESTURES);
    PUT_ROW(w, gesture_head_fields, sem, 0);
    for (int g = 0; g < sem->ngestures; g++)
        PUT_ROW(w, gesture_name_fields, sem, g);
    for (int g = 0; g <= sem->ngestures; g++)
        PUT_ROW(w, inst_start_fields, sem, g);
    for (int q = 0; q < sem->ninst; q++)
        PUT_ROW(w, instance_fields, &sem->inst[q], 0);
    size_t cells = (size_t)sem->nrows * sem->ninst;
    for (size_t q = 0; q < cells; q++)
        PUT_ROW(w, entry_fields, sem, q);
}

int av_controller_save(const av_controller *ctl, const char *path, av_error *err)
{
    const av_policy *p = &ctl->policy;
    int R = ctl->N * E;
    av_bfw w;
    av_bfw_init(&w, KIND_CONTROLLER, AV_CONTROLLER_VERSION);
    av_bfw_section(&w, SEC_META);
    PUT_ROW(&w, meta_fields, ctl, 0);
    av_bfw_section(&w, SEC_TONES);
    av_bfw_i32(&w, ctl->ntones);
    for (int m = 0; m < ctl->ntones; m++)
        PUT_ROW(&w, tone_name_fields, ctl, m);
    PUT_ROW(&w, tone_delta_fields, ctl, 0);
    av_bfw_section(&w, SEC_SEGS);
    for (int a = 0; a < ctl->N; a++)
        PUT_ROW(&w, nend_fields, p, a);
    for (int r = 0; r < R; r++)
        PUT_ROW(&w, endpoint_fields, p, r);
    av_bfw_section(&w, SEC_DELTA);
    PUT_ROW(&w, delta_fields, ctl, 0);
    av_bfw_section(&w, SEC_VALUES);
    PUT_ROW(&w, value_fields, p, 0);
    av_bfw_section(&w, SEC_CANDS);
    av_bfw_u32(&w, (uint32_t)p->row_start[R]);
    for (int r = 0; r <= R; r++)
        PUT_ROW(&w, row_start_fields, p, r);
    for (int64_t c = 0; c < p->row_start[R]; c++)
        PUT_ROW(&w, cand_fields, p, (size_t)c);
    write_gestures(&w, &ctl->sem);
    return av_bfw_commit(&w, path, err);
}

/* ==== Load ==== */

static int read_meta(av_bfcur *c, av_controller *ctl)
{
    int rc = GET_ROW(c, meta_fields, ctl, 0);
    av_policy *p = &ctl->policy;
    p->N = ctl->N;
    p->K = ctl->K;
    return (rc != 0 || ctl->N < 1 || ctl->K < 1 || ctl->K > 64 || ctl->N > 10000000) ? -1 : 0;
}

static int read_tones(const av_bfr *r, av_controller *ctl, av_error *err)
{
    av_bfcur c;
    if (av_bfr_section(r, SEC_TONES, &c, err) != 0)
        return -1;
    int M = av_bfc_i32(&c);
    if (c.bad || M < 0 || M > 1000)
        return av_error_set(err, "%s: corrupted controller: bad tone count", r->path);
    ctl->ntones = M;
    ctl->policy.ntables = M + 1;
    ctl->tone_names = calloc((size_t)(M ? M : 1), sizeof *ctl->tone_names);
    ctl->tone_delta = malloc((size_t)(M ? M : 1) * ctl->N * ctl->K * sizeof *ctl->tone_delta);
    if (!ctl->tone_names || !ctl->tone_delta)
        return av_error_set(err, "%s: out of memory", r->path);
    for (int m = 0; m < M; m++)
        if (GET_ROW(&c, tone_name_fields, ctl, m) != 0)
            return av_error_set(err, "%s: corrupted controller: bad tone name", r->path);
    if ((size_t)(c.end - c.p) != BYTES(tone_delta_fields, ctl))
        return av_error_set(err, "%s: corrupted controller: tone δ table has the wrong size",
                            r->path);
    GET_ROW(&c, tone_delta_fields, ctl, 0);
    return 0;
}

static int read_gestures(const av_bfr *r, av_controller *ctl, av_error *err)
{
    av_semantic *sem = &ctl->sem;
    av_bfcur c;
    if (av_bfr_section(r, SEC_GESTURES, &c, err) != 0)
        return -1;
    int rc = GET_ROW(&c, gesture_head_fields, sem, 0);
    if (rc != 0 || sem->ngestures < 0 || sem->ninst < 0 || sem->ngestures > 100000 ||
        sem->ninst > 100000 || (sem->ngestures && sem->nrows != ctl->N * E))
        return av_error_set(err, "%s: corrupted controller: bad gesture counts", r->path);
    size_t cells = (size_t)sem->nrows * sem->ninst;
    sem->names = calloc((size_t)sem->ngestures + 1, sizeof *sem->names);
    sem->inst_start = malloc(((size_t)sem->ngestures + 1) * sizeof *sem->inst_start);
    sem->inst = malloc(((size_t)sem->ninst + 1) * sizeof *sem->inst);
    sem->entry_frame = malloc((cells + 1) * sizeof *sem->entry_frame);
    sem->entry_S = malloc((cells + 1) * sizeof *sem->entry_S);
    if (!sem->names || !sem->inst_start || !sem->inst || !sem->entry_frame || !sem->entry_S)
        return av_error_set(err, "%s: out of memory", r->path);
    for (int g = 0; g < sem->ngestures; g++)
        if (GET_ROW(&c, gesture_name_fields, sem, g) != 0 || !sem->names[g][0])
            return av_error_set(err, "%s: corrupted controller: bad gesture name", r->path);
    for (int g = 0; g <= sem->ngestures; g++) {
        GET_ROW(&c, inst_start_fields, sem, g);
        if (sem->inst_start[g] < (g ? sem->inst_start[g - 1] : 0) ||
            sem->inst_start[g] > sem->ninst)
            return av_error_set(err, "%s: corrupted controller: gesture instances out of order",
                                r->path);
    }
    if ((size_t)(c.end - c.p) !=
        BYTES(instance_fields, NULL) * (size_t)sem->ninst + BYTES(entry_fields, NULL) * cells)
        return av_error_set(err, "%s: corrupted controller: gesture table has the wrong size",
                            r->path);
    for (int q = 0; q < sem->ninst; q++) {
        av_sem_instance *in = &sem->inst[q];
        GET_ROW(&c, instance_fields, in, 0);
        if (in->gesture < 0 || in->gesture >= sem->ngestures || in->clip < 0 ||
            in->stroke_segment < 0 || in->stroke_segment >= ctl->N ||
            in->window_first > in->stroke_frame || in->window_first < 0)
            return av_error_set(err, "%s: corrupted controller: gesture instance %d out of "
                                "range", r->path, q);
    }
    for (size_t q = 0; q < cells; q++) {
        GET_ROW(&c, entry_fields, sem, q);
        const av_sem_instance *in = &sem->inst[q % (size_t)sem->ninst];
        if (sem->entry_frame[q] < in->window_first || sem->entry_frame[q] > in->stroke_frame)
            return av_error_set(err, "%s: corrupted controller: entry frame out of its "
                                "window", r->path);
    }
    return 0;
}

static int read_tables(const av_bfr *r, av_controller *ctl, av_error *err)
{
    av_policy *p = &ctl->policy;
    size_t N = (size_t)ctl->N, K = (size_t)ctl->K, R = N * E, nt = (size_t)p->ntables;
    av_bfcur c;
    if (av_bfr_section(r, SEC_SEGS, &c, err) != 0)
        return -1;
    if ((size_t)(c.end - c.p) != BYTES(nend_fields, NULL) * N + BYTES(endpoint_fields, NULL) * R)
        return av_error_set(err, "%s: corrupted controller: segment table has the wrong size",
                            r->path);
    p->nend = malloc(N * sizeof *p->nend);
    p->end_frame = malloc(R * sizeof *p->end_frame);
    p->ell = malloc(R * sizeof *p->ell);
    ctl->delta = malloc(N * K * sizeof *ctl->delta);
    p->U = malloc(nt * N * K * sizeof *p->U);
    p->cont = malloc(nt * R * K * sizeof *p->cont);
    p->cont_ok = malloc(R);
    p->row_start = malloc((R + 1) * sizeof *p->row_start);
    if (!p->nend || !p->end_frame || !p->ell || !ctl->delta || !p->U || !p->cont ||
        !p->cont_ok || !p->row_start)
        return av_error_set(err, "%s: out of memory", r->path);
    for (size_t a = 0; a < N; a++) {
        GET_ROW(&c, nend_fields, p, a);
        if (p->nend[a] < 1 || p->nend[a] > E)
            return av_error_set(err, "%s: corrupted controller: segment %zu has %d end points",
                                r->path, a, p->nend[a]);
    }
    for (size_t q = 0; q < R; q++)
        GET_ROW(&c, endpoint_fields, p, q);
    if (av_bfr_section(r, SEC_DELTA, &c, err) != 0)
        return -1;
    if ((size_t)(c.end - c.p) != BYTES(delta_fields, ctl))
        return av_error_set(err, "%s: corrupted controller: δ table has the wrong size", r->path);
    GET_ROW(&c, delta_fields, ctl, 0);
    if (av_bfr_section(r, SEC_VALUES, &c, err) != 0)
        return -1;
    if ((size_t)(c.end - c.p) != BYTES(value_fields, p))
        return av_error_set(err, "%s: corrupted controller: value table has the wrong size",
                            r->path);
    GET_ROW(&c, value_fields, p, 0);
    if (av_bfr_section(r, SEC_CANDS, &c, err) != 0)
        return -1;
    size_t per_cand = BYTES(cand_fields, NULL);
    uint32_t total = av_bfc_count(&c, per_cand);
    if (c.bad ||
        (size_t)(c.end - c.p) != BYTES(row_start_fields, NULL) * (R + 1) + per_cand * total)
        return av_error_set(err, "%s: corrupted controller: candidate table has the wrong size",
                            r->path);
    p->cand = malloc((total ? total : 1) * sizeof *p->cand);
    p->cand_S = malloc((total ? total : 1) * sizeof *p->cand_S);
    if (!p->cand || !p->cand_S)
        return av_error_set(err, "%s: out of memory", r->path);
    for (size_t q = 0; q <= R; q++) {
        GET_ROW(&c, row_start_fields, p, q);
        if (p->row_start[q] > total || (q && p->row_start[q] < p->row_start[q - 1]))
            return av_error_set(err, "%s: corrupted controller: candidate offsets out of order",
                                r->path);
    }
    for (uint32_t q = 0; q < total; q++) {
        GET_ROW(&c, cand_fields, p, q);
        if (p->cand[q] < 0 || (size_t)p->cand[q] >= N)
            return av_error_set(err, "%s: corrupted controller: candidate %u out of range",
                                r->path, q);
    }
    return 0;
}

int av_controller_load(av_controller *ctl, const char *path, av_error *err)
{
    memset(ctl, 0, sizeof *ctl);
    av_bfr r;
    if (av_bfr_open(&r, path, KIND_CONTROLLER, AV_CONTROLLER_VERSION, "controller", err) != 0)
        return -1;
    av_bfcur c;
    int rc = av_bfr_section(&r, SEC_META, &c, err);
    if (rc == 0 && read_meta(&c, ctl) != 0)
        rc = av_error_set(err, "%s: corrupted controller: bad metadata", path);
    if (rc == 0)
        rc = read_tones(&r, ctl, err);
    if (rc == 0)
        rc = read_tables(&r, ctl, err);
    if (rc == 0)
        rc = read_gestures(&r, ctl, err);
    av_bfr_close(&r);
    if (rc != 0)
        av_controller_free(ctl);
    return rc;
}

void av_controller_free(av_controller *ctl)
{
    free(ctl->library_path);
    free(ctl->library_name);
    free(ctl->delta);
    free(ctl->tone_names);
    free(ctl->tone_delta);
    av_semantic_free(&ctl->sem);
    av_policy_free(&ctl->policy);
    memset(ctl, 0, sizeof *ctl);
}

/* ==== Checks ==== */

int av_controller_check_model(const av_controller *ctl, const char *model_path, av_error *err)
{
    char h[AV_HASH_HEX];
    if (av_sha256_file(model_path, h, err) != 0)
        return -1;
    if (strcmp(h, ctl->model_hash) != 0)
        return av_error_set(err, "%s: this model (sha256 %.12s…) is not the one the controller "
                            "was built for (sha256 %.12s…); rebuild the controller",
                            model_path, h, ctl->model_hash);
    return 0;
}

int av_controller_check_library(const av_controller *ctl, const char *library_dir, av_error *err)
{
    struct stat st;
    char *file = (stat(library_dir, &st) == 0 && S_ISDIR(st.st_mode))
                     ? av_path_join(library_dir, AV_LIBRARY_FILE) : strdup(library_dir);
    char h[AV_HASH_HEX];
    int rc = file ? av_sha256_file(file, h, err) : av_error_set(err, "out of memory");
    if (rc == 0 && strcmp(h, ctl->library_hash) != 0)
        rc = av_error_set(err, "%s: this library (sha256 %.12s…) is not the one the controller "
                          "was built from (sha256 %.12s…); rebuild the controller", file, h,
                          ctl->library_hash);
    free(file);
    return rc;
}

char *av_controller_library_dir(const av_controller *ctl, const char *ctl_path)
{
    if (ctl->library_path[0] == '/')
        return strdup(ctl->library_path);
    char *dir = strdup(ctl_path);
    char *slash = dir ? strrchr(dir, '/') : NULL;
    char *p;
    if (slash) {
        *slash = '\0';
        p = av_path_join(dir, ctl->library_path);
    } else {
        p = strdup(ctl->library_path);
    }
    free(dir);
    return p;
}
