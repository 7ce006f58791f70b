/* av_library: building, saving and loading motion libraries (see av_library.h). */
#include "av_library.h"
#include "av_motion_file.h"
#include "av_binfile.h"
#include "av_fileio.h"

#include <dirent.h>
#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define KIND_LIBRARY AV_FOURCC('L', 'I', 'B', 'R')
#define SEC_META AV_FOURCC('M', 'E', 'T', 'A')
#define SEC_CLIPS AV_FOURCC('C', 'L', 'I', 'P')
#define SEC_SEGMENTS AV_FOURCC('S', 'E', 'G', 'S')
#define SEC_POSES AV_FOURCC('P', 'O', 'S', 'E')

/* ==== Collecting input files ==== */

typedef struct strvec {
    char **v;
    int n, cap;
} strvec;

static int strvec_push(strvec *sv, char *s)
{
    if (!s)
        return -1;
    if (sv->n == sv->cap) {
        int cap = sv->cap ? sv->cap * 2 : 64;
        char **v = realloc(sv->v, (size_t)cap * sizeof *v);
        if (!v) {
            free(s);
            return -1;
        }
        sv->v = v;
        sv->cap = cap;
    }
    sv->v[sv->n++] = s;
    return 0;
}

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}


static int collect_dir(const char *dir, strvec *out, int depth, av_error *err)
{
    if (depth > 32)
        return av_error_set(err, "%s: directories nested too deep", dir);
    DIR *d = opendir(dir);
    if (!d)
        return av_error_set(err, "%s: cannot open directory: %s", dir, strerror(errno));
    strvec names = {0};
    struct dirent *e;
    int rc = 0;
    while ((e = readdir(d)) != NULL)
        if (e->d_name[0] != '.' && strvec_push(&names, strdup(e->d_name)) != 0)
            rc = av_error_set(err, "%s: out of memory", dir);
    closedir(d);
    if (names.n)
        qsort(names.v, (size_t)names.n, sizeof *names.v, cmp_str);
    for (int i = 0; i < names.n && rc == 0; i++) {
        char *path = av_path_join(dir, names.v[i]);
        struct stat st;
        if (!path) {
            rc = av_error_set(err, "%s: out of memory", dir);
        } else if (stat(path, &st) == 0 && S_ISDIR(st.st_mode)) {
            rc = collect_dir(path, out, depth + 1, err);
            free(path);
        } else if (av_motion_file_is(names.v[i])) {
            if (strvec_push(out, path) != 0)
                rc = av_error_set(err, "%s: out of memory", dir);
        } else {
            free(path);
        }
    }
    av_free_paths(names.v, names.n);
    return rc;
}

int av_collect_motion(const char *const *inputs, int ninputs, char ***paths, int *npaths,
                   av_error *err)
{
    strvec out = {0};
    for (int i = 0; i < ninputs; i++) {
        struct stat st;
        if (stat(inputs[i], &st) != 0) {
            av_free_paths(out.v, out.n);
            return av_error_set(err, "%s: %s", inputs[i], strerror(errno));
        }
        int rc = S_ISDIR(st.st_mode) ? collect_dir(inputs[i], &out, 0, err)
                                     : strvec_push(&out, strdup(inputs[i]));
        if (rc != 0) {
            if (!S_ISDIR(st.st_mode))
                av_error_set(err, "%s: out of memory", inputs[i]);
            av_free_paths(out.v, out.n);
            return -1;
        }
    }
    *paths = out.v;
    *npaths = out.n;
    return 0;
}

void av_free_paths(char **paths, int n)
{
    for (int i = 0; i < n; i++)
        free(paths[i]);
    free(paths);
}

/* ==== Building ==== */

/* Per-clip kinematics kept between the two passes of a build. */
typedef struct clip_work {
    av_kin kin;
    av_span *spans;
    int nspans;
} clip_work;

