/* gesture_fixture.h: the default controller, model and library loaded for
 * av_gesture tests (AVATAR_FIXTURE_CONTROLLER, AVATAR_FIXTURE_MODEL, set by
 * meson), and a synthetic voice to feed them. */
#ifndef GESTURE_FIXTURE_H
#define GESTURE_FIXTURE_H

#include "av_test.h"
#include "av_gesture.h"

#include <math.h>

typedef struct files { av_controller ctl; av_model model; av_library lib; char *dir; } files;

static inline int load(files *f, const char *ctl, const char *model)
{
    av_error err;
    if (av_controller_load(&f->ctl, ctl, &err) != 0 || av_model_load(&f->model, model, &err) != 0) {
        CHECK(0, "load: %s", err.msg);
        return -1;
    }
    f->dir = av_controller_library_dir(&f->ctl, ctl);
    if (av_library_load(&f->lib, f->dir, &err) != 0) {
        CHECK(0, "library: %s", err.msg);
        return -1;
    }
    return 0;
}

/* The fixture meson names (AVATAR_FIXTURE_CONTROLLER, _MODEL); exits 1
 * when run outside meson. */
static inline int load_fixture(files *f)
{
    const char *ctl = getenv("AVATAR_FIXTURE_CONTROLLER"), *model = getenv("AVATAR_FIXTURE_MODEL");
    if (!ctl || !model) {
        fprintf(stderr, "FAIL: run through meson (the fixture paths are unset)\n");
        exit(1);
    }
    return load(f, ctl, model);
}

static inline void unload(files *f)
{
    av_library_free(&f->lib);
    av_model_free(&f->model);
    av_controller_free(&f->ctl);
    free(f->dir);
}

/* 20 ms of syllable-like 150 Hz bursts at stream time t. */
static inline void voice(float *pcm, double t)
{
    for (int i = 0; i < 320; i++) {
        double s = t + i / 16000.0, ph = fmod(s, 0.25);
        pcm[i] = ph < 0.15 ? (float)(0.3 * sin(2 * M_PI * 150 * s) * sin(M_PI * ph / 0.15)) : 0;
    }
}

#endif
