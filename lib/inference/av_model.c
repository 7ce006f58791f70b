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

/* ==== The records (one table each, for writing and reading) ==== */

static const av_bf_field meta_fields[] = {
    AV_BF_ONE(av_model, K, AV_BF_U32),
    AV_BF_ONE(av_model, C, AV_BF_U32),
    AV_BF_ONE(av_model, W, AV_BF_U32),
    AV_BF_ONE(av_model, grid.dt, AV_BF_F64),
    AV_BF_ONE(av_model, grid.silence_db, AV_BF_F64),
    AV_BF_ONE(av_model, grid.silence_margin_db, AV_BF_F64),
    AV_BF_ONE(av_model, grid.max_gap_s, AV_BF_F64),
    AV_BF_ONE(av_model, info.holdout, AV_BF_F64),
    AV_BF_ONE(av_model, info.train_steps, AV_BF_I32),
    AV_BF_ONE(av_model, info.train_seconds, AV_BF_F64),
    AV_BF_ONE(av_model, info.hmm_loglik, AV_BF_F64),
    AV_BF_ONE(av_model, info.gmm_loglik, AV_BF_F64),
    AV_BF_ONE(av_model, info.crf_expected_ll, AV_BF_F64),
    AV_BF_ONE(av_model, info.hmm_restarts, AV_BF_I32),
    AV_BF_ONE(av_model, info.hmm_iterations, AV_BF_I32),
    AV_BF_ONE(av_model, info.crf_iterations, AV_BF_I32),
    AV_BF_ONE(av_model, info.hmm_ridge, AV_BF_F64),
    AV_BF_ONE(av_model, info.hmm_trans_prior, AV_BF_F64),
    AV_BF_ONE(av_model, info.gmm_ridge, AV_BF_F64),
    AV_BF_ONE(av_model, info.crf_rho, AV_BF_F64),
    AV_BF_ONE(av_model, info.remap_pseudo, AV_BF_F64),
    AV_BF_ONE(av_model, info.seed, AV_BF_U64),
};

static const av_bf_field norm_fields[] = {
    AV_BF_ONE(av_norm, h_rest, AV_BF_F64),
    AV_BF_INLINE(av_norm, W, AV_BF_F64, AV_NPARAMS),
    AV_BF_INLINE(av_norm, B, AV_BF_F64, AV_NPARAMS),
};

static size_t hmm_k(const void *h) { return (size_t)((const av_hmm *)h)->K; }
static size_t hmm_kk(const void *h) { return hmm_k(h) * hmm_k(h); }
static size_t hmm_kd(const void *h) { return hmm_k(h) * (size_t)((const av_hmm *)h)->D; }
static size_t hmm_kdd(const void *h) { return hmm_kd(h) * (size_t)((const av_hmm *)h)->D; }

static const av_bf_field hmm_fields[] = {
    AV_BF_ARRAY(av_hmm, pi, AV_BF_F64, hmm_k),
    AV_BF_ARRAY(av_hmm, A, AV_BF_F64, hmm_kk),
    AV_BF_ARRAY(av_hmm, mean, AV_BF_F64, hmm_kd),
    AV_BF_ARRAY(av_hmm, cov, AV_BF_F64, hmm_kdd),
};

static size_t gmm_c(const void *g) { return (size_t)((const av_gmm *)g)->C; }
static size_t gmm_cd(const void *g) { return gmm_c(g) * (size_t)((const av_gmm *)g)->D; }
static size_t gmm_cdd(const void *g) { return gmm_cd(g) * (size_t)((const av_gmm *)g)->D; }

static const av_bf_field gmm_fields[] = {
    AV_BF_ARRAY(av_gmm, weight, AV_BF_F64, gmm_c),
    AV_BF_ARRAY(av_gmm, mean, AV_BF_F64, gmm_cd),
    AV_BF_ARRAY(av_gmm, cov, AV_BF_F64, gmm_cdd),
};

/* A CRF is its window, then (once allocated for it) its weights. */
static const av_bf_field crf_head_fields[] = {AV_BF_ONE(av_crf, W, AV_BF_U32)};
static size_t crf_ntheta(const void *c) { return (size_t)((const av_crf *)c)->ntheta; }
static const av_bf_field crf_fields[] = {AV_BF_ARRAY(av_crf, theta, AV_BF_F64, crf_ntheta)};

/* The remapped HMM: its window (0: absent), then its tables when present. */
static const av_bf_field remap_head_fields[] = {AV_BF_ONE(av_remap, W, AV_BF_U32)};
static size_t remap_kwc(const void *r)
{
    const av_remap *m = r;
    return (size_t)m->K * (size_t)m->W * (size_t)m->C;
}
static size_t remap_c(const void *r) { return (size_t)((const av_remap *)r)->C; }
static const av_bf_field remap_fields[] = {
    AV_BF_ARRAY(av_remap, w, AV_BF_F64, remap_kwc),
    AV_BF_ARRAY(av_remap, prior, AV_BF_F64, remap_c),
};

static const av_bf_field source_fields[] = {
    AV_BF_ONE(av_model_source, role, AV_BF_STR),
    AV_BF_ONE(av_model_source, path, AV_BF_STR),
    AV_BF_STRBUF(av_model_source, sha256),
    AV_BF_ONE(av_model_source, bytes, AV_BF_U64),
};

#define PUT(w, table, rec) av_bfw_record(w, table, AV_BF_NFIELDS(table), rec, 0)

/* ==== Writing ==== */

static void write_crf(av_bfw *w, const av_crf *c)
{
    PUT(w, crf_head_fields, c);
    PUT(w, crf_fields, c);
}