static char *unique_clip_name(const av_library *lib, const char *path)
{
    char *stem = av_path_stem(path);
    if (!stem)
        return NULL;
    for (int suffix = 1;; suffix++) {
        char cand[512];
        if (suffix == 1)
            snprintf(cand, sizeof cand, "%s", stem);
        else
            snprintf(cand, sizeof cand, "%s-%d", stem, suffix);
        int taken = 0;
        for (int i = 0; i < lib->nclips && !taken; i++)
            taken = strcmp(lib->clips[i].name, cand) == 0;
        if (!taken) {
            free(stem);
            return strdup(cand);
        }
    }
}

static int build_clip(const char *path, const av_library_options *opt, av_library *lib,
                      clip_work *w, av_error *err)
{
    av_bvh bvh;
    if (av_motion_load(&bvh, path, err) != 0)
        return -1;
    av_traj traj;
    if (av_traj_compute(&bvh, &opt->traj, path, &traj, err) != 0) {
        av_bvh_free(&bvh);
        return -1;
    }
    av_clip *c = &lib->clips[lib->nclips];
    memset(c, 0, sizeof *c);
    c->name = unique_clip_name(lib, path);
    c->source = strdup(path);
    size_t fl = c->name ? strlen(c->name) + 16 : 0;
    c->file = fl ? malloc(fl) : NULL;
    if (c->file)
        snprintf(c->file, fl, "clips/%s.bvh", c->name);
    c->nframes = bvh.nframes;
    c->frame_time = bvh.frame_time;
    c->njoints = bvh.njoints;
    c->unit_scale = traj.unit_scale;
    c->pose_dim = traj.pose_dim;
    c->pose = traj.pose;
    traj.pose = NULL;
    c->neff = traj.neff;
    memcpy(c->effector, traj.effector, sizeof c->effector);
    c->joint_parent = malloc((size_t)(bvh.njoints ? bvh.njoints : 1) * sizeof *c->joint_parent);
    for (int j = 0; c->joint_parent && j < bvh.njoints; j++)
        c->joint_parent[j] = bvh.joints[j].parent;
    av_bvh_free(&bvh);
    int rc = (c->name && c->file && c->source && c->joint_parent)
                 ? 0 : av_error_set(err, "%s: out of memory", path);
    if (rc == 0)
        rc = av_kin_compute(&traj, opt->smooth_sigma_s, &w->kin, err);
    av_traj_free(&traj);
    if (rc == 0 && c->nframes >= 3)
        rc = av_segment_phases(w->kin.speed, w->kin.n, c->frame_time, &opt->seg, &w->spans,
                               &w->nspans, &c->threshold, err);
    lib->nclips++; /* owned by lib from here, freed with it on failure */
    if (rc != 0)
        return av_error_prefix(err, "%s", path);
    return 0;
}

/* Second pass: h_rest and W, B over the whole corpus, then the segments. */
static int finish_segments(av_library *lib, clip_work *work, const av_library_options *opt,
                           av_error *err)
{
    long total_frames = 0;
    int total_spans = 0;
    for (int i = 0; i < lib->nclips; i++) {
        total_frames += work[i].kin.n;
        total_spans += work[i].nspans;
    }
    if (total_spans == 0)
        return av_error_set(err, "no segments: every clip is shorter than 3 frames");
    if (opt->norm) {
        lib->norm = *opt->norm;
    } else {
        double *h = malloc((size_t)total_frames * sizeof *h);
        if (!h)
            return av_error_set(err, "out of memory");
        long k = 0;
        for (int i = 0; i < lib->nclips; i++)
            for (int f = 0; f < work[i].kin.n; f++)
                h[k++] = work[i].kin.height[f];
        lib->norm.h_rest = av_quantile(h, (int)k, 0.02);
        free(h);
    }
    lib->segments = calloc((size_t)total_spans, sizeof *lib->segments);
    double *raw = malloc((size_t)total_spans * AV_NPARAMS * sizeof *raw);
    if (!lib->segments || !raw) {
        free(raw);
        return av_error_set(err, "out of memory for %d segments", total_spans);
    }
    int s = 0;
    for (int i = 0; i < lib->nclips; i++) {
        lib->clips[i].first_segment = s;
        lib->clips[i].nsegments = work[i].nspans;
        for (int k = 0; k < work[i].nspans; k++, s++) {
            av_lib_segment *g = &lib->segments[s];
            const av_span *sp = &work[i].spans[k];
            g->clip = i;
            g->first = sp->first;
            g->last = sp->last;
            g->active = sp->active;
            av_interruption_frames(sp->first, sp->last, g->interrupt);
            g->prev = k > 0 ? s - 1 : -1;
            g->next = k + 1 < work[i].nspans ? s + 1 : -1;
            av_kin_params_raw(&work[i].kin, sp->first, sp->last, lib->norm.h_rest, g->raw);
            memcpy(&raw[s * AV_NPARAMS], g->raw, sizeof g->raw);
        }
    }
    lib->nsegments = s;
    if (!opt->norm) {
        av_norm_fit(raw, s, &lib->norm);
        lib->norm_fitted = 1;
    }
    free(raw);
    for (int i = 0; i < s; i++)
        av_norm_apply(&lib->norm, lib->segments[i].raw, lib->segments[i].param);
    return 0;
}

