/* fuzz_prosody_opus: the live prosody path fed arbitrary Opus packets (each
 * packet: a length byte, then that many bytes), as a malicious speaker would. */
#include "fuzz_input.h"
#include "av_prosody.h"

static void on_syllable(void *u, const av_syllable *s) { (void)u; (void)s; }

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t len)
{
    av_prosody_options o = AV_PROSODY_OPTIONS_DEFAULT;
    o.f0 = AV_F0_OPUS;
    av_error err;
    av_prosody *p = av_prosody_new(&o, on_syllable, NULL, &err);
    if (!p)
        return 0;
    size_t i = 0;
    while (i < len) {
        size_t n = data[i++];
        if (n > len - i)
            n = len - i;
        av_prosody_feed_opus(p, n ? data + i : NULL, (int)n, &err);
        i += n;
    }
    av_prosody_flush(p);
    av_prosody_free(p);
    return 0;
}
