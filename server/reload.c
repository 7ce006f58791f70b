/* reload: SIGHUP, config and controller files re-read live (see reload.h). */
#include "reload.h"
#include "http.h"
#include "keywords.h"
#include "log.h"
#include "metrics.h"
#include "session.h"

#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* One reload: read and loaded on the thread pool, applied on the loop. */
typedef struct job {
    uv_work_t req;
    avd_server *srv;
    int ok;
    av_error err;
    avd_config *cfg;
    int nknown;                                 /* identities loaded at SIGHUP */
    char known[AVD_RES_MAX][AVD_RES_IDENTITY];
    int n;                                      /* cfg->rooms, then default_room */
    char id[AVD_MAX_ROOMS + 1][AVD_RES_IDENTITY];
    avd_resources *fresh[AVD_MAX_ROOMS + 1];    /* loaded for this reload (NULL: known) */
} job;

static const avd_room_config *job_room(const job *j, int i)
{
    return i < j->cfg->nrooms ? &j->cfg->rooms[i] : &j->cfg->default_room;
}

static int job_knows(const job *j, int i)
{
    for (int k = 0; k < j->nknown; k++)
        if (strcmp(j->known[k], j->id[i]) == 0)
            return 1;
    for (int k = 0; k < i; k++)
        if (strcmp(j->id[k], j->id[i]) == 0)
            return 1; /* loaded (or known) for an earlier room */
    return 0;
}

static void job_free(job *j)
{
    for (int i = 0; i < j->n; i++)
        avd_resources_put(j->fresh[i]);
    if (j->cfg) {
        avd_config_free(j->cfg);
        free(j->cfg);
    }
    free(j);
}

/* ==== On the thread pool: read and load ==== */

static void work(uv_work_t *req)
{
    job *j = req->data;
    if (j->srv->read_config(j->cfg, j->srv->read_config_ud, &j->err) != 0)
        return;
    j->n = j->cfg->nrooms + (j->cfg->create_rooms ? 1 : 0);
    for (int i = 0; i < j->n; i++) {
        const avd_room_config *rc = job_room(j, i);
        if (avd_resources_identity(rc, j->id[i], &j->err) != 0) {
            av_error_prefix(&j->err, "room '%s'", rc->name ? rc->name : "(default)");
            return;
        }
        if (job_knows(j, i))
            continue;
        if (!(j->fresh[i] = avd_resources_load(rc, &j->err)))
            return;
    }
    j->ok = 1;
}

/* ==== On the loop: apply ==== */

/* The resources for room config i, with a reference for the caller. */
static avd_resources *resolve(job *j, int i)
{
    avd_resources *r = avd_resources_find(j->id[i]);
    for (int k = 0; !r && k < j->n; k++)
        if (j->fresh[k] && strcmp(j->id[k], j->id[i]) == 0)
            (r = j->fresh[k])->refs++;
    if (!r) { /* known at SIGHUP, freed since: load it here */
        av_error err;
        if (!(r = avd_resources_load(job_room(j, i), &err)))
            avd_error("reload: %s; the room keeps its files", err.msg);
        else
            avd_resources_adopt(r);
    }
    return r;
}

static void switch_room(avd_server *srv, avd_room *room, avd_resources *res)
{
    avd_resources *old = avd_room_res(room);
    int lib_changed = strcmp(old->library_hash, res->library_hash) != 0;
    if (strcmp(old->library_dir, res->library_dir) != 0 &&
        avd_http_mounts_set_library(srv->mounts, avd_room_created(room) ? "_default" : avd_room_name(room),
                                    res->library_dir) != 0)
        avd_error("reload: room '%s': cannot serve the new library %s", avd_room_name(room),
                  res->library_dir);
    avd_room_set_res(room, res);
    int speakers = 0;
    /* by the room's avatars, not the open sessions: a gateway's stream
     * (gateway.h) speaks through a session with no socket, never listed there */
    for (int i = 0; i < avd_room_navatars(room); i++) {
        avd_session *owner = avd_room_avatar(room, i)->owner; /* NULL: remote (cluster.h) */
        if (owner && avd_session_speaker(owner)) {
            avd_workers_switch(srv->host.workers, avd_session_speaker(owner), res);
            speakers++;
        }
    }
    if (lib_changed) {
        /* What the avatars play now is of the old library: the next events say.
         * Events of it still waiting for their lane would follow the new
         * welcome with old segment ids: they go. */
        for (int i = 0; i < avd_room_navatars(room); i++)
            avd_room_avatar(room, i)->has_state = 0;
        avd_room_drop_pending(room);
        for (int i = 0; i < srv->host.nsessions; i++)
            if (avd_session_room(srv->sessions[i]) == room && avd_session_listens(srv->sessions[i]))
                avd_session_welcome(srv->sessions[i]);
    }
    avd_info("room '%s': now on controller %s (library %s%s); %d speakers switch at their "
             "next decision", avd_room_name(room), res->controller_path, res->library_dir,
             lib_changed ? ", changed: listeners welcomed again" : ", unchanged", speakers);
    avd_resources_put(old);
}