int av_library_build(const char *const *inputs, int ninputs, const av_library_options *opt,
                     av_progress_fn progress, void *ud, av_library *lib, av_error *err)
{
    memset(lib, 0, sizeof *lib);
    char **paths;
    int n;
    if (av_collect_motion(inputs, ninputs, &paths, &n, err) != 0)
        return -1;
    if (n == 0) {
        av_free_paths(paths, n);
        return av_error_set(err, "no motion files (.bvh, .npy) in the given inputs");
    }
    lib->seg = opt->seg;
    lib->name = strdup(opt->name ? opt->name : "library");
    lib->clips = calloc((size_t)n, sizeof *lib->clips);
    clip_work *work = calloc((size_t)n, sizeof *work);
    int rc = (lib->name && lib->clips && work) ? 0 : av_error_set(err, "out of memory");
    for (int i = 0; i < n && rc == 0; i++) {
        rc = build_clip(paths[i], opt, lib, &work[i], err);
        if (progress)
            progress(ud, i + 1, n, paths[i]);
    }
    if (rc == 0)
        rc = finish_segments(lib, work, opt, err);
    for (int i = 0; work && i < n; i++) {
        av_kin_free(&work[i].kin);
        free(work[i].spans);
    }
    free(work);
    av_free_paths(paths, n);
    if (rc != 0)
        av_library_free(lib);
    return rc;
}

/* ==== Saving ==== */

/* A clip's source as the library records it: relative to the library's
 * directory (so two builds of the same inputs are the same bytes wherever
 * they are made, and a library moved with its sources still names them). */
static char *recorded_source(const av_clip *c, const char *dir)
{
    char *rel = av_path_relative(c->source, dir);
    return rel ? rel : strdup(c->source);
}

/* ==== The records (one table each, for saving and loading) ==== */

static const av_bf_field meta_fields[] = {
    AV_BF_ONE(av_library, name, AV_BF_STR),
    AV_BF_CONST("manifest", AV_LIBRARY_MANIFEST), /* fixed for version 1 */
    AV_BF_ONE(av_library, norm.h_rest, AV_BF_F64),
    AV_BF_INLINE(av_library, norm.W, AV_BF_F64, AV_NPARAMS),
    AV_BF_INLINE(av_library, norm.B, AV_BF_F64, AV_NPARAMS),
    AV_BF_ONE(av_library, norm_fitted, AV_BF_U32),
    AV_BF_ONE(av_library, seg.threshold, AV_BF_F64),
    AV_BF_ONE(av_library, seg.threshold_fraction, AV_BF_F64),
    AV_BF_ONE(av_library, seg.smooth_s, AV_BF_F64),
    AV_BF_ONE(av_library, seg.min_s, AV_BF_F64),
    AV_BF_ONE(av_library, seg.max_hold_s, AV_BF_F64),
};

