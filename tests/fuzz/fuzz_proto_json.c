/* fuzz_proto_json: the JSON messages of avatar.v1, as a server and as a
 * client would parse them (a client that said hello.batch: also batches),
 * and the canonical re-encoding of what parses. */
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
    avp_msg *batch;
    size_t n;
    if (avp_msgs_parse((const char *)data, len, AVP_TO_CLIENT, &batch, &n, &e) == 0) {
        for (size_t i = 0; i < n; i++)
            free(avp_msg_dump(&batch[i], &e));
        avp_msgs_free(batch, n);
    }
    char *s = fuzz_text(data, len);
    avp_token t;
    avp_token_verify(s, "a-fuzzing-secret-of-some-length", 31, 1700000000, &t, &e);
    free(s);
    return 0;
}
