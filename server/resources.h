/* resources: what a room runs on — its model, controller and library, loaded
 * once, checked against each other (the controller must have been built for
 * this model and this library), and shared read-only by every speaker of the
 * room on every worker thread.
 *
 * Reference-counted on the loop thread: each room holds one reference and
 * each speaker on a worker one more, so after a reload the old files stay
 * in memory until the last speaker has switched away from them. Loading
 * alone (avd_resources_load, avd_resources_identity) touches no shared
 * state and may run on any thread; the rest is the loop thread's.
 */
#ifndef AVD_RESOURCES_H
#define AVD_RESOURCES_H

#include "av_controller.h"
#include "av_hash.h"
#include "av_library.h"
#include "av_model.h"
#include "config.h"

#define AVD_RES_IDENTITY AV_HASH_HEX
#define AVD_RES_MAX 64               /* distinct resources loaded at once */

typedef struct avd_resources {
    char *controller_path;
    char *library_dir;
    char library_hash[AV_HASH_HEX + 8]; /* "sha256:" + hex of library.avl, for clients */
    av_model model;
    av_controller ctl;
    av_library lib;
    double fps;
    char identity[AVD_RES_IDENTITY];  /* what a reload compares (avd_resources_identity) */
    int refs;                        /* rooms and speakers using it */
} avd_resources;

/* Loads (or finds already loaded) the files of a room config. */
avd_resources *avd_resources_get(const avd_room_config *rc, av_error *err);
void avd_resources_put(avd_resources *r);

/* What identifies a room config's files without loading them: a SHA-256 of
 * the controller file's SHA-256 (which pins its model's and library's
 * hashes) and the model and library paths. Two configs with equal identities load the
 * same resources. Any thread. */
int avd_resources_identity(const avd_room_config *rc, char out[AVD_RES_IDENTITY], av_error *err);
/* Loads a room config's files afresh, checked, with one reference, not yet
 * shared (avd_resources_adopt); any thread. NULL and err on failure. */
avd_resources *avd_resources_load(const avd_room_config *rc, av_error *err);
/* Makes freshly loaded resources findable by avd_resources_find (loop thread). */
void avd_resources_adopt(avd_resources *r);
/* The identities of every loaded resources (loop thread); returns how many. */
int avd_resources_identities(char (*out)[AVD_RES_IDENTITY], int max);
/* The loaded resources with this identity, with one more reference; NULL if none. */
avd_resources *avd_resources_find(const char *identity);

#endif