/* A clip: its sizes, then (once they are checked) its effectors and joints. */
static const av_bf_field clip_fields[] = {
    AV_BF_ONE(av_clip, name, AV_BF_STR),
    AV_BF_ONE(av_clip, file, AV_BF_STR),
    AV_BF_ONE(av_clip, source, AV_BF_STR),
    AV_BF_ONE(av_clip, nframes, AV_BF_I32),
    AV_BF_ONE(av_clip, frame_time, AV_BF_F64),
    AV_BF_ONE(av_clip, njoints, AV_BF_I32),
    AV_BF_ONE(av_clip, unit_scale, AV_BF_F64),
    AV_BF_ONE(av_clip, threshold, AV_BF_F64),
    AV_BF_ONE(av_clip, first_segment, AV_BF_I32),
    AV_BF_ONE(av_clip, nsegments, AV_BF_I32),
    AV_BF_ONE(av_clip, pose_dim, AV_BF_I32),
    AV_BF_ONE(av_clip, neff, AV_BF_I32),
};
static size_t clip_neff(const void *c) { return (size_t)((const av_clip *)c)->neff; }
static size_t clip_njoints(const void *c) { return (size_t)((const av_clip *)c)->njoints; }
static const av_bf_field clip_effector_fields[] = {
    AV_BF_INLINE_N(av_clip, effector, AV_BF_I32, clip_neff),
};
static const av_bf_field clip_joint_fields[] = {
    AV_BF_ARRAY(av_clip, joint_parent, AV_BF_I32, clip_njoints),
};

static const av_bf_field segment_fields[] = {
    AV_BF_ONE(av_lib_segment, clip, AV_BF_I32),
    AV_BF_ONE(av_lib_segment, first, AV_BF_I32),
    AV_BF_ONE(av_lib_segment, last, AV_BF_I32),
    AV_BF_ONE(av_lib_segment, active, AV_BF_I32),
    AV_BF_INLINE(av_lib_segment, interrupt, AV_BF_I32, AV_NINTERRUPT),
    AV_BF_ONE(av_lib_segment, next, AV_BF_I32),
    AV_BF_ONE(av_lib_segment, prev, AV_BF_I32),
    AV_BF_INLINE(av_lib_segment, raw, AV_BF_F64, AV_NPARAMS),
    AV_BF_INLINE(av_lib_segment, param, AV_BF_F64, AV_NPARAMS),
};

static size_t clip_pose_values(const void *c)
{
    return (size_t)((const av_clip *)c)->nframes * (size_t)((const av_clip *)c)->pose_dim;
}
static const av_bf_field pose_fields[] = {
    AV_BF_ARRAY(av_clip, pose, AV_BF_F32, clip_pose_values),
};

#define PUT(w, table, rec) av_bfw_record(w, table, AV_BF_NFIELDS(table), rec, 0)
#define GET(c, table, rec) av_bfc_record(c, table, AV_BF_NFIELDS(table), rec, 0, 0, NULL)
#define BYTES(table, rec) av_bf_record_bytes(table, AV_BF_NFIELDS(table), rec)

static void write_binary(const av_library *lib, const char *dir, av_bfw *w)
{
    av_bfw_init(w, KIND_LIBRARY, AV_LIBRARY_VERSION);
    av_bfw_section(w, SEC_META);
    PUT(w, meta_fields, lib);

    av_bfw_section(w, SEC_CLIPS);
    av_bfw_u32(w, (uint32_t)lib->nclips);
    for (int i = 0; i < lib->nclips; i++) {
        av_clip c = lib->clips[i]; /* a copy: the source is recorded relative to dir */
        char *source = recorded_source(&c, dir);
        if (source)
            c.source = source;
        PUT(w, clip_fields, &c);
        PUT(w, clip_effector_fields, &c);
        PUT(w, clip_joint_fields, &c);
        free(source);
    }

    av_bfw_section(w, SEC_SEGMENTS);
    av_bfw_u32(w, (uint32_t)lib->nsegments);
    for (int i = 0; i < lib->nsegments; i++)
        PUT(w, segment_fields, &lib->segments[i]);

    av_bfw_section(w, SEC_POSES);
    for (int i = 0; i < lib->nclips; i++)
        PUT(w, pose_fields, &lib->clips[i]);
}

