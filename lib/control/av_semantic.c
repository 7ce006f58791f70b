/* av_semantic: gesture names, strokes and the entry table (see av_semantic.h). */
#include "av_semantic.h"
#include "av_fileio.h"

#include <float.h>
#include <jansson.h>
#include <stdlib.h>
#include <string.h>

#define E AV_MAX_ENDPOINTS

/* ==== Names ==== */

void av_sem_clip_gesture(const char *clip_name, char *out, size_t cap)
{
    const char *s = clip_name;
    if (strncmp(s, "dataset-", 8) == 0 && strchr(s, '_'))
        s = strchr(s, '_') + 1;
    size_t n = strcspn(s, "_");
    if (n >= cap)
        n = cap - 1;
    memcpy(out, s, n);
    out[n] = '\0';
}

static int clip_is(const av_library *lib, int c, const char *name)
{
    char g[AV_SEM_NAME_MAX];
    av_sem_clip_gesture(lib->clips[c].name, g, sizeof g);
    return strcmp(g, name) == 0;
}

static int has_name(char (*names)[AV_SEM_NAME_MAX], int n, const char *name)
{
    for (int i = 0; i < n; i++)
        if (strcmp(names[i], name) == 0)
            return 1;
    return 0;
}

int av_sem_parse_list(const av_library *lib, const char *list,
                      char (**names_out)[AV_SEM_NAME_MAX], int *n_out, av_error *err)
{
    char (*names)[AV_SEM_NAME_MAX] = calloc((size_t)lib->nclips + 1, sizeof *names);
    int n = 0;
    if (!names)
        return av_error_set(err, "out of memory");
    if (strcmp(list, "all") == 0) {
        for (int c = 0; c < lib->nclips; c++) {
            char g[AV_SEM_NAME_MAX];
            av_sem_clip_gesture(lib->clips[c].name, g, sizeof g);
            if (strcmp(g, "idle") && strcmp(g, "beat") && g[0] && !has_name(names, n, g))
                snprintf(names[n++], AV_SEM_NAME_MAX, "%s", g);
        }
    } else {
        for (const char *p = list; *p;) {
            size_t len = strcspn(p, ",");
            char g[AV_SEM_NAME_MAX];
            int found = 0;
            snprintf(g, sizeof g, "%.*s", (int)(len < sizeof g ? len : sizeof g - 1), p);
            for (int c = 0; c < lib->nclips && !found; c++)
                found = clip_is(lib, c, g);
            if (!found || len >= sizeof g) {
                free(names);
                return av_error_set(err, "gesture '%.*s': no clip of library '%s' is named "
                                    "so (clip names start with the gesture name)", (int)len,
                                    p, lib->name);
            }
            if (!has_name(names, n, g) && n < lib->nclips)
                snprintf(names[n++], AV_SEM_NAME_MAX, "%s", g);
            p += len + (p[len] == ',');
        }
    }
    *names_out = names;
    *n_out = n;
    return 0;
}

/* ==== Strokes ==== */

int av_sem_read_strokes(const char *library_dir, const av_library *lib, int *stroke_frame,
                        av_error *err)
{
    for (int c = 0; c < lib->nclips; c++)
        stroke_frame[c] = -1;
    char *path = av_path_join(library_dir, "gestures.json");
    if (!path)
        return av_error_set(err, "out of memory");
    FILE *f = fopen(path, "rb");
    if (!f) {
        free(path);
        return 0; /* not a generated library: strokes come from the segments */
    }
    fclose(f);
    json_error_t je;
    json_t *root = json_load_file(path, 0, &je);
    json_t *g = root ? json_object_get(root, "gestures") : NULL;
    if (!json_is_object(g)) {
        av_error_set(err, "%s:%d: not a gestures file (%s)", path, je.line,
                     root ? "no \"gestures\" object" : je.text);
        json_decref(root);
        free(path);
        return -1;
    }
    for (int c = 0; c < lib->nclips; c++) {
        json_t *s = json_object_get(json_object_get(g, lib->clips[c].name), "stroke");
        json_t *first = json_array_get(s, 0);
        if (json_is_integer(first) && json_integer_value(first) >= 0 &&
            json_integer_value(first) < lib->clips[c].nframes)
            stroke_frame[c] = (int)json_integer_value(first);
    }
    json_decref(root);
    free(path);
    return 0;
}

/* The start of the clip's fastest active segment (its first if none is). */
static int fastest_active(const av_library *lib, int c)
{
    const av_clip *clip = &lib->clips[c];
    int best = clip->first_segment;
    double v = -DBL_MAX;
    for (int a = clip->first_segment; a < clip->first_segment + clip->nsegments; a++) {
        const av_lib_segment *s = &lib->segments[a];
        if (s->active && s->raw[AV_P_V] > v)
            v = s->raw[AV_P_V], best = a;
    }
    return lib->segments[best].first;
}

/* ==== Entry table ==== */

void av_sem_locate(const av_library *lib, const int *nend, const int *end_frame, int clip,
                   int f, int *segment, int *end_point)
{
    const av_clip *c = &lib->clips[clip];
    int a = c->first_segment;
    while (a + 1 < c->first_segment + c->nsegments && lib->segments[a].last < f)
        a++;
    int k = 0;
    while (k + 1 < nend[a] && end_frame[a * E + k] < f)
        k++;
    *segment = a;
    *end_point = k;
}

