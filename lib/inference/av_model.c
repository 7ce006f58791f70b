/* av_model: the inference layer's model file (see av_model.h). */
#include "av_model.h"
#include "av_binfile.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define KIND_MODEL AV_FOURCC('M', 'O', 'D', 'L')
#define SEC_META AV_FOURCC('M', 'E', 'T', 'A')
#define SEC_NORM AV_FOURCC('N', 'O', 'R', 'M')
#define SEC_HMM AV_FOURCC('H', 'M', 'M', '_')
#define SEC_GMM AV_FOURCC('G', 'M', 'M', '_')
#define SEC_CRF AV_FOURCC('C', 'R', 'F', '_')
#define SEC_VARIANTS AV_FOURCC('C', 'R', 'F', 'V')
#define SEC_REMAP AV_FOURCC('R', 'M', 'A', 'P')
#define SEC_SOURCES AV_FOURCC('S', 'R', 'C', 'S')

/* ==== In memory ==== */

int av_model_add_source(av_model *m, const char *role, const char *path, av_error *err)
{
    av_model_source s = {0};
    struct stat st;
    if (stat(path, &st) != 0)
        return av_error_set(err, "%s: cannot read: %s", path, strerror(errno));
    if (av_sha256_file(path, s.sha256, err) != 0)
        return -1;
    s.bytes = (uint64_t)st.st_size;
    av_model_source *v = realloc(m->sources, (size_t)(m->nsources + 1) * sizeof *v);
    s.role = strdup(role);
    s.path = strdup(path);
    if (!v || !s.role || !s.path) {
        if (v)
            m->sources = v;
        free(s.role);
        free(s.path);
        return av_error_set(err, "%s: out of memory", path);
    }
    m->sources = v;
    m->sources[m->nsources++] = s;
    return 0;
}

const av_crf *av_model_crf_for_window(const av_model *m, int W)
{
    if (W >= 0 && W < m->nvariants)
        return &m->variants[W];
    return W == m->W && m->crf.theta ? &m->crf : NULL;
}

av_states av_model_state_space(const av_model *m)
{
    av_states s = {m->K, m->hmm.D, m->hmm.mean, m->hmm.cov, m->T};
    return s;
}

int av_model_finish(av_model *m, av_error *err)
{
    if (m->hmm.K != m->K || m->hmm.D != AV_NPARAMS || m->gmm.C != m->C || m->gmm.D != AV_NX ||
        m->crf.K != m->K || m->crf.C != m->C || m->crf.W != m->W)
        return av_error_set(err, "model: parts disagree (HMM %d×%d, GMM %d×%d, CRF %d/%d/%d; "
                            "model K=%d C=%d W=%d)", m->hmm.K, m->hmm.D, m->gmm.C, m->gmm.D,
                            m->crf.K, m->crf.C, m->crf.W, m->K, m->C, m->W);
    for (int v = 0; v < m->nvariants; v++)
        if (m->variants[v].K != m->K || m->variants[v].C != m->C || m->variants[v].W != v)
            return av_error_set(err, "model: evaluation CRF %d has the wrong shape", v);
    if (m->remap.W > 0 && (m->remap.K != m->K || m->remap.C != m->C))
        return av_error_set(err, "model: remapped HMM has the wrong shape");
    free(m->T);
    m->T = malloc((size_t)m->K * m->K * sizeof *m->T);
    if (!m->T)
        return av_error_set(err, "model: out of memory");
    av_model_set_transitions(m, AV_T_HMM);
    return 0;
}

void av_model_set_transitions(av_model *m, av_transitions source)
{
    if (source == AV_T_CRF_SOFTMAX)
        av_crf_transition(&m->crf, m->T);
    else
        memcpy(m->T, m->hmm.A, (size_t)m->K * m->K * sizeof *m->T);
}

void av_model_free(av_model *m)
{
    av_hmm_free(&m->hmm);
    av_gmm_free(&m->gmm);
    av_crf_free(&m->crf);
    for (int v = 0; v < m->nvariants; v++)
        av_crf_free(&m->variants[v]);
    free(m->variants);
    av_remap_free(&m->remap);
    for (int i = 0; i < m->nsources; i++) {
        free(m->sources[i].role);
        free(m->sources[i].path);
    }
    free(m->sources);
    free(m->T);
    memset(m, 0, sizeof *m);
}

/* ==== Writing ==== */

static void put_u64(av_bfw *w, uint64_t v)
{
    av_bfw_u32(w, (uint32_t)v);
    av_bfw_u32(w, (uint32_t)(v >> 32));
}

