/* fuzz_rttm: the RTTM speaker-turn reader (avatar loadtest --rttm), and the
 * per-frame turn masks made from what it accepts. */
#include "fuzz_input.h"
#include "av_rttm.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t len)
{
    av_rttm r;
    av_error err;
    if (av_rttm_parse((const char *)data, len, "fuzz.rttm", "dev00", &r, &err) != 0)
        return 0;
    unsigned char mask[512];
    for (int s = 0; s < r.nspeakers; s++)
        av_rttm_mask(&r, s, 0.02, (int)sizeof mask, mask);
    av_rttm_free(&r);
    return 0;
}