static int add_instances(av_semantic *sem, const av_library *lib, const int *stroke_frame)
{
    sem->inst_start = malloc((size_t)(sem->ngestures + 1) * sizeof *sem->inst_start);
    sem->inst = malloc((size_t)(lib->nclips ? lib->nclips : 1) * sizeof *sem->inst);
    if (!sem->inst_start || !sem->inst)
        return -1;
    for (int g = 0; g < sem->ngestures; g++) {
        sem->inst_start[g] = sem->ninst;
        for (int c = 0; c < lib->nclips; c++) {
            if (!clip_is(lib, c, sem->names[g]))
                continue;
            const av_clip *clip = &lib->clips[c];
            int sf = stroke_frame && stroke_frame[c] >= 0 ? stroke_frame[c] : fastest_active(lib, c);
            int back = (int)(sem->window_fraction * clip->nframes);
            av_sem_instance *in = &sem->inst[sem->ninst++];
            in->gesture = g;
            in->clip = c;
            in->stroke_frame = sf;
            in->window_first = sf - back > 0 ? sf - back : 0;
            in->stroke_segment = clip->first_segment;
            for (int a = clip->first_segment; a < clip->first_segment + clip->nsegments; a++)
                if (lib->segments[a].first <= sf && sf <= lib->segments[a].last)
                    in->stroke_segment = a;
        }
    }
    sem->inst_start[sem->ngestures] = sem->ninst;
    return 0;
}

/* For every end point (a, k) and instance: the window frame closest in pose
 * to where a stands at k, and S' = w_pose × that distance (+ the interruption
 * penalty when k is not a's last end point). */
static int fill_entries(av_semantic *sem, const av_succ *succ)
{
    int total = 0;
    for (int q = 0; q < sem->ninst; q++)
        total += sem->inst[q].stroke_frame - sem->inst[q].window_first + 1;
    float *poses = malloc((size_t)(total ? total : 1) * succ->fdim * sizeof *poses);
    if (!poses)
        return -1;
    for (int q = 0, o = 0; q < sem->ninst; q++)
        for (int f = sem->inst[q].window_first; f <= sem->inst[q].stroke_frame; f++, o++)
            av_succ_pose_at(succ, sem->inst[q].clip, f, poses + (size_t)o * succ->fdim);
    for (int r = 0; r < sem->nrows; r++) {
        int a = r / E, k = r % E;
        int32_t *ef = sem->entry_frame + (size_t)r * sem->ninst;
        float *es = sem->entry_S + (size_t)r * sem->ninst;
        if (k >= succ->nend[a]) {
            for (int q = 0; q < sem->ninst; q++)
                ef[q] = sem->inst[q].window_first, es[q] = FLT_MAX;
            continue;
        }
        const float *from = succ->end_pose + ((size_t)a * E + k) * succ->fdim;
        double pen = k + 1 < succ->nend[a] ? succ->p.interrupt_penalty : 0;
        for (int q = 0, o = 0; q < sem->ninst; q++) {
            double best = DBL_MAX;
            int bf = sem->inst[q].window_first;
            for (int f = sem->inst[q].window_first; f <= sem->inst[q].stroke_frame; f++, o++) {
                double d = av_succ_pose_distance(succ, from, poses + (size_t)o * succ->fdim);
                if (d < best)
                    best = d, bf = f;
            }
            ef[q] = bf;
            es[q] = (float)(succ->p.w_pose * best + pen);
        }
    }
    free(poses);
    return 0;
}

int av_semantic_build(av_semantic *sem, const av_succ *succ, char (*names)[AV_SEM_NAME_MAX],
                      int n, const int *stroke_frame, double window_fraction, av_error *err)
{
    memset(sem, 0, sizeof *sem);
    const av_library *lib = succ->lib;
    sem->window_fraction = window_fraction > 0 ? window_fraction : AV_SEM_WINDOW_FRACTION;
    sem->ngestures = n;
    sem->nrows = lib->nsegments * E;
    sem->names = malloc((size_t)(n ? n : 1) * sizeof *sem->names);
    int rc = sem->names ? 0 : -1;
    if (rc == 0)
        memcpy(sem->names, names, (size_t)n * sizeof *sem->names);
    if (rc == 0)
        rc = add_instances(sem, lib, stroke_frame);
    if (rc == 0) {
        size_t cells = (size_t)sem->nrows * (sem->ninst ? sem->ninst : 1);
        sem->entry_frame = malloc(cells * sizeof *sem->entry_frame);
        sem->entry_S = malloc(cells * sizeof *sem->entry_S);
        rc = sem->entry_frame && sem->entry_S ? fill_entries(sem, succ) : -1;
    }
    if (rc != 0) {
        av_semantic_free(sem);
        return av_error_set(err, "out of memory for the entry table of %d gestures", n);
    }
    return 0;
}

void av_semantic_free(av_semantic *sem)
{
    free(sem->names);
    free(sem->inst_start);
    free(sem->inst);
    free(sem->entry_frame);
    free(sem->entry_S);
    memset(sem, 0, sizeof *sem);
}
