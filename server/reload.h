/* reload: SIGHUP — read the config again and move rooms to changed files
 * without dropping a session.
 *
 * The config is read (srv->read_config) and every room's files whose identity
 * changed (avd_resources_identity: the controller's SHA-256, model and
 * library paths) are loaded on libuv's thread pool, so the loop keeps
 * serving. Then, on the loop thread, all or nothing: if the config or any
 * file fails, the error is logged naming it, avatar_reloads_total{result=
 * "failed"} counts it and nothing changes. Otherwise each changed room takes
 * its new resources: new joiners get them at once, every speaker switches at
 * its next decision (avd_workers_switch → av_gesture_switch), and when the
 * library changed every listener gets a fresh `welcome` (PROTOCOL.md,
 * "welcome again") and no event of the old library is sent after it. Rooms
 * new in the config are opened; rooms gone from it are retired (no new
 * joins, freed once empty). Settings that cannot change live (listen, port,
 * workers, web_root, tls) are logged as needing a restart and keep their
 * running values.
 */
#ifndef AVD_RELOAD_H
#define AVD_RELOAD_H

#include "server.h"

/* Starts handling SIGHUP on the started server's loop, and plugs into its
 * housekeeping and shutdown (server.h: on_housekeeping, on_stopping). */
void avd_reload_init(avd_server *srv);
/* Frees retired rooms that have emptied (the server's housekeeping, through
 * on_housekeeping). */
void avd_reload_housekeeping(avd_server *srv);

#endif