static void write_meta(av_bfw *w, const av_model *m)
{
    const av_model_info *in = &m->info;
    av_bfw_section(w, SEC_META);
    av_bfw_u32(w, (uint32_t)m->K);
    av_bfw_u32(w, (uint32_t)m->C);
    av_bfw_u32(w, (uint32_t)m->W);
    av_bfw_f64(w, m->grid.dt);
    av_bfw_f64(w, m->grid.silence_db);
    av_bfw_f64(w, m->grid.silence_margin_db);
    av_bfw_f64(w, m->grid.max_gap_s);
    av_bfw_f64(w, in->holdout);
    av_bfw_i32(w, in->train_steps);
    av_bfw_f64(w, in->train_seconds);
    av_bfw_f64(w, in->hmm_loglik);
    av_bfw_f64(w, in->gmm_loglik);
    av_bfw_f64(w, in->crf_expected_ll);
    av_bfw_i32(w, in->hmm_restarts);
    av_bfw_i32(w, in->hmm_iterations);
    av_bfw_i32(w, in->crf_iterations);
    av_bfw_f64(w, in->hmm_ridge);
    av_bfw_f64(w, in->hmm_trans_prior);
    av_bfw_f64(w, in->gmm_ridge);
    av_bfw_f64(w, in->crf_rho);
    av_bfw_f64(w, in->remap_pseudo);
    put_u64(w, in->seed);
}

static void write_crf(av_bfw *w, const av_crf *c)
{
    av_bfw_u32(w, (uint32_t)c->W);
    av_bfw_f64s(w, c->theta, (size_t)c->ntheta);
}

int av_model_save(const av_model *m, const char *path, av_error *err)
{
    size_t K = (size_t)m->K, D = AV_NPARAMS, C = (size_t)m->C, X = AV_NX;
    av_bfw w;
    av_bfw_init(&w, KIND_MODEL, AV_MODEL_VERSION);
    write_meta(&w, m);
    av_bfw_section(&w, SEC_NORM);
    av_bfw_f64(&w, m->norm.h_rest);
    av_bfw_f64s(&w, m->norm.W, AV_NPARAMS);
    av_bfw_f64s(&w, m->norm.B, AV_NPARAMS);
    av_bfw_section(&w, SEC_HMM);
    av_bfw_f64s(&w, m->hmm.pi, K);
    av_bfw_f64s(&w, m->hmm.A, K * K);
    av_bfw_f64s(&w, m->hmm.mean, K * D);
    av_bfw_f64s(&w, m->hmm.cov, K * D * D);
    av_bfw_section(&w, SEC_GMM);
    av_bfw_f64s(&w, m->gmm.weight, C);
    av_bfw_f64s(&w, m->gmm.mean, C * X);
    av_bfw_f64s(&w, m->gmm.cov, C * X * X);
    av_bfw_section(&w, SEC_CRF);
    write_crf(&w, &m->crf);
    av_bfw_section(&w, SEC_VARIANTS);
    av_bfw_u32(&w, (uint32_t)m->nvariants);
    for (int v = 0; v < m->nvariants; v++)
        write_crf(&w, &m->variants[v]);
    av_bfw_section(&w, SEC_REMAP);
    av_bfw_u32(&w, (uint32_t)m->remap.W);
    if (m->remap.W > 0) {
        av_bfw_f64s(&w, m->remap.w, K * (size_t)m->remap.W * C);
        av_bfw_f64s(&w, m->remap.prior, C);
    }
    av_bfw_section(&w, SEC_SOURCES);
    av_bfw_u32(&w, (uint32_t)m->nsources);
    for (int i = 0; i < m->nsources; i++) {
        av_bfw_str(&w, m->sources[i].role);
        av_bfw_str(&w, m->sources[i].path);
        av_bfw_str(&w, m->sources[i].sha256);
        put_u64(&w, m->sources[i].bytes);
    }
    return av_bfw_commit(&w, path, err);
}

/* ==== Reading ==== */

typedef struct reader {
    av_bfr r;
    av_bfcur c;
    const char *path;
    av_error *err;
} reader;

static int open_section(reader *rd, uint32_t tag)
{
    return av_bfr_section(&rd->r, tag, &rd->c, rd->err);
}

static int corrupt(reader *rd, const char *section, const char *what)
{
    return av_error_set(rd->err, "%s: corrupted model: section %s: %s", rd->path, section,
                        what);
}

/* Reads n finite doubles; the section must hold them. */
static int read_f64s(reader *rd, double *v, size_t n, const char *section)
{
    if ((size_t)(rd->c.end - rd->c.p) / 8 < n)
        return corrupt(rd, section, "cut short");
    av_bfc_f64s(&rd->c, v, n);
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return corrupt(rd, section, "non-finite number");
    return 0;
}

static int section_end(reader *rd, const char *section)
{
    if (rd->c.bad)
        return corrupt(rd, section, "cut short");
    return rd->c.p == rd->c.end ? 0 : corrupt(rd, section, "stray bytes at its end");
}

