/* av_gen: the clip set of a generated library, its index and its files (see
 * av_gen.h). The presets themselves are av_gen_humanoid.c and
 * av_gen_tentacles.c. */
#include "av_gen.h"
#include "av_fileio.h"
#include "av_gen_humanoid.h"
#include "av_gen_tentacles.h"

#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const av_gen_presets[] = {"humanoid", "tentacles", NULL};

/* ==== The set ==== */

int av_gen_generate(const char *preset, const av_gen_options *opt, av_gen_set *set,
                    av_error *err)
{
    memset(set, 0, sizeof *set);
    if (!(opt->minutes >= 0) || opt->minutes > 600)
        return av_error_set(err, "generate: minutes %g is not in 0..600", opt->minutes);
    snprintf(set->preset, sizeof set->preset, "%s", preset);
    set->seed = opt->seed;
    int rc;
    if (strcmp(preset, "humanoid") == 0)
        rc = av_gen_humanoid(opt, set, err);
    else if (strcmp(preset, "tentacles") == 0)
        rc = av_gen_tentacles(opt, set, err);
    else
        rc = av_error_set(err, "generate: unknown preset '%s' (humanoid, tentacles)", preset);
    if (rc != 0)
        av_gen_set_free(set);
    return rc;
}

void av_gen_set_free(av_gen_set *set)
{
    for (int i = 0; i < set->nclips; i++)
        av_bvh_free(&set->clips[i].bvh);
    free(set->clips);
    memset(set, 0, sizeof *set);
}

double av_gen_seconds(const av_gen_set *set)
{
    double s = 0;
    for (int i = 0; i < set->nclips; i++)
        s += set->clips[i].bvh.nframes * set->clips[i].bvh.frame_time;
    return s;
}

av_gen_clip *av_gen_add_clip(av_gen_set *set, const char *base, av_error *err)
{
    if (set->nclips == set->cap) {
        int cap = set->cap ? 2 * set->cap : 64;
        av_gen_clip *c = realloc(set->clips, (size_t)cap * sizeof *c);
        if (!c) {
            av_error_set(err, "generate: out of memory for %d clips", cap);
            return NULL;
        }
        set->clips = c;
        set->cap = cap;
    }
    size_t n = strlen(base);
    int count = 1;
    for (int i = 0; i < set->nclips; i++) {
        const char *nm = set->clips[i].name;
        count += strncmp(nm, base, n) == 0 && nm[n] == '_' && strlen(nm) == n + 3;
    }
    av_gen_clip *c = &set->clips[set->nclips++];
    memset(c, 0, sizeof *c);
    snprintf(c->name, sizeof c->name, "%s_%02d", base, count);
    return c;
}

uint64_t av_gen_clip_seed(uint64_t seed, int index, int attempt)
{
    uint64_t x = seed * 0x9E3779B97F4A7C15ull + (uint64_t)index * 0xD1B54A32D192ED03ull +
                 (uint64_t)attempt * 0x8CB92BA72F3D8DD7ull;
    x ^= x >> 31;
    x *= 0xBF58476D1CE4E5B9ull;
    return x ^ (x >> 29);
}

/* ==== Index and files ==== */

static json_t *frame_range(const int r[2])
{
    return json_pack("[ii]", r[0], r[1]);
}

static json_t *clip_json(const av_gen_clip *c)
{
    json_t *o = json_object();
    json_object_set_new(o, "kind", json_string(c->kind));
    json_object_set_new(o, "hand", json_string(c->hand));
    if (c->amplitude[0])
        json_object_set_new(o, "amplitude", json_string(c->amplitude));
    if (c->speed[0])
        json_object_set_new(o, "speed", json_string(c->speed));
    if (c->height[0])
        json_object_set_new(o, "height", json_string(c->height));
    json_object_set_new(o, "frames", json_integer(c->bvh.nframes));
    if (c->nstrokes > 0)
        json_object_set_new(o, "stroke", frame_range(c->strokes[0]));
    json_t *s = json_array();
    for (int k = 0; k < c->nstrokes; k++)
        json_array_append_new(s, frame_range(c->strokes[k]));
    json_object_set_new(o, "strokes", s);
    return o;
}

char *av_gen_index_json(const av_gen_set *set)
{
    json_t *g = json_object();
    for (int i = 0; i < set->nclips; i++)
        json_object_set_new(g, set->clips[i].name, clip_json(&set->clips[i]));
    json_t *o = json_object();
    json_object_set_new(o, "format", json_string("avatar-gestures"));
    json_object_set_new(o, "version", json_integer(1));
    json_object_set_new(o, "preset", json_string(set->preset));
    json_object_set_new(o, "seed", json_integer((json_int_t)set->seed));
    double fps = set->nclips ? 1.0 / set->clips[0].bvh.frame_time : 0;
    json_object_set_new(o, "fps", json_real(fps));
    json_object_set_new(o, "effectors", json_string(set->effectors));
    json_object_set_new(o, "gestures", g);
    char *text = json_dumps(o, JSON_INDENT(1) | JSON_REAL_PRECISION(9));
    json_decref(o);
    return text;
}

int av_gen_write(const av_gen_set *set, const char *dir, av_error *err)
{
    char *src = av_path_join(dir, "src");
    if (!src)
        return av_error_set(err, "%s: out of memory", dir);
    int rc = av_mkdir_p(src, err);
    for (int i = 0; i < set->nclips && rc == 0; i++) {
        char file[96];
        snprintf(file, sizeof file, "%s.bvh", set->clips[i].name);
        char *path = av_path_join(src, file);
        rc = path ? av_bvh_save(&set->clips[i].bvh, path, err)
                  : av_error_set(err, "%s: out of memory", dir);
        free(path);
    }
    free(src);
    if (rc != 0)
        return -1;
    char *text = av_gen_index_json(set);
    char *path = av_path_join(dir, "gestures.json");
    if (!text || !path)
        rc = av_error_set(err, "%s: out of memory", dir);
    else {
        size_t n = strlen(text);
        text[n] = '\n'; /* json_dumps leaves room for the NUL we overwrite */
        rc = av_file_write_atomic(path, text, n + 1, err);
    }
    free(text);
    free(path);
    return rc;
}

void av_gen_library_options(const av_gen_set *set, av_library_options *opt)
{
    memset(opt, 0, sizeof *opt);
    opt->seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
    opt->smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
    opt->traj.effectors = set->effectors[0] ? set->effectors : NULL;
    opt->traj.unit_scale = 0.01; /* the presets author in centimetres */
}

int av_gen_build(const av_gen_set *set, const char *dir, const char *name,
                 const av_norm *norm, av_progress_fn progress, void *ud, av_library *lib,
                 av_error *err)
{
    memset(lib, 0, sizeof *lib);
    if (av_gen_write(set, dir, err) != 0)
        return -1;
    av_library_options opt;
    av_gen_library_options(set, &opt);
    char *src = av_path_join(dir, "src");
    opt.name = name ? name : "library";
    opt.norm = norm;
    const char *inputs[1] = {src};
    int rc = src ? av_library_build(inputs, 1, &opt, progress, ud, lib, err)
                             : av_error_set(err, "%s: out of memory", dir);
    if (rc == 0)
        rc = av_library_save(lib, dir, err);
    if (rc != 0)
        av_library_free(lib);
    free(src);
    return rc;
}
