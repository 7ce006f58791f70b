/* inputs: a speaker's inputs beyond its voice (issue 10) — the `style` and
 * `gesture` messages — and the lists `welcome` offers for them.
 *
 * Loop thread. Names are checked against the room's current controller (so
 * the client hears `unknown_style` / `unknown_gesture` at once) and then go
 * to the speaker's worker BY NAME: after a reload the worker's speaker may
 * still be on the old controller until its next decision, and it resolves
 * the names against whichever controller it has (worker.h).
 */
#ifndef AVD_INPUTS_H
#define AVD_INPUTS_H

#include <stddef.h>

#include "av_controller.h"
#include "av_proto_msg.h"

#include "worker.h"

/* Who sent a style or gesture, and where it goes: the room's controller
 * (names are checked against it), the speaker's worker handle (NULL: the
 * sender is not a speaker), and how to tell the sender an error. */
typedef struct avd_inputs_from {
    const av_controller *ctl;
    const char *room;
    avp_role role;
    avd_workers *workers;
    avd_speaker *speaker;
    void (*error)(void *ud, avp_code code, const char *msg);
    void *ud;
} avd_inputs_from;

void avd_inputs_style(const avd_inputs_from *f, const avp_style *st);
void avd_inputs_gesture(const avd_inputs_from *f, const avp_gesture *g);

/* The controller's tone and gesture names for welcome.styles / .gestures:
 * one malloc'd array (free it) of nstyles then ngestures pointers into ctl. */
const char **avd_inputs_names(const av_controller *ctl, size_t *nstyles, size_t *ngestures);

#endif
