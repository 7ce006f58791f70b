/* test_curve: keyframe curves (no overshoot, C1, ease at EASE keys, bad keys
 * refused), the seeded PRNG (reproducible, in range), and the humanoid arm's
 * two-bone IK (its forward kinematics lands on reachable targets). */
#include "av_test.h"
#include "av_curve.h"
#include "av_humanoid.h"
#include "av_rng.h"

#include <math.h>

static void test_no_overshoot(void)
{
    av_rng r;
    av_rng_seed(&r, 7);
    av_curve c;
    av_curve_init(&c, 2);
    double t = 0;
    av_error err;
    for (int k = 0; k < 40; k++) {
        double v[2] = {av_rng_range(&r, -50, 50), av_rng_range(&r, 0, 10)};
        CHECK(av_curve_key(&c, t, v, av_rng_chance(&r, 0.5) ? AV_KEY_FLOW : AV_KEY_EASE, &err) == 0,
              "key %d: %s", k, err.msg);
        t += av_rng_range(&r, 0.05, 0.6);
    }
    int outside = 0, jumps = 0;
    double prev_slope[2] = {0, 0};
    for (int k = 0; k + 1 < c.n; k++) {
        for (int i = 0; i <= 200; i++) {
            double u = c.t[k] + (c.t[k + 1] - c.t[k]) * i / 200.0, a[2], b[2];
            av_curve_eval(&c, u, a);
            av_curve_eval(&c, u + 1e-6, b);
            for (int d = 0; d < 2; d++) {
                double lo = fmin(c.v[2 * k + d], c.v[2 * (k + 1) + d]) - 1e-9;
                double hi = fmax(c.v[2 * k + d], c.v[2 * (k + 1) + d]) + 1e-9;
                outside += a[d] < lo || a[d] > hi;
                double slope = (b[d] - a[d]) / 1e-6;
                if (i == 0 && k > 0 && fabs(slope - prev_slope[d]) > 1e-2 * (1 + fabs(slope)))
                    jumps++;
                if (i == 200)
                    prev_slope[d] = slope;
            }
        }
        if (c.mode[k + 1] == AV_KEY_EASE && k + 2 < c.n) {
            double a[1 + 1], b[2];
            av_curve_eval(&c, c.t[k + 1], a);
            av_curve_eval(&c, c.t[k + 1] + 1e-6, b);
            CHECK(fabs(b[0] - a[0]) / 1e-6 < 0.1, "EASE key %d rests (slope %g)", k + 1,
                  (b[0] - a[0]) / 1e-6);
        }
    }
    CHECK(outside == 0, "%d samples outside their keys' range", outside);
    CHECK(jumps == 0, "%d slope discontinuities at keys", jumps);
    double v0[2], vend[2];
    av_curve_eval(&c, -5, v0);
    av_curve_eval(&c, t + 5, vend);
    CHECK(v0[0] == c.v[0] && vend[1] == c.v[2 * (c.n - 1) + 1], "ends are held");
    double late[2] = {0, 0};
    CHECK(av_curve_key(&c, 0.01, late, AV_KEY_EASE, &err) == -1, "a key back in time is refused");
    CHECK_ERR(err.msg, "before the last key");
    late[0] = NAN;
    CHECK(av_curve_key(&c, t + 1, late, AV_KEY_EASE, &err) == -1, "a NaN key is refused");
    av_curve_free(&c);
    CHECK(av_ease_smooth(0) == 0 && av_ease_smooth(1) == 1
          && fabs(av_ease_smooth(0.5) - 0.5) < 1e-12,
          "smoothstep ends and middle");
    CHECK(fabs(av_ease_smoother(0.25) + av_ease_smoother(0.75) - 1) < 1e-12,
          "smootherstep symmetric");
}

static void test_rng(void)
{
    av_rng a, b, c;
    av_rng_seed(&a, 42);
    av_rng_seed(&b, 42);
    av_rng_seed(&c, 43);
    int same = 1, differ = 0, in_range = 1, counts[5] = {0};
    double sum = 0, sum2 = 0;
    for (int i = 0; i < 20000; i++) {
        uint64_t x = av_rng_next(&a), y = av_rng_next(&b), z = av_rng_next(&c);
        same &= x == y;
        differ += x != z;
        double u = av_rng_uniform(&a);
        in_range &= u >= 0 && u < 1;
        counts[av_rng_int(&a, 5)]++;
        double n = av_rng_normal(&a);
        sum += n;
        sum2 += n * n;
        av_rng_uniform(&b);
        av_rng_int(&b, 5);
        av_rng_normal(&b);
    }
    CHECK(same, "the same seed gives the same sequence");
    CHECK(differ > 19990, "another seed gives another sequence (%d differ)", differ);
    CHECK(in_range, "unit draws in [0, 1)");
    for (int k = 0; k < 5; k++)
        CHECK(counts[k] > 3700 && counts[k] < 4300, "int(5) bucket %d: %d of 20000", k, counts[k]);
    CHECK(fabs(sum / 20000) < 0.05 && fabs(sum2 / 20000 - 1) < 0.05, "normal: mean %g var %g",
          sum / 20000, sum2 / 20000);
}

static void test_ik(void)
{
    av_rng r;
    av_rng_seed(&r, 3);
    int hit = 0, tried = 0;
    double worst = 0;
    for (int i = 0; i < 300; i++) {
        int side = i % 2;
        double out = av_rng_range(&r, 5, 45), target[3] = {side ? -out : out,
                                                           av_rng_range(&r, -25, 30),
                                                           av_rng_range(&r, 10, 40)};
        av_humanoid_pose p;
        av_humanoid_rest_pose(&p);
        double miss = av_humanoid_arm_ik(side, target, av_rng_range(&r, 0, 40), 15, p.arm[side]);
        double w[3];
        av_humanoid_arm_fk(side, p.arm[side], w);
        double d = sqrt(pow(w[0] - target[0], 2) + pow(w[1] - target[1], 2) +
                        pow(w[2] - target[2], 2));
        CHECK(fabs(d - miss) < 1e-6, "reported miss %g is the FK distance %g", miss, d);
        /* reachable: within 54 cm of the shoulder at (+-19, 21, -1) */
        double s[3] = {side ? -19 : 19, 21, -1};
        double reach = sqrt(pow(target[0] - s[0], 2) + pow(target[1] - s[1], 2) +
                            pow(target[2] - s[2], 2));
        if (reach < 53 && reach > 10) {
            tried++;
            hit += d < 0.05;
            worst = fmax(worst, d);
        }
        CHECK(p.arm[side][AV_ARM_ELBOW] >= 15 - 1e-6, "elbow kept bent (%g)",
              p.arm[side][AV_ARM_ELBOW]);
    }
    CHECK(tried > 100 && hit == tried, "IK reaches %d of %d reachable targets (worst miss %.3f cm)",
          hit, tried, worst);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_no_overshoot), AV_CASE(test_rng),
                                         AV_CASE(test_ik)};
    return AV_TEST_RUN(argc, argv, cases);
}
