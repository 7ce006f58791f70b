/* fuzz_proto_frames: every binary frame decoder of avatar.v1, both directions. */
#include "fuzz_input.h"
#include "av_proto.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t len)
{
    avp_error e;
    avp_audio a;
    avp_relay r;
    static avp_telemetry t;
    static avp_event ev[AVP_EVENTS_MAX];
    size_t n;
    avp_frame_type(data, len, AVP_TO_SERVER, &e);
    avp_frame_type(data, len, AVP_TO_CLIENT, &e);
    if (avp_audio_decode(data, len, &a, &e) == 0) {
        uint8_t out[AVP_AUDIO_HEADER + AVP_OPUS_MAX];
        avp_audio_encode(&a, out, sizeof out, &e);
    }
    avp_events_decode(data, len, ev, AVP_EVENTS_MAX, &n, &e);
    avp_relay_decode(data, len, &r, &e);
    avp_telemetry_decode(data, len, &t, &e);
    avp_opus_samples(data, len);
    return 0;
}