static int stochastic(const double *p, int n)
{
    double s = 0;
    for (int i = 0; i < n; i++) {
        if (p[i] < 0)
            return 0;
        s += p[i];
    }
    return fabs(s - 1) < 1e-6;
}

static uint64_t get_u64(av_bfcur *c)
{
    uint64_t lo = av_bfc_u32(c);
    return lo | (uint64_t)av_bfc_u32(c) << 32;
}

static int read_meta(reader *rd, av_model *m)
{
    if (open_section(rd, SEC_META) != 0)
        return -1;
    av_bfcur *c = &rd->c;
    av_model_info *in = &m->info;
    uint32_t K = av_bfc_u32(c), C = av_bfc_u32(c), W = av_bfc_u32(c);
    m->grid.dt = av_bfc_f64(c);
    m->grid.silence_db = av_bfc_f64(c);
    m->grid.silence_margin_db = av_bfc_f64(c);
    m->grid.max_gap_s = av_bfc_f64(c);
    in->holdout = av_bfc_f64(c);
    in->train_steps = av_bfc_i32(c);
    in->train_seconds = av_bfc_f64(c);
    in->hmm_loglik = av_bfc_f64(c);
    in->gmm_loglik = av_bfc_f64(c);
    in->crf_expected_ll = av_bfc_f64(c);
    in->hmm_restarts = av_bfc_i32(c);
    in->hmm_iterations = av_bfc_i32(c);
    in->crf_iterations = av_bfc_i32(c);
    in->hmm_ridge = av_bfc_f64(c);
    in->hmm_trans_prior = av_bfc_f64(c);
    in->gmm_ridge = av_bfc_f64(c);
    in->crf_rho = av_bfc_f64(c);
    in->remap_pseudo = av_bfc_f64(c);
    in->seed = get_u64(c);
    if (section_end(rd, "META") != 0)
        return -1;
    if (K < 1 || K > AV_MODEL_MAX_STATES || C < 1 || C > AV_MODEL_MAX_CLUSTERS ||
        W > AV_MODEL_MAX_WINDOW)
        return corrupt(rd, "META", "states, clusters or window out of range");
    if (!(m->grid.dt > 0) || !isfinite(m->grid.silence_db) || !(m->grid.max_gap_s > 0))
        return corrupt(rd, "META", "time grid settings invalid");
    m->K = (int)K;
    m->C = (int)C;
    m->W = (int)W;
    return 0;
}

static int read_norm(reader *rd, av_model *m)
{
    if (open_section(rd, SEC_NORM) != 0 || read_f64s(rd, &m->norm.h_rest, 1, "NORM") != 0 ||
        read_f64s(rd, m->norm.W, AV_NPARAMS, "NORM") != 0 ||
        read_f64s(rd, m->norm.B, AV_NPARAMS, "NORM") != 0)
        return -1;
    return section_end(rd, "NORM");
}

static int read_hmm(reader *rd, av_model *m)
{
    size_t K = (size_t)m->K, D = AV_NPARAMS;
    if (open_section(rd, SEC_HMM) != 0 || av_hmm_alloc(&m->hmm, m->K, AV_NPARAMS, rd->err))
        return -1;
    if (read_f64s(rd, m->hmm.pi, K, "HMM_") || read_f64s(rd, m->hmm.A, K * K, "HMM_") ||
        read_f64s(rd, m->hmm.mean, K * D, "HMM_") ||
        read_f64s(rd, m->hmm.cov, K * D * D, "HMM_") || section_end(rd, "HMM_"))
        return -1;
    int ok = stochastic(m->hmm.pi, m->K);
    for (int i = 0; i < m->K; i++)
        ok = ok && stochastic(m->hmm.A + (size_t)i * K, m->K);
    if (!ok)
        return corrupt(rd, "HMM_", "probabilities do not sum to 1");
    if (av_hmm_prepare(&m->hmm, NULL) != 0)
        return corrupt(rd, "HMM_", "a covariance is not positive definite");
    return 0;
}

static int read_gmm(reader *rd, av_model *m)
{
    size_t C = (size_t)m->C, X = AV_NX;
    if (open_section(rd, SEC_GMM) != 0 || av_gmm_alloc(&m->gmm, m->C, AV_NX, rd->err))
        return -1;
    if (read_f64s(rd, m->gmm.weight, C, "GMM_") || read_f64s(rd, m->gmm.mean, C * X, "GMM_") ||
        read_f64s(rd, m->gmm.cov, C * X * X, "GMM_") || section_end(rd, "GMM_"))
        return -1;
    if (!stochastic(m->gmm.weight, m->C))
        return corrupt(rd, "GMM_", "weights do not sum to 1");
    for (int k = 0; k < m->C; k++)
        if (!(m->gmm.weight[k] > 0))
            return corrupt(rd, "GMM_", "a weight is not positive");
    if (av_gmm_prepare(&m->gmm, NULL) != 0)
        return corrupt(rd, "GMM_", "a covariance is not positive definite");
    return 0;
}

