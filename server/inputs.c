/* inputs: `style` and `gesture` from speakers (see inputs.h). */
#include "inputs.h"
#include "session.h"
#include "server.h"

#include <stdlib.h>

static int speaker_only(avd_session *s, const char *what)
{
    if (s->avatar && s->speaker)
        return 1;
    avd_session_error(s, AVP_ERR_NOT_SPEAKER, "%s from a session that joined as %s", what,
                      avp_role_name(s->role));
    return 0;
}

/* Unknown tones are told (one error each) and ignored; the rest apply. */
void avd_inputs_style(avd_session *s, const avp_style *st)
{
    if (!speaker_only(s, "style"))
        return;
    const av_controller *ctl = &s->room->res->ctl;
    const char *names[AVP_STYLES_MAX];
    double w[AVP_STYLES_MAX];
    int n = 0;
    for (size_t i = 0; i < st->count && i < AVP_STYLES_MAX; i++) {
        if (av_controller_tone_find(ctl, st->weights[i].name) < 0) {
            avd_session_error(s, AVP_ERR_UNKNOWN_STYLE, "room '%s' has no tone '%s'%s",
                              s->room->name, st->weights[i].name,
                              av_controller_tone_count(ctl) ? " (see welcome.styles)"
                                                            : ": its controller has none");
            continue;
        }
        names[n] = st->weights[i].name;
        w[n++] = st->weights[i].weight;
    }
    avd_workers_style(s->srv->workers, s->speaker, names, w, n);
}

void avd_inputs_gesture(avd_session *s, const avp_gesture *g)
{
    if (!speaker_only(s, "gesture"))
        return;
    if (av_controller_gesture_find(&s->room->res->ctl, g->name) < 0) {
        avd_session_error(s, AVP_ERR_UNKNOWN_GESTURE, "room '%s' has no gesture '%s'%s",
                          s->room->name, g->name,
                          av_controller_gesture_count(&s->room->res->ctl)
                              ? " (see welcome.gestures)" : ": its controller has none");
        return;
    }
    avd_workers_request(s->srv->workers, s->speaker, g->name);
}

const char **avd_inputs_names(const av_controller *ctl, size_t *nstyles, size_t *ngestures)
{
    int nt = av_controller_tone_count(ctl), ng = av_controller_gesture_count(ctl);
    nt = nt > 0 ? nt : 0;
    ng = ng > 0 ? ng : 0;
    const char **names = calloc((size_t)(nt + ng) + 1, sizeof *names);
    *nstyles = *ngestures = 0;
    if (!names)
        return NULL;
    for (int i = 0; i < nt; i++)
        names[i] = av_controller_tone_name(ctl, i);
    for (int i = 0; i < ng; i++)
        names[nt + i] = av_controller_gesture_name(ctl, i);
    *nstyles = (size_t)nt;
    *ngestures = (size_t)ng;
    return names;
}