static avd_room *find_room(avd_server *srv, const char *name)
{
    for (int i = 0; i < srv->nrooms; i++)
        if (strcmp(avd_room_name(srv->rooms[i]), name) == 0)
            return srv->rooms[i];
    return NULL;
}

static void apply_room(avd_server *srv, job *j, int i)
{
    const avd_room_config *rc = &j->cfg->rooms[i];
    avd_resources *res = resolve(j, i);
    if (!res)
        return;
    avd_room *room = find_room(srv, rc->name);
    if (!room) {
        room = avd_server_add_room(srv, rc->name, res, rc->voice_relay);
        if (!room || avd_http_mounts_set_library(srv->mounts, rc->name, res->library_dir) != 0)
            avd_error("reload: cannot open room '%s' (out of memory)", rc->name);
        if (!room) {
            avd_resources_put(res);
            return;
        }
        av_error e = {0};
        avd_room_set_keywords(room, avd_keywords_room_new(rc, avd_room_name(room), &res->ctl, &e));
        if (!avd_room_keywords_get(room) && e.msg[0])
            avd_error("reload: room '%s': %s (it spots no keywords)", rc->name, e.msg);
        avd_info("room '%s' opened (new in the config)", rc->name);
        return;
    }
    if (avd_room_retired(room))
        avd_info("room '%s' is back in the config: open for joins again", avd_room_name(room));
    avd_room_set_retired(room, 0);
    if (avd_room_created(room)) { /* made on a join, now in the config: its own library URL */
        char *url = malloc(strlen(rc->name) + 16);
        if (url) {
            sprintf(url, "/library/%s/", rc->name);
            avd_room_set_library_url(room, url);
            avd_http_mounts_set_library(srv->mounts, rc->name, avd_room_res(room)->library_dir);
        }
        avd_room_set_created(room, 0);
    }
    avd_room_set_voice_relay(room, rc->voice_relay);
    if (avd_room_res(room) == res)
        avd_resources_put(res);
    else
        switch_room(srv, room, res);
}

static void apply_default(avd_server *srv, job *j)
{
    avd_resources *res = j->cfg->create_rooms ? resolve(j, j->cfg->nrooms) : NULL;
    if (j->cfg->create_rooms && !res)
        return;
    avd_resources *old = srv->default_res;
    srv->default_res = res;
    if (res && res != old && (!old || strcmp(old->library_dir, res->library_dir) != 0) &&
        avd_http_mounts_set_library(srv->mounts, "_default", res->library_dir) != 0)
        avd_error("reload: cannot serve the default room's library");
    if (res && old && res != old) {
        for (int i = 0; i < srv->nrooms; i++)
            if (avd_room_created(srv->rooms[i])) {
                res->refs++;
                switch_room(srv, srv->rooms[i], res);
            }
    }
    avd_resources_put(old);
}

/* Rooms gone from the config take no new joins and close once empty. */
static void retire_missing(avd_server *srv, const avd_config *cfg)
{
    for (int i = 0; i < srv->nrooms; i++) {
        avd_room *r = srv->rooms[i];
        int keep = avd_room_created(r) ? cfg->create_rooms : avd_config_room(cfg, avd_room_name(r)) != NULL;
        if (keep || avd_room_retired(r))
            continue;
        avd_room_set_retired(r, 1);
        avd_info("room '%s' is no longer in the config: no new joins; it closes when its %d "
                 "members have left", avd_room_name(r), avd_room_nmembers(r));
    }
}

static int str_differs(const char *a, const char *b)
{
    return (!a != !b) || (a && strcmp(a, b) != 0);
}

static void keep_str(const char *key, char **now, char *const *was)
{
    if (!str_differs(*now, *was))
        return;
    avd_warn("reload: '%s' changed: it needs a restart; keeping '%s'", key, *was ? *was : "");
    free(*now);
    *now = *was ? strdup(*was) : NULL;
}

static void keep_int(const char *key, int *now, int was)
{
    if (*now == was)
        return;
    avd_warn("reload: '%s' changed (%d): it needs a restart; keeping %d", key, *now, was);
    *now = was;
}

