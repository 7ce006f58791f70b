/* fuzz_proto_json: the JSON messages of avatar.v1, as a server and as a
 * client would parse them, and the canonical re-encoding of what parses. */
#include "fuzz_input.h"
#include "av_proto_msg.h"
#include "av_token.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t len)
{
    avp_msg m;
    avp_error e;
    for (int dir = AVP_TO_SERVER; dir <= AVP_TO_CLIENT; dir++) {
        if (avp_msg_parse((const char *)data, len, (avp_dir)dir, &m, &e) == 0) {
            free(avp_msg_dump(&m, &e));
            avp_msg_free(&m);
        }
    }
    char *s = fuzz_text(data, len);
    avp_token t;
    avp_token_verify(s, "a-fuzzing-secret-of-some-length", 31, 1700000000, &t, &e);
    free(s);
    return 0;
}
