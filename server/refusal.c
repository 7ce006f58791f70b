/* refusal: the reasons a connection is refused (see refusal.h). */
#include "refusal.h"

static const struct {
    const char *name;
    unsigned status;
    int retry; /* waiting may help: Retry-After: 1 */
} REFUSALS[AVD_REFUSE_KINDS] = {
    [AVD_REFUSE_NONE] = {"none", 200, 0},
    [AVD_REFUSE_SUBPROTOCOL] = {"no_subprotocol", 400, 0},
    [AVD_REFUSE_ORIGIN] = {"origin_not_allowed", 403, 0},
    [AVD_REFUSE_RATE] = {"rate_limited", 429, 1},
    [AVD_REFUSE_FULL] = {"server_full", 503, 1},
    [AVD_REFUSE_STOPPING] = {"shutting_down", 503, 1},
};

static int known(avd_refusal r)
{
    return r > AVD_REFUSE_NONE && r < AVD_REFUSE_KINDS;
}

const char *avd_refusal_name(avd_refusal r)
{
    return known(r) ? REFUSALS[r].name : "none";
}

unsigned avd_refusal_status(avd_refusal r)
{
    return REFUSALS[known(r) ? r : AVD_REFUSE_NONE].status;
}

int avd_refusal_retry(avd_refusal r)
{
    return known(r) && REFUSALS[r].retry;
}
