/* test_npy: ZEGGS .npy motion arrays as BVH (av_npy, av_zeggs, av_motion_file).
 *
 * A synthetic ZEGGS take is made in the test: a 9-joint upper body whose
 * joints turn over time, with a "shoulder" that slides in its parent's frame
 * as ZEGGS's dropped clavicles make it. Written as a real .npy file, it must
 * come back as a BVH whose forward kinematics gives every position again,
 * with ZEGGS's joint names and 60 fps, through av_motion_load and through a
 * library build (whose clip is a BVH file). Every malformed file is refused
 * with an error naming it: wrong magic, another dtype, Fortran order, a shape
 * that is not (T, 9, 7), truncated data, bytes past the data, a NaN, a
 * quaternion that is not unit length.
 */
#include "av_test.h"
#include "av_fk.h"
#include "av_library.h"
#include "av_motion_file.h"
#include "av_trajectory.h"
#include "av_zeggs.h"
#include "zeggs_fixture.h"

#include <math.h>
#include <stdint.h>

#define NF 90

static void moving(int f, int j, double *x, double *y, double *z)
{
    double ang = 20 * sin(0.1 * f + j);
    *x = ang / 2; /* well inside x in [-90, 90] */
    *y = ang;
    *z = ang / 3;
}

static double *make_take(void) { return zf_take(NF, moving); }

#define npy_bytes zf_npy_bytes

static const char *GOOD = "{'descr': '<f8', 'fortran_order': False, 'shape': (90, 9, 7), }";

static void test_convert(const double *take)
{
    size_t len;
    unsigned char *b = npy_bytes("\x93NUMPY", GOOD, take, NF * 63, 0, &len);
    av_npy a;
    av_error err;
    CHECK(av_npy_parse(&a, b, len, "take.npy", &err) == 0, "%s", err.msg);
    CHECK(a.ndim == 3 && a.shape[0] == NF && a.shape[1] == 9 && a.shape[2] == 7, "shape");
    CHECK(a.count == NF * 63 && a.data[5] == take[5], "values");
    CHECK(av_zeggs_offset_spread(&a) > 0.01, "the sliding shoulder is seen: %g",
          av_zeggs_offset_spread(&a));
    av_bvh bvh;
    CHECK(av_zeggs_to_bvh(&a, "take.npy", &bvh, &err) == 0, "%s", err.msg);
    CHECK(bvh.nframes == NF && fabs(bvh.frame_time - 1 / 60.0) < 1e-12, "60 fps, all frames");
    const char *names[9] = {"Hips", "Spine", "Spine2", "RightArm", "RightForeArm", "RightHand",
                            "LeftArm", "LeftForeArm", "LeftHand"};
    int idx[9];
    for (int j = 0; j < 9; j++) {
        idx[j] = av_bvh_find_joint(&bvh, names[j]);
        CHECK(idx[j] >= 0, "joint %s", names[j]);
    }
    int l, r;
    CHECK(av_find_hands(&bvh, &l, &r) == 0 && l == idx[8] && r == idx[5], "hands by name");
    CHECK(fabs(av_detect_unit_scale(&bvh) - 0.01) < 1e-12, "centimetres");
    /* Through text and back, then FK against the array. */
    size_t tl;
    char *text = av_bvh_format(&bvh, &tl);
    av_bvh back;
    CHECK(av_bvh_parse(&back, text, tl, "take.bvh", &err) == 0, "%s", err.msg);
    double(*pos)[3] = malloc((size_t)back.njoints * sizeof *pos);
    double(*rot)[9] = malloc((size_t)back.njoints * sizeof *rot);
    double worst = 0;
    for (int f = 0; f < NF; f++) {
        av_fk_frame(&back, f, pos, rot);
        for (int j = 0; j < 9; j++)
            for (int k = 0; k < 3; k++)
                worst = fmax(worst, fabs(pos[idx[j]][k] / 100 - take[((size_t)f * 9 + j) * 7 + k]));
    }
    CHECK(worst < 1e-6, "FK of the BVH gives the array's positions: off by %g m", worst);
    free(pos);
    free(rot);
    free(text);
    av_bvh_free(&back);
    av_bvh_free(&bvh);
    av_npy_free(&a);
    free(b);
}

