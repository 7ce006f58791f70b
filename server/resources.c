/* resources: loading and sharing rooms' model/controller/library (see resources.h). */
#include "resources.h"
#include "av_fileio.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_LOADED AVD_RES_MAX
static avd_resources *loaded[MAX_LOADED];

static int load(avd_resources *r, const avd_room_config *rc, av_error *err)
{
    if (av_controller_load(&r->ctl, rc->controller, err) != 0)
        return -1;
    if (av_controller_check_model(&r->ctl, rc->model, err) != 0)
        return -1;
    if (av_model_load(&r->model, rc->model, err) != 0)
        return -1;
    r->library_dir = rc->library ? strdup(rc->library)
                                 : av_controller_library_dir(&r->ctl, rc->controller);
    if (!r->library_dir)
        return av_error_set(err, "out of memory");
    if (av_controller_check_library(&r->ctl, r->library_dir, err) != 0)
        return -1;
    if (av_library_load(&r->lib, r->library_dir, err) != 0)
        return -1;
    if (r->lib.nsegments != r->ctl.N || r->model.K != r->ctl.K)
        return av_error_set(err, "%s: the controller does not match its library or model "
                            "(segments %d vs %d, states %d vs %d)", rc->controller,
                            r->ctl.N, r->lib.nsegments, r->ctl.K, r->model.K);
    char *avl = av_path_join(r->library_dir, AV_LIBRARY_FILE);
    char hex[AV_HASH_HEX];
    int rc2 = avl ? av_sha256_file(avl, hex, err) : -1;
    snprintf(r->library_hash, sizeof r->library_hash, "sha256:%s", hex);
    free(avl);
    r->fps = r->lib.nclips ? 1.0 / r->lib.clips[0].frame_time : 30;
    return rc2;
}

static void unload(avd_resources *r)
{
    av_model_free(&r->model);
    av_controller_free(&r->ctl);
    av_library_free(&r->lib);
    free(r->controller_path);
    free(r->library_dir);
    free(r);
}

int avd_resources_identity(const avd_room_config *rc, char out[AVD_RES_IDENTITY], av_error *err)
{
    char hex[AV_HASH_HEX];
    if (av_sha256_file(rc->controller, hex, err) != 0)
        return -1;
    size_t n = strlen(hex) + strlen(rc->model) + (rc->library ? strlen(rc->library) : 0) + 3;
    char *key = malloc(n);
    if (!key)
        return av_error_set(err, "out of memory");
    snprintf(key, n, "%s|%s|%s", hex, rc->model, rc->library ? rc->library : "");
    av_sha256_hex(key, strlen(key), out);
    free(key);
    return 0;
}

avd_resources *avd_resources_load(const avd_room_config *rc, av_error *err)
{
    avd_resources *r = calloc(1, sizeof *r);
    if (!r || !(r->controller_path = strdup(rc->controller))) {
        free(r);
        av_error_set(err, "out of memory");
        return NULL;
    }
    if (avd_resources_identity(rc, r->identity, err) != 0 || load(r, rc, err) != 0) {
        av_error_prefix(err, "room '%s'", rc->name ? rc->name : "(default)");
        unload(r);
        return NULL;
    }
    r->refs = 1;
    return r;
}

static int free_slot(void)
{
    for (int i = 0; i < MAX_LOADED; i++)
        if (!loaded[i])
            return i;
    return -1;
}

void avd_resources_adopt(avd_resources *r)
{
    int slot = free_slot();
    if (slot >= 0) /* else it is shared by fewer rooms, that is all */
        loaded[slot] = r;
}

int avd_resources_identities(char (*out)[AVD_RES_IDENTITY], int max)
{
    int n = 0;
    for (int i = 0; i < MAX_LOADED && n < max; i++)
        if (loaded[i])
            memcpy(out[n++], loaded[i]->identity, AVD_RES_IDENTITY);
    return n;
}

avd_resources *avd_resources_find(const char *identity)
{
    for (int i = 0; i < MAX_LOADED; i++)
        if (loaded[i] && strcmp(loaded[i]->identity, identity) == 0) {
            loaded[i]->refs++;
            return loaded[i];
        }
    return NULL;
}

avd_resources *avd_resources_get(const avd_room_config *rc, av_error *err)
{
    char id[AVD_RES_IDENTITY];
    if (avd_resources_identity(rc, id, err) != 0) {
        av_error_prefix(err, "room '%s'", rc->name ? rc->name : "(default)");
        return NULL;
    }
    avd_resources *r = avd_resources_find(id);
    if (r)
        return r;
    if (free_slot() < 0) {
        av_error_set(err, "more than %d distinct controllers", MAX_LOADED);
        return NULL;
    }
    r = avd_resources_load(rc, err);
    if (r)
        avd_resources_adopt(r);
    return r;
}

void avd_resources_put(avd_resources *r)
{
    if (!r || --r->refs > 0)
        return;
    for (int i = 0; i < MAX_LOADED; i++)
        if (loaded[i] == r)
            loaded[i] = NULL;
    unload(r);
}
