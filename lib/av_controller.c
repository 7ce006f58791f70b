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
#define E AV_MAX_ENDPOINTS

int av_norm_equal(const av_norm *a, const av_norm *b)
{
    if (fabs(a->h_rest - b->h_rest) > 1e-9 * (1 + fabs(a->h_rest)))
        return 0;
    for (int p = 0; p < AV_NPARAMS; p++)
        if (fabs(a->W[p] - b->W[p]) > 1e-9 * (1 + fabs(a->W[p])) ||
            fabs(a->B[p] - b->B[p]) > 1e-9 * (1 + fabs(a->B[p])))
            return 0;
    return 1;
}

/* ==== Build ==== */

int av_controller_build(av_controller *ctl, const av_library *lib, const char *library_path,
                        const char *library_hash, const av_norm *model_norm,
                        const av_states *st, const char *model_hash,
                        const av_succ_params *succ, const av_mdp_params *mdp,
                        av_mdp_progress_fn progress, void *ud, av_error *err)
{
    memset(ctl, 0, sizeof *ctl);
    if (model_norm && !av_norm_equal(&lib->norm, model_norm))
        return av_error_set(err, "library '%s' was normalised with other W, B than the model's "
                            "corpus; rebuild it with `avatar library build --normalise-from "
                            "MODEL`", lib->name);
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
    for (int a = 0; a < ctl->N; a++)
        memcpy(y + a * AV_NPARAMS, lib->segments[a].param, sizeof lib->segments[a].param);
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

/* ==== Save ==== */

int av_controller_save(const av_controller *ctl, const char *path, av_error *err)
{
    const av_policy *p = &ctl->policy;
    int R = ctl->N * E;
    av_bfw w;
    av_bfw_init(&w, KIND_CONTROLLER, AV_CONTROLLER_VERSION);
    av_bfw_section(&w, SEC_META);
    av_bfw_str(&w, ctl->library_path);
    av_bfw_str(&w, ctl->library_name);
    av_bfw_str(&w, ctl->library_hash);
    av_bfw_str(&w, ctl->model_hash);
    av_bfw_f64(&w, ctl->succ.w_length);
    av_bfw_f64(&w, ctl->succ.w_pose);
    av_bfw_f64(&w, ctl->succ.w_signature);
    av_bfw_f64(&w, ctl->succ.interrupt_penalty);
    av_bfw_f64(&w, ctl->succ.missing_neighbour);
    av_bfw_f64(&w, ctl->mdp.eta);
    av_bfw_f64(&w, ctl->mdp.step_s);
    av_bfw_f64(&w, ctl->mdp.tolerance);
    av_bfw_i32(&w, ctl->N);
    av_bfw_i32(&w, ctl->K);
    av_bfw_i32(&w, p->sweeps);
    av_bfw_f64(&w, p->residual);
    av_bfw_f64(&w, p->seconds);
    av_bfw_f64(&w, (double)p->entries_before);
    av_bfw_f64(&w, (double)p->entries_after);

    av_bfw_section(&w, SEC_SEGS);
    for (int a = 0; a < ctl->N; a++)
        av_bfw_i32(&w, p->nend[a]);
    for (int r = 0; r < R; r++) {
        av_bfw_i32(&w, p->end_frame[r]);
        av_bfw_i32(&w, p->ell[r]);
    }
    av_bfw_section(&w, SEC_DELTA);
    av_bfw_f64s(&w, ctl->delta, (size_t)ctl->N * ctl->K);
    av_bfw_section(&w, SEC_VALUES);
    av_bfw_f32s(&w, p->U, (size_t)ctl->N * ctl->K);
    av_bfw_f32s(&w, p->cont, (size_t)R * ctl->K);
    av_bfw_bytes(&w, p->cont_ok, (size_t)R);
    av_bfw_section(&w, SEC_CANDS);
    av_bfw_u32(&w, (uint32_t)p->row_start[R]);
    for (int r = 0; r <= R; r++)
        av_bfw_u32(&w, (uint32_t)p->row_start[r]);
    for (int64_t c = 0; c < p->row_start[R]; c++) {
        av_bfw_i32(&w, p->cand[c]);
        av_bfw_f32(&w, p->cand_S[c]);
    }
    return av_bfw_commit(&w, path, err);
}

/* ==== Load ==== */

static int copy_hash(char *out, char *s)
{
    int ok = s && strlen(s) < AV_HASH_HEX;
    snprintf(out, AV_HASH_HEX, "%s", ok ? s : "");
    free(s);
    return ok ? 0 : -1;
}

static int read_meta(av_bfcur *c, av_controller *ctl)
{
    ctl->library_path = av_bfc_str(c);
    ctl->library_name = av_bfc_str(c);
    int bad = copy_hash(ctl->library_hash, av_bfc_str(c));
    bad |= copy_hash(ctl->model_hash, av_bfc_str(c));
    ctl->succ.w_length = av_bfc_f64(c);
    ctl->succ.w_pose = av_bfc_f64(c);
    ctl->succ.w_signature = av_bfc_f64(c);
    ctl->succ.interrupt_penalty = av_bfc_f64(c);
    ctl->succ.missing_neighbour = av_bfc_f64(c);
    ctl->mdp.eta = av_bfc_f64(c);
    ctl->mdp.step_s = av_bfc_f64(c);
    ctl->mdp.tolerance = av_bfc_f64(c);
    ctl->N = av_bfc_i32(c);
    ctl->K = av_bfc_i32(c);
    av_policy *p = &ctl->policy;
    p->sweeps = av_bfc_i32(c);
    p->residual = av_bfc_f64(c);
    p->seconds = av_bfc_f64(c);
    p->entries_before = (long)av_bfc_f64(c);
    p->entries_after = (long)av_bfc_f64(c);
    p->N = ctl->N;
    p->K = ctl->K;
    return (c->bad || bad || ctl->N < 1 || ctl->K < 1 || ctl->K > 64 || ctl->N > 10000000)
               ? -1 : 0;
}

static int read_tables(const av_bfr *r, av_controller *ctl, av_error *err)
{
    av_policy *p = &ctl->policy;
    size_t N = (size_t)ctl->N, K = (size_t)ctl->K, R = N * E;
    av_bfcur c;
    if (av_bfr_section(r, SEC_SEGS, &c, err) != 0)
        return -1;
    if ((size_t)(c.end - c.p) != 4 * N + 8 * R)
        return av_error_set(err, "%s: corrupted controller: segment table has the wrong size",
                            r->path);
    p->nend = malloc(N * sizeof *p->nend);
    p->end_frame = malloc(R * sizeof *p->end_frame);
    p->ell = malloc(R * sizeof *p->ell);
    ctl->delta = malloc(N * K * sizeof *ctl->delta);
    p->U = malloc(N * K * sizeof *p->U);
    p->cont = malloc(R * K * sizeof *p->cont);
    p->cont_ok = malloc(R);
    p->row_start = malloc((R + 1) * sizeof *p->row_start);
    if (!p->nend || !p->end_frame || !p->ell || !ctl->delta || !p->U || !p->cont ||
        !p->cont_ok || !p->row_start)
        return av_error_set(err, "%s: out of memory", r->path);
    for (size_t a = 0; a < N; a++) {
        p->nend[a] = av_bfc_i32(&c);
        if (p->nend[a] < 1 || p->nend[a] > E)
            return av_error_set(err, "%s: corrupted controller: segment %zu has %d end points",
                                r->path, a, p->nend[a]);
    }
    for (size_t q = 0; q < R; q++) {
        p->end_frame[q] = av_bfc_i32(&c);
        p->ell[q] = av_bfc_i32(&c);
    }
    if (av_bfr_section(r, SEC_DELTA, &c, err) != 0)
        return -1;
    if ((size_t)(c.end - c.p) != 8 * N * K)
        return av_error_set(err, "%s: corrupted controller: δ table has the wrong size", r->path);
    av_bfc_f64s(&c, ctl->delta, N * K);
    if (av_bfr_section(r, SEC_VALUES, &c, err) != 0)
        return -1;
    if ((size_t)(c.end - c.p) != 4 * N * K + 4 * R * K + R)
        return av_error_set(err, "%s: corrupted controller: value table has the wrong size",
                            r->path);
    av_bfc_f32s(&c, p->U, N * K);
    av_bfc_f32s(&c, p->cont, R * K);
    memcpy(p->cont_ok, c.p, R);
    if (av_bfr_section(r, SEC_CANDS, &c, err) != 0)
        return -1;
    uint32_t total = av_bfc_count(&c, 8);
    if (c.bad || (size_t)(c.end - c.p) != 4 * (R + 1) + 8 * (size_t)total)
        return av_error_set(err, "%s: corrupted controller: candidate table has the wrong size",
                            r->path);
    p->cand = malloc((total ? total : 1) * sizeof *p->cand);
    p->cand_S = malloc((total ? total : 1) * sizeof *p->cand_S);
    if (!p->cand || !p->cand_S)
        return av_error_set(err, "%s: out of memory", r->path);
    for (size_t q = 0; q <= R; q++) {
        p->row_start[q] = av_bfc_u32(&c);
        if (p->row_start[q] > total || (q && p->row_start[q] < p->row_start[q - 1]))
            return av_error_set(err, "%s: corrupted controller: candidate offsets out of order",
                                r->path);
    }
    for (uint32_t q = 0; q < total; q++) {
        p->cand[q] = av_bfc_i32(&c);
        p->cand_S[q] = av_bfc_f32(&c);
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
        rc = read_tables(&r, ctl, err);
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