static json_t *manifest_json(const av_library *lib)
{
    json_t *root = json_object();
    json_object_set_new(root, "format", json_string("avatar-library"));
    json_object_set_new(root, "version", json_integer(AV_LIBRARY_VERSION));
    json_object_set_new(root, "name", json_string(lib->name));
    double fps = lib->nclips ? 1.0 / lib->clips[0].frame_time : 0;
    /* BVH frame times are printed rounded (0.0333333): 30, not 30.000000030000002 */
    if (fabs(fps - round(fps)) < 1e-5 * fps)
        json_object_set_new(root, "fps", json_integer((json_int_t)round(fps)));
    else
        json_object_set_new(root, "fps", json_real(fps));
    json_t *clips = json_array();
    for (int i = 0; i < lib->nclips; i++) {
        const av_clip *c = &lib->clips[i];
        json_array_append_new(clips, json_pack("{s:s, s:s, s:i, s:f, s:f, s:i, s:i}",
                              "name", c->name, "file", c->file, "frames", c->nframes,
                              "frame_time", c->frame_time, "unit_scale", c->unit_scale,
                              "first_segment", c->first_segment,
                              "segments", c->nsegments));
    }
    json_object_set_new(root, "clips", clips);
    /* One row per segment: [clip, first frame, last frame, active, the three
     * interruption frames] (frames of the clip). */
    json_t *segs = json_array();
    for (int i = 0; i < lib->nsegments; i++) {
        const av_lib_segment *g = &lib->segments[i];
        json_array_append_new(segs, json_pack("[i, i, i, b, i, i, i]", g->clip, g->first,
                                              g->last, g->active, g->interrupt[0],
                                              g->interrupt[1], g->interrupt[2]));
    }
    json_object_set_new(root, "segment_columns",
                        json_pack("[s, s, s, s, s, s, s]", "clip", "first", "last", "active",
                                  "interrupt1", "interrupt2", "interrupt3"));
    json_object_set_new(root, "segments", segs);
    return root;
}

/* A BVH source is copied byte for byte; any other motion file (a ZEGGS
 * .npy) is converted and written as the BVH it was read as. */
static int read_clip_bvh(const av_clip *c, char **data, size_t *len, av_error *err)
{
    if (av_motion_file_is_bvh(c->source))
        return av_file_read_all(c->source, data, len, err);
    av_bvh b;
    if (av_motion_load(&b, c->source, err) != 0)
        return -1;
    *data = av_bvh_format(&b, len);
    av_bvh_free(&b);
    return *data ? 0 : av_error_set(err, "%s: out of memory", c->source);
}

static int copy_clip(const av_clip *c, const char *dir, av_error *err)
{
    char *data;
    size_t len;
    if (read_clip_bvh(c, &data, &len, err) != 0)
        return av_error_prefix(err, "copying clip '%s'", c->name);
    char *dst = av_path_join(dir, c->file);
    int rc = dst ? av_file_write_atomic(dst, data, len, err)
                 : av_error_set(err, "out of memory");
    free(dst);
    free(data);
    return rc;
}

int av_library_save(const av_library *lib, const char *dir, av_error *err)
{
    char *clips = av_path_join(dir, "clips");
    int rc = clips ? av_mkdir_p(clips, err) : av_error_set(err, "out of memory");
    free(clips);
    for (int i = 0; i < lib->nclips && rc == 0; i++)
        rc = copy_clip(&lib->clips[i], dir, err);
    if (rc != 0)
        return -1;

    json_t *m = manifest_json(lib);
    char *text = m ? json_dumps(m, JSON_COMPACT) : NULL;
    json_decref(m);
    char *mpath = av_path_join(dir, AV_LIBRARY_MANIFEST);
    rc = (text && mpath) ? av_file_write_atomic(mpath, text, strlen(text), err)
                         : av_error_set(err, "%s: out of memory", dir);
    free(text);
    free(mpath);
    if (rc != 0)
        return -1;

    av_bfw w;
    write_binary(lib, dir, &w);
    char *path = av_path_join(dir, AV_LIBRARY_FILE);
    rc = path ? av_bfw_commit(&w, path, err) : av_error_set(err, "out of memory");
    if (!path)
        av_bfw_discard(&w);
    free(path);
    return rc;
}