/* One CRF: its window, then its weights; want_w < 0 accepts the stored one. */
static int read_crf(reader *rd, av_model *m, av_crf *crf, int want_w, const char *section)
{
    uint32_t W = av_bfc_u32(&rd->c);
    if (rd->c.bad)
        return corrupt(rd, section, "cut short");
    if ((want_w >= 0 && W != (uint32_t)want_w) || W > AV_MODEL_MAX_WINDOW)
        return corrupt(rd, section, "CRF window does not match");
    if (av_crf_alloc(crf, m->K, m->C, (int)W, rd->err) != 0)
        return -1;
    return read_f64s(rd, crf->theta, (size_t)crf->ntheta, section);
}

static int read_crfs(reader *rd, av_model *m)
{
    if (open_section(rd, SEC_CRF) != 0 || read_crf(rd, m, &m->crf, m->W, "CRF_") != 0 ||
        section_end(rd, "CRF_") != 0 || open_section(rd, SEC_VARIANTS) != 0)
        return -1;
    uint32_t n = av_bfc_u32(&rd->c);
    if (rd->c.bad || n > AV_MODEL_MAX_WINDOW + 1)
        return corrupt(rd, "CRFV", "variant count out of range");
    m->variants = calloc(n ? n : 1, sizeof *m->variants);
    if (!m->variants)
        return av_error_set(rd->err, "%s: out of memory", rd->path);
    for (uint32_t v = 0; v < n; v++) {
        m->nvariants = (int)v + 1;
        if (read_crf(rd, m, &m->variants[v], (int)v, "CRFV") != 0)
            return -1;
    }
    return section_end(rd, "CRFV");
}

static int read_remap(reader *rd, av_model *m)
{
    if (open_section(rd, SEC_REMAP) != 0)
        return -1;
    uint32_t W = av_bfc_u32(&rd->c);
    if (rd->c.bad || W > AV_MODEL_MAX_WINDOW)
        return corrupt(rd, "RMAP", "window out of range");
    if (W > 0) {
        size_t rows = (size_t)m->K * W;
        if (av_remap_alloc(&m->remap, m->K, m->C, (int)W, rd->err) != 0 ||
            read_f64s(rd, m->remap.w, rows * m->C, "RMAP") != 0 ||
            read_f64s(rd, m->remap.prior, (size_t)m->C, "RMAP") != 0)
            return -1;
        for (size_t r = 0; r < rows; r++)
            if (!stochastic(m->remap.w + r * m->C, m->C))
                return corrupt(rd, "RMAP", "emission rows do not sum to 1");
    }
    return section_end(rd, "RMAP");
}

static int read_sources(reader *rd, av_model *m)
{
    if (open_section(rd, SEC_SOURCES) != 0)
        return -1;
    uint32_t n = av_bfc_count(&rd->c, 20);
    m->sources = calloc(n ? n : 1, sizeof *m->sources);
    if (!m->sources)
        return av_error_set(rd->err, "%s: out of memory", rd->path);
    for (uint32_t i = 0; i < n && !rd->c.bad; i++) {
        av_model_source *s = &m->sources[i];
        m->nsources = (int)i + 1;
        s->role = av_bfc_str(&rd->c);
        s->path = av_bfc_str(&rd->c);
        char *hex = av_bfc_str(&rd->c);
        s->bytes = get_u64(&rd->c);
        if (!rd->c.bad && (!hex || strlen(hex) != AV_HASH_HEX - 1)) {
            free(hex);
            return corrupt(rd, "SRCS", "a hash is not 64 hex digits");
        }
        if (hex)
            memcpy(s->sha256, hex, AV_HASH_HEX);
        free(hex);
    }
    return section_end(rd, "SRCS");
}

int av_model_load(av_model *m, const char *path, av_error *err)
{
    memset(m, 0, sizeof *m);
    reader rd = {.path = path, .err = err};
    if (av_bfr_open(&rd.r, path, KIND_MODEL, AV_MODEL_VERSION, "model", err) != 0)
        return -1;
    int rc = read_meta(&rd, m);
    if (rc == 0)
        rc = read_norm(&rd, m);
    if (rc == 0)
        rc = read_hmm(&rd, m);
    if (rc == 0)
        rc = read_gmm(&rd, m);
    if (rc == 0)
        rc = read_crfs(&rd, m);
    if (rc == 0)
        rc = read_remap(&rd, m);
    if (rc == 0)
        rc = read_sources(&rd, m);
    if (rc == 0 && av_model_finish(m, err) != 0)
        rc = av_error_prefix(err, "%s", path);
    av_bfr_close(&rd.r);
    if (rc != 0)
        av_model_free(m);
    return rc;
}
