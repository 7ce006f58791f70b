/* test_gen_realdata: the generated humanoid library against the real
 * co-speech take (../shared/data/cospeech, BEAT2). The default library must
 * cover the kinematic parameters real speech gesture has (issue 7): for each
 * of the six raw parameters, most of the real take's segments lie within the
 * generated library's 5th-95th percentile range, and the histograms overlap.
 * Prints the figures (coverage and overlap per parameter). */
#include "av_test.h"
#include "av_gen.h"
#include "av_libcompare.h"

int main(void)
{
    const char *real = av_test_data("cospeech/beat2_scott_0_1_1.bvh");
    av_gen_set set;
    av_error err;
    av_gen_options gopt = {AV_GEN_DEFAULT_SEED, AV_GEN_DEFAULT_MINUTES};
    if (av_gen_generate("humanoid", &gopt, &set, &err) != 0) {
        CHECK(0, "generate: %s", err.msg);
        return av_test_end();
    }
    const char *dir = av_test_tmpdir();
    av_library gen, ref;
    const char *rin[1] = {real};
    int ok = av_gen_build(&set, dir, NULL, NULL, NULL, NULL, &gen, &err) == 0;
    CHECK(ok, "generated library: %s", err.msg);
    av_library_options ropt = {0};
    ropt.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
    ropt.smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
    int rok = av_library_build(rin, 1, &ropt, NULL, NULL, &ref, &err) == 0;
    CHECK(rok, "real library: %s", err.msg);
    if (ok && rok) {
        av_param_compare pc[AV_NPARAMS];
        av_library_compare(&gen, &ref, pc);
        double mean_cov = 0;
        printf("%-16s %8s %8s   generated p5..p95   real p5..p95\n", "parameter", "coverage",
               "overlap");
        for (int p = 0; p < AV_NPARAMS; p++) {
            printf("%-16s %8.2f %8.2f   %6.2f..%-6.2f     %6.2f..%-6.2f\n", av_param_names[p],
                   pc[p].coverage, pc[p].overlap, pc[p].cand_p05, pc[p].cand_p95, pc[p].ref_p05,
                   pc[p].ref_p95);
            CHECK(pc[p].coverage >= 0.7, "%s: %.2f of the real segments in the generated "
                  "p5..p95 range", av_param_names[p], pc[p].coverage);
            CHECK(pc[p].overlap >= 0.3, "%s: histogram overlap %.2f", av_param_names[p],
                  pc[p].overlap);
            mean_cov += pc[p].coverage / AV_NPARAMS;
        }
        CHECK(mean_cov >= 0.8, "mean coverage %.2f", mean_cov);
        /* the comparison can fail: the real take against itself shifted far off */
        av_library shifted = ref;
        av_lib_segment *segs = malloc((size_t)ref.nsegments * sizeof *segs);
        memcpy(segs, ref.segments, (size_t)ref.nsegments * sizeof *segs);
        for (int i = 0; i < ref.nsegments; i++)
            segs[i].raw[AV_P_V] += 3;
        shifted.segments = segs;
        av_param_compare off[AV_NPARAMS];
        av_library_compare(&gen, &shifted, off);
        CHECK(off[AV_P_V].coverage < 0.2 && off[AV_P_V].overlap < 0.2,
              "a distribution 3 log-units off is not covered (%.2f, %.2f)", off[AV_P_V].coverage,
              off[AV_P_V].overlap);
        free(segs);
        double gs = 0, rs = 0;
        for (int i = 0; i < gen.nsegments; i++)
            gs += (gen.segments[i].last - gen.segments[i].first + 1) * gen.clips[0].frame_time;
        for (int i = 0; i < ref.nsegments; i++)
            rs += (ref.segments[i].last - ref.segments[i].first + 1) * ref.clips[0].frame_time;
        printf("segments: generated %d (mean %.3f s, %.2f/s), real %d (mean %.3f s, %.2f/s)\n",
               gen.nsegments, gs / gen.nsegments, gen.nsegments / av_library_seconds(&gen),
               ref.nsegments, rs / ref.nsegments, ref.nsegments / av_library_seconds(&ref));
        CHECK(gs / gen.nsegments > 0.3 && gs / gen.nsegments < 1.2,
              "mean generated segment %.3f s near the real take's", gs / gen.nsegments);
    }
    if (ok)
        av_library_free(&gen);
    if (rok)
        av_library_free(&ref);
    av_gen_set_free(&set);
    return av_test_end();
}