/* ==== Loading ==== */

static int read_meta(av_bfcur *c, av_library *lib)
{
    return GET(c, meta_fields, lib) == 0 ? 0 : -1;
}

static int read_clips(av_bfcur *c, av_library *lib, const char *path, av_error *err)
{
    uint32_t n = av_bfc_count(c, BYTES(clip_fields, NULL));
    lib->clips = calloc(n ? n : 1, sizeof *lib->clips);
    if (!lib->clips)
        return av_error_set(err, "%s: out of memory", path);
    for (uint32_t i = 0; i < n && !c->bad; i++) {
        av_clip *k = &lib->clips[i];
        lib->nclips++;
        if (GET(c, clip_fields, k) != 0)
            break;
        if (k->nframes < 0 || k->pose_dim != 3 * k->njoints || k->njoints <= 0 ||
            k->njoints > (int)((c->end - c->p) / 4) || !(k->frame_time > 0) ||
            k->nsegments < 0 || k->first_segment < 0 || k->neff < 1 ||
            k->neff > AV_MAX_EFFECTORS)
            return av_error_set(err, "%s: corrupted library: clip %u has inconsistent "
                                "sizes", path, i);
        if (GET(c, clip_effector_fields, k) != 0)
            break;
        for (int e = 0; e < k->neff; e++)
            if (k->effector[e] < 0 || k->effector[e] >= k->njoints)
                return av_error_set(err, "%s: corrupted library: clip %u effector out of "
                                    "range", path, i);
        k->joint_parent = malloc((size_t)k->njoints * sizeof *k->joint_parent);
        if (!k->joint_parent)
            return av_error_set(err, "%s: out of memory", path);
        if (GET(c, clip_joint_fields, k) != 0)
            break;
        for (int j = 0; j < k->njoints; j++)
            if (k->joint_parent[j] < -1 || k->joint_parent[j] >= j)
                return av_error_set(err, "%s: corrupted library: clip %u joint tree is "
                                    "inconsistent", path, i);
    }
    return c->bad ? av_error_set(err, "%s: corrupted library: clip table cut short", path) : 0;
}

static int check_segment(const av_library *lib, int i, const av_lib_segment *g)
{
    if (g->clip < 0 || g->clip >= lib->nclips)
        return -1;
    const av_clip *c = &lib->clips[g->clip];
    if (g->first < 0 || g->last < g->first || g->last >= c->nframes)
        return -1;
    if (i < c->first_segment || i >= c->first_segment + c->nsegments)
        return -1;
    for (int k = 0; k < AV_NINTERRUPT; k++)
        if (g->interrupt[k] < g->first || g->interrupt[k] > g->last)
            return -1;
    if (g->next < -1 || g->next >= lib->nsegments || g->prev < -1 || g->prev >= lib->nsegments)
        return -1;
    for (int p = 0; p < AV_NPARAMS; p++)
        if (!isfinite(g->raw[p]) || !isfinite(g->param[p]))
            return -1;
    return 0;
}

static int read_segments(av_bfcur *c, av_library *lib, const char *path, av_error *err)
{
    uint32_t n = av_bfc_count(c, BYTES(segment_fields, NULL));
    lib->segments = calloc(n ? n : 1, sizeof *lib->segments);
    if (!lib->segments)
        return av_error_set(err, "%s: out of memory", path);
    lib->nsegments = (int)n;
    for (uint32_t i = 0; i < n && !c->bad; i++)
        GET(c, segment_fields, &lib->segments[i]);
    if (c->bad)
        return av_error_set(err, "%s: corrupted library: segment table cut short", path);
    for (int i = 0; i < lib->nsegments; i++)
        if (check_segment(lib, i, &lib->segments[i]) != 0)
            return av_error_set(err, "%s: corrupted library: segment %d is inconsistent "
                                "with its clip", path, i);
    return 0;
}