int av_model_save(const av_model *m, const char *path, av_error *err)
{
    av_bfw w;
    av_bfw_init(&w, KIND_MODEL, AV_MODEL_VERSION);
    av_bfw_section(&w, SEC_META);
    PUT(&w, meta_fields, m);
    av_bfw_section(&w, SEC_NORM);
    PUT(&w, norm_fields, &m->norm);
    av_bfw_section(&w, SEC_HMM);
    PUT(&w, hmm_fields, &m->hmm);
    av_bfw_section(&w, SEC_GMM);
    PUT(&w, gmm_fields, &m->gmm);
    av_bfw_section(&w, SEC_CRF);
    write_crf(&w, &m->crf);
    av_bfw_section(&w, SEC_VARIANTS);
    av_bfw_u32(&w, (uint32_t)m->nvariants);
    for (int v = 0; v < m->nvariants; v++)
        write_crf(&w, &m->variants[v]);
    av_bfw_section(&w, SEC_REMAP);
    PUT(&w, remap_head_fields, &m->remap);
    if (m->remap.W > 0)
        PUT(&w, remap_fields, &m->remap);
    av_bfw_section(&w, SEC_SOURCES);
    av_bfw_u32(&w, (uint32_t)m->nsources);
    for (int i = 0; i < m->nsources; i++)
        PUT(&w, source_fields, &m->sources[i]);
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

/* Reads one record; with `finite`, its numbers must be finite. */
static int get_record(reader *rd, const av_bf_field *table, size_t n, void *rec, int finite,
                      const char *section)
{
    int rc = av_bfc_record(&rd->c, table, n, rec, 0, finite ? AV_BF_FINITE : 0, NULL);
    if (rc == AV_BF_NONFINITE)
        return corrupt(rd, section, "non-finite number");
    if (rc == AV_BF_TOOLONG && table == source_fields)
        return corrupt(rd, section, "a hash is not 64 hex digits");
    return rc != 0 ? corrupt(rd, section, "cut short") : 0;
}
#define GET(rd, table, rec, finite, section) \
    get_record(rd, table, AV_BF_NFIELDS(table), rec, finite, section)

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

static int read_meta(reader *rd, av_model *m)
{
    if (open_section(rd, SEC_META) != 0 || GET(rd, meta_fields, m, 0, "META") != 0 ||
        section_end(rd, "META") != 0)
        return -1;
    /* K, C, W are u32 on disk: one past INT_MAX reads as negative here */
    if (m->K < 1 || m->K > AV_MODEL_MAX_STATES || m->C < 1 || m->C > AV_MODEL_MAX_CLUSTERS ||
        m->W < 0 || m->W > AV_MODEL_MAX_WINDOW)
        return corrupt(rd, "META", "states, clusters or window out of range");
    if (!(m->grid.dt > 0) || !isfinite(m->grid.silence_db) || !(m->grid.max_gap_s > 0))
        return corrupt(rd, "META", "time grid settings invalid");
    return 0;
}

static int read_norm(reader *rd, av_model *m)
{
    if (open_section(rd, SEC_NORM) != 0 || GET(rd, norm_fields, &m->norm, 1, "NORM") != 0)
        return -1;
    return section_end(rd, "NORM");
}

static int read_hmm(reader *rd, av_model *m)
{
    size_t K = (size_t)m->K;
    if (open_section(rd, SEC_HMM) != 0 || av_hmm_alloc(&m->hmm, m->K, AV_NPARAMS, rd->err))
        return -1;
    if (GET(rd, hmm_fields, &m->hmm, 1, "HMM_") || section_end(rd, "HMM_"))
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
    if (open_section(rd, SEC_GMM) != 0 || av_gmm_alloc(&m->gmm, m->C, AV_NX, rd->err))
        return -1;
    if (GET(rd, gmm_fields, &m->gmm, 1, "GMM_") || section_end(rd, "GMM_"))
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
    av_crf head = {0};
    if (GET(rd, crf_head_fields, &head, 0, section) != 0)
        return -1;
    if ((want_w >= 0 && head.W != want_w) || head.W < 0 || head.W > AV_MODEL_MAX_WINDOW)
        return corrupt(rd, section, "CRF window does not match");
    if (av_crf_alloc(crf, m->K, m->C, head.W, rd->err) != 0)
        return -1;
    return GET(rd, crf_fields, crf, 1, section);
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
    av_remap head = {0};
    if (open_section(rd, SEC_REMAP) != 0)
        return -1;
    int rc = av_bfc_record(&rd->c, remap_head_fields, AV_BF_NFIELDS(remap_head_fields), &head,
                           0, 0, NULL);
    if (rc != 0 || head.W < 0 || head.W > AV_MODEL_MAX_WINDOW)
        return corrupt(rd, "RMAP", "window out of range");
    if (head.W > 0) {
        size_t rows = (size_t)m->K * head.W;
        if (av_remap_alloc(&m->remap, m->K, m->C, head.W, rd->err) != 0 ||
            GET(rd, remap_fields, &m->remap, 1, "RMAP") != 0)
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
    uint32_t n = av_bfc_count(&rd->c, av_bf_record_bytes(source_fields,
                                                         AV_BF_NFIELDS(source_fields), NULL));
    m->sources = calloc(n ? n : 1, sizeof *m->sources);
    if (!m->sources)
        return av_error_set(rd->err, "%s: out of memory", rd->path);
    for (uint32_t i = 0; i < n && !rd->c.bad; i++) {
        av_model_source *s = &m->sources[i];
        m->nsources = (int)i + 1;
        if (GET(rd, source_fields, s, 0, "SRCS") != 0)
            return -1;
        if (strlen(s->sha256) != AV_HASH_HEX - 1)
            return corrupt(rd, "SRCS", "a hash is not 64 hex digits");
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
