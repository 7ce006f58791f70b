/* resources: what a room runs on — its model, controller and library, loaded
 * once, checked against each other (the controller must have been built for
 * this model and this library), and shared read-only by every speaker of the
 * room on every worker thread. Loaded and freed on the loop thread.
 */
#ifndef AVD_RESOURCES_H
#define AVD_RESOURCES_H

#include "av_controller.h"
#include "av_hash.h"
#include "av_library.h"
#include "av_model.h"
#include "config.h"

typedef struct avd_resources {
    char *controller_path;
    char *library_dir;
    char library_hash[AV_HASH_HEX];  /* of library.avl: announced to clients */
    av_model model;
    av_controller ctl;
    av_library lib;
    double fps;
    int refs;                        /* rooms using it */
} avd_resources;

/* Loads (or finds already loaded) the files of a room config. */
avd_resources *avd_resources_get(const avd_room_config *rc, av_error *err);
void avd_resources_put(avd_resources *r);

#endif