static int read_poses(av_bfcur *c, av_library *lib, const char *path, av_error *err)
{
    for (int i = 0; i < lib->nclips; i++) {
        av_clip *k = &lib->clips[i];
        if ((size_t)(c->end - c->p) < BYTES(pose_fields, k))
            return av_error_set(err, "%s: corrupted library: poses of clip '%s' cut short",
                                path, k->name);
        size_t n = clip_pose_values(k);
        k->pose = malloc(n ? n * sizeof *k->pose : 1);
        if (!k->pose)
            return av_error_set(err, "%s: out of memory", path);
        GET(c, pose_fields, k);
    }
    return c->p == c->end ? 0
                          : av_error_set(err, "%s: corrupted library: stray pose data", path);
}

/* Sources are recorded relative to the library's directory: made usable
 * paths again (joined to the directory of file, library.avl). */
static int resolve_sources(av_library *lib, const char *file, av_error *err)
{
    char *dir = strdup(file), *slash = dir ? strrchr(dir, '/') : NULL;
    if (!dir)
        return av_error_set(err, "%s: out of memory", file);
    if (slash)
        *slash = '\0';
    for (int i = 0; i < lib->nclips; i++) {
        av_clip *k = &lib->clips[i];
        if (!k->source || k->source[0] == '/' || !slash)
            continue;
        char *abs = av_path_join(dir, k->source);
        if (!abs) {
            free(dir);
            return av_error_set(err, "%s: out of memory", file);
        }
        free(k->source);
        k->source = abs;
    }
    free(dir);
    return 0;
}

int av_library_load(av_library *lib, const char *path, av_error *err)
{
    memset(lib, 0, sizeof *lib);
    struct stat st;
    char *file = (stat(path, &st) == 0 && S_ISDIR(st.st_mode))
                     ? av_path_join(path, AV_LIBRARY_FILE) : strdup(path);
    if (!file)
        return av_error_set(err, "%s: out of memory", path);
    av_bfr r;
    av_bfcur c;
    int rc = av_bfr_open(&r, file, KIND_LIBRARY, AV_LIBRARY_VERSION, "motion library", err);
    if (rc == 0) {
        rc = av_bfr_section(&r, SEC_META, &c, err);
        if (rc == 0 && read_meta(&c, lib) != 0)
            rc = av_error_set(err, "%s: corrupted library: metadata cut short", file);
        if (rc == 0)
            rc = av_bfr_section(&r, SEC_CLIPS, &c, err);
        if (rc == 0)
            rc = read_clips(&c, lib, file, err);
        if (rc == 0)
            rc = av_bfr_section(&r, SEC_SEGMENTS, &c, err);
        if (rc == 0)
            rc = read_segments(&c, lib, file, err);
        if (rc == 0)
            rc = av_bfr_section(&r, SEC_POSES, &c, err);
        if (rc == 0)
            rc = read_poses(&c, lib, file, err);
        av_bfr_close(&r);
    }
    if (rc == 0)
        rc = resolve_sources(lib, file, err);
    free(file);
    if (rc != 0)
        av_library_free(lib);
    return rc;
}

void av_library_free(av_library *lib)
{
    for (int i = 0; i < lib->nclips; i++) {
        free(lib->clips[i].name);
        free(lib->clips[i].file);
        free(lib->clips[i].source);
        free(lib->clips[i].pose);
        free(lib->clips[i].joint_parent);
    }
    free(lib->clips);
    free(lib->segments);
    free(lib->name);
    memset(lib, 0, sizeof *lib);
}

long av_library_frames(const av_library *lib)
{
    long n = 0;
    for (int i = 0; i < lib->nclips; i++)
        n += lib->clips[i].nframes;
    return n;
}

double av_library_seconds(const av_library *lib)
{
    double s = 0;
    for (int i = 0; i < lib->nclips; i++)
        s += lib->clips[i].nframes * lib->clips[i].frame_time;
    return s;
}