/* What the listener, the vhost and the threads were made with stays. */
static void keep_restart_settings(const avd_config *was, avd_config *now)
{
    keep_str("listen", &now->listen, &was->listen);
    keep_int("port", &now->port, was->port);
    keep_int("workers", &now->workers, was->workers);
    keep_str("web_root", &now->web_root, &was->web_root);
    keep_str("tls.cert", &now->tls_cert, &was->tls_cert);
    keep_str("tls.key", &now->tls_key, &was->tls_key);
    for (int i = was->nrtp_listen; i < now->nrtp_listen; i++) { /* rtp_ingest.c's sockets */
        free(now->rtp_listen[i]);
        now->rtp_listen[i] = NULL;
    }
    keep_int("rtp.listen (the number of addresses)", &now->nrtp_listen, was->nrtp_listen);
    for (int i = 0; i < now->nrtp_listen; i++)
        keep_str("rtp.listen", &now->rtp_listen[i], &was->rtp_listen[i]);
}

static void apply(avd_server *srv, job *j)
{
    keep_restart_settings(srv->host.cfg, j->cfg);
    for (int i = 0; i < j->n; i++)
        if (j->fresh[i])
            avd_resources_adopt(j->fresh[i]);
    for (int i = 0; i < j->cfg->nrooms; i++)
        apply_room(srv, j, i);
    apply_default(srv, j);
    retire_missing(srv, j->cfg);
    avd_config *old = srv->reloaded_cfg;
    srv->host.cfg = srv->reloaded_cfg = j->cfg;
    srv->adm.cfg = srv->host.cfg;
    j->cfg = NULL;
    if (old) {
        avd_config_free(old);
        free(old);
    }
    avd_log_set_level(srv->host.cfg->log_level);
}

static void after_work(uv_work_t *req, int status)
{
    job *j = req->data;
    avd_server *srv = j->srv;
    srv->reloading = 0;
    if (status == 0 && !srv->host.stopping) {
        if (j->ok) {
            apply(srv, j);
            atomic_fetch_add(&avd_stats.reloads_ok, 1);
            avd_info("reload done: %d rooms", srv->nrooms);
        } else {
            atomic_fetch_add(&avd_stats.reloads_failed, 1);
            avd_error("reload failed: %s; the running config and files stay", j->err.msg);
        }
    }
    job_free(j);
}

/* ==== Signal, stale events, retired rooms ==== */

static void on_sighup(uv_signal_t *h, int signum)
{
    (void)signum;
    avd_server *srv = h->data;
    if (srv->host.stopping)
        return;
    if (!srv->read_config) {
        avd_warn("SIGHUP: this server was started without a config reader; nothing to reload");
        return;
    }
    if (srv->reloading) {
        avd_warn("SIGHUP: a reload is still running; send it again when it is done");
        return;
    }
    job *j = calloc(1, sizeof *j);
    if (j)
        j->cfg = calloc(1, sizeof *j->cfg);
    if (!j || !j->cfg) {
        free(j);
        avd_error("SIGHUP: out of memory; nothing reloaded");
        return;
    }
    j->srv = srv;
    j->req.data = j;
    j->nknown = avd_resources_identities(j->known, AVD_RES_MAX);
    avd_info("SIGHUP: reloading the config and the rooms' files");
    srv->reloading = 1;
    if (uv_queue_work(&srv->loop, &j->req, work, after_work) != 0) {
        srv->reloading = 0;
        job_free(j);
        avd_error("SIGHUP: cannot start the reload");
    }
}

static void closed(uv_handle_t *h) { (void)h; }

static void stop(avd_server *srv)
{
    uv_signal_stop(&srv->sighup);
    uv_close((uv_handle_t *)&srv->sighup, closed);
}

void avd_reload_init(avd_server *srv)
{
    srv->on_housekeeping = avd_reload_housekeeping;
    srv->on_stopping = stop;
    uv_signal_init(&srv->loop, &srv->sighup);
    srv->sighup.data = srv;
    uv_signal_start(&srv->sighup, on_sighup, SIGHUP);
}


void avd_reload_housekeeping(avd_server *srv)
{
    for (int i = 0; i < srv->nrooms; i++) {
        avd_room *r = srv->rooms[i];
        if (!avd_room_retired(r) || avd_room_nmembers(r))
            continue;
        avd_info("room '%s' closed (retired and empty)", avd_room_name(r));
        if (avd_room_keywords_get(r)) {
            avd_room_keywords **k = realloc(srv->old_keywords,
                                            (size_t)(srv->nold_keywords + 1) * sizeof *k);
            if (k) {
                srv->old_keywords = k;
                k[srv->nold_keywords++] = avd_room_keywords_get(r);
                avd_room_set_keywords(r, NULL);
            }
        }
        srv->rooms[i--] = srv->rooms[--srv->nrooms];
        avd_room_free(r);
    }
}