static void test_files(const double *take, const char *dir)
{
    char path[4200], lib_dir[4200];
    snprintf(path, sizeof path, "%s/walk.npy", dir);
    size_t len;
    unsigned char *b = npy_bytes("\x93NUMPY", GOOD, take, NF * 63, 0, &len);
    FILE *f = fopen(path, "wb");
    CHECK(f && fwrite(b, 1, len, f) == len && fclose(f) == 0, "write %s", path);
    free(b);
    CHECK(av_motion_file_is(path) && !av_motion_file_is_bvh(path) && av_motion_file_is("a.BVH"),
          "extensions");
    av_bvh bvh;
    av_error err;
    CHECK(av_motion_load(&bvh, path, &err) == 0, "%s", err.msg);
    CHECK(bvh.nframes == NF, "frames through av_motion_load");
    av_bvh_free(&bvh);
    /* A library from the directory: the clip is written as BVH. */
    av_library_options lo = {0};
    lo.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
    lo.smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
    const char *in[] = {dir};
    av_library lib;
    CHECK(av_library_build(in, 1, &lo, NULL, NULL, &lib, &err) == 0, "%s", err.msg);
    snprintf(lib_dir, sizeof lib_dir, "%s/lib", dir);
    CHECK(av_library_save(&lib, lib_dir, &err) == 0, "%s", err.msg);
    snprintf(path, sizeof path, "%s/lib/clips/walk.bvh", dir);
    CHECK(av_bvh_load(&bvh, path, &err) == 0 && bvh.nframes == NF, "clip is a BVH: %s", err.msg);
    av_bvh_free(&bvh);
    av_library_free(&lib);
}

static void expect_error(const char *what, const unsigned char *b, size_t len, const char *frag)
{
    av_npy a;
    av_bvh bvh;
    av_error err = {{0}};
    int rc = av_npy_parse(&a, b, len, "bad.npy", &err);
    if (rc == 0) {
        rc = av_zeggs_to_bvh(&a, "bad.npy", &bvh, &err);
        av_npy_free(&a);
        if (rc == 0)
            av_bvh_free(&bvh);
    }
    CHECK(rc == -1, "%s is refused", what);
    CHECK_ERR(err.msg, "bad.npy");
    CHECK_ERR(err.msg, frag);
}

static void test_malformed(const double *take)
{
    size_t len;
    unsigned char *b;
    b = npy_bytes("\x93NUMPX", GOOD, take, NF * 63, 0, &len);
    expect_error("wrong magic", b, len, "magic");
    free(b);
    b = npy_bytes("\x93NUMPY", "{'descr': '<f4', 'fortran_order': False, 'shape': (90, 9, 7), }",
                  take, NF * 63, 0, &len);
    expect_error("float32", b, len, "<f4");
    free(b);
    b = npy_bytes("\x93NUMPY", "{'descr': '<f8', 'fortran_order': True, 'shape': (90, 9, 7), }",
                  take, NF * 63, 0, &len);
    expect_error("Fortran order", b, len, "Fortran");
    free(b);
    b = npy_bytes("\x93NUMPY", "{'descr': '<f8', 'fortran_order': False, 'shape': (90, 63), }",
                  take, NF * 63, 0, &len);
    expect_error("shape (90, 63)", b, len, "(T, 9, 7)");
    free(b);
    b = npy_bytes("\x93NUMPY", GOOD, take, NF * 63, 0, &len);
    expect_error("truncated", b, len - 9, "truncated");
    expect_error("truncated header", b, 40, "truncated");
    free(b);
    b = npy_bytes("\x93NUMPY", GOOD, take, NF * 63, 3, &len);
    expect_error("trailing bytes", b, len, "after the data");
    free(b);
    b = npy_bytes("\x93NUMPY", "{'descr': '<f8', 'fortran_order': False, 'shape': (999999999999, 9, 7), }",
                  take, NF * 63, 0, &len);
    expect_error("a shape larger than the file", b, len, "truncated");
    free(b);
    double *bad = malloc(NF * 63 * sizeof *bad);
    memcpy(bad, take, NF * 63 * sizeof *bad);
    bad[63 * 5 + 2] = NAN;
    b = npy_bytes("\x93NUMPY", GOOD, bad, NF * 63, 0, &len);
    expect_error("a NaN", b, len, "frame 5");
    free(b);
    memcpy(bad, take, NF * 63 * sizeof *bad);
    bad[63 * 7 + 7 * 4 + 6] *= 3; /* frame 7, joint 4's w */
    b = npy_bytes("\x93NUMPY", GOOD, bad, NF * 63, 0, &len);
    expect_error("a non-unit quaternion", b, len, "RightForeArm");
    free(b);
    free(bad);
    av_bvh bvh;
    av_error err;
    CHECK(av_motion_load(&bvh, "/nonexistent/x.npy", &err) == -1, "missing file");
    CHECK_ERR(err.msg, "/nonexistent/x.npy");
}

static double *take;
static const char *dir;

static void setup(void)
{
    take = make_take();
    dir = av_test_tmpdir();
}

static void teardown(void) { free(take); }
static void convert(void) { test_convert(take); }
static void files(void) { test_files(take, dir); }
static void malformed(void) { test_malformed(take); }

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(convert), AV_CASE(files), AV_CASE(malformed)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, teardown);
}
