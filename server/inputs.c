/* inputs: `style` and `gesture` from speakers (see inputs.h). */
#include "inputs.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

static void tell(const avd_inputs_from *f, avp_code code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void tell(const avd_inputs_from *f, avp_code code, const char *fmt, ...)
{
    char msg[sizeof ((avp_error *)0)->msg];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    f->error(f->ud, code, msg);
}

static int speaker_only(const avd_inputs_from *f, const char *what)
{
    if (f->speaker)
        return 1;
    tell(f, AVP_ERR_NOT_SPEAKER, "%s from a session that joined as %s", what,
         avp_role_name(f->role));
    return 0;
}

/* Unknown tones are told (one error each) and ignored; the rest apply. */
void avd_inputs_style(const avd_inputs_from *f, const avp_style *st)
{
    if (!speaker_only(f, "style"))
        return;
    const char *names[AVP_STYLES_MAX];
    double w[AVP_STYLES_MAX];
    int n = 0;
    for (size_t i = 0; i < st->count && i < AVP_STYLES_MAX; i++) {
        if (av_controller_tone_find(f->ctl, st->weights[i].name) < 0) {
            tell(f, AVP_ERR_UNKNOWN_STYLE, "room '%s' has no tone '%s'%s", f->room,
                 st->weights[i].name,
                 av_controller_tone_count(f->ctl) ? " (see welcome.styles)"
                                                  : ": its controller has none");
            continue;
        }
        names[n] = st->weights[i].name;
        w[n++] = st->weights[i].weight;
    }
    avd_workers_style(f->workers, f->speaker, names, w, n);
}

void avd_inputs_gesture(const avd_inputs_from *f, const avp_gesture *g)
{
    if (!speaker_only(f, "gesture"))
        return;
    if (av_controller_gesture_find(f->ctl, g->name) < 0) {
        tell(f, AVP_ERR_UNKNOWN_GESTURE, "room '%s' has no gesture '%s'%s", f->room, g->name,
             av_controller_gesture_count(f->ctl) ? " (see welcome.gestures)"
                                                 : ": its controller has none");
        return;
    }
    avd_workers_request(f->workers, f->speaker, g->name);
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
