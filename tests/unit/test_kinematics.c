/* test_kinematics: the six kinematic parameters on trajectories whose values
 * are known in closed form (straight lines, circles), and the z-scoring. */
#include "av_test.h"
#include "av_kinematics.h"

#include <math.h>

#define N 61
#define DT (1.0 / 60)

/* Both hands circle at radius r, speed v, at height y (metres). */
static void circle_traj(av_traj *t, double r, double v, double y)
{
    memset(t, 0, sizeof *t);
    t->nframes = N;
    t->dt = DT;
    t->neff = 2;
    t->pos = calloc(N * 6, sizeof *t->pos);
    for (int i = 0; i < N; i++) {
        double a = v / r * i * DT;
        for (int e = 0; e < 2; e++) {
            double *p = &t->pos[i * 6 + 3 * e];
            p[0] = (e ? -0.3 : 0.3) + r * cos(a);
            p[1] = y + r * sin(a);
            p[2] = 0.2;
        }
    }
}

static void test_circle(void)
{
    av_traj t;
    double r = 0.2, v = 0.5, y = 1.1;
    circle_traj(&t, r, v, y);
    av_kin k;
    av_error err;
    int rc = av_kin_compute(&t, 0, &k, &err);
    CHECK(rc == 0, "kinematics: %s", err.msg);
    if (rc == 0) {
        CHECK(fabs(k.speed[N / 2] - v) < 1e-3, "mean hand speed %g, expected %g",
              k.speed[N / 2], v);
        CHECK(fabs(k.height[N / 2] - 2 * (y + r * sin(v / r * (N / 2) * DT))) < 1e-12,
              "height is the sum of both hands' heights");
        double raw[AV_NPARAMS];
        /* Inner frames only, away from the one-sided differences at the ends. */
        av_kin_params_raw(&k, 2, N - 3, 1.0, raw);
        double eps = AV_KIN_EPSILON;
        CHECK(fabs(raw[AV_P_T] - log(eps + (N - 5) * DT)) < 1e-12, "T = log duration");
        /* Both hands moving at v: the 6-vector speed is v·sqrt(2), scaled to
         * the two-hand convention (factor 1 for two effectors). */
        CHECK(fabs(raw[AV_P_V] - log(eps + v * sqrt(2))) < 1e-3, "V = %g, expected %g",
              raw[AV_P_V], log(eps + v * sqrt(2)));
        CHECK(fabs(raw[AV_P_A] - log(eps + v * v / r * sqrt(2))) < 1e-2, "A = %g, expected %g",
              raw[AV_P_A], log(eps + v * v / r * sqrt(2)));
        CHECK(fabs(raw[AV_P_C] - log(eps + 1 / r)) < 1e-2, "curvature %g, expected log(1/r)=%g",
              raw[AV_P_C], log(eps + 1 / r));
        /* The hands go most of the way round: max distance from the start is
         * the chord, at most 2r per hand, so D <= log(2r·sqrt2). */
        CHECK(raw[AV_P_D] <= log(eps + 2 * r * sqrt(2)) + 1e-9 && raw[AV_P_D] > log(r),
              "D = %g within the circle's bounds", raw[AV_P_D]);
        CHECK(raw[AV_P_H] < log(eps + 2 * (y + r) - 1.0) && raw[AV_P_H] > log(2 * (y - r) - 1.0),
              "H = %g between the circle's lowest and highest", raw[AV_P_H]);
        av_kin_free(&k);
    }
    free(t.pos);
}

static void test_still(void)
{
    av_traj t;
    circle_traj(&t, 0.2, 0.0 + 1e-9, 1.0);
    av_kin k;
    av_error err;
    if (av_kin_compute(&t, AV_KIN_SMOOTH_SIGMA, &k, &err) == 0) {
        double raw[AV_NPARAMS];
        av_kin_params_raw(&k, 0, N - 1, 5.0, raw);
        for (int p = 0; p < AV_NPARAMS; p++)
            CHECK(isfinite(raw[p]), "still hands give finite %s", av_param_names[p]);
        CHECK(fabs(raw[AV_P_H] - log(AV_KIN_EPSILON)) < 1e-12, "hands below h_rest: H floors at log eps");
        av_kin_free(&k);
    }
    free(t.pos);
}

static void test_norm(void)
{
    double raw[4 * AV_NPARAMS];
    for (int i = 0; i < 4; i++)
        for (int p = 0; p < AV_NPARAMS; p++)
            raw[i * AV_NPARAMS + p] = i * (p + 1) + p;
    av_norm nm;
    av_norm_fit(raw, 4, &nm);
    for (int p = 0; p < AV_NPARAMS; p++) {
        double m = 0, s = 0, out[AV_NPARAMS];
        for (int i = 0; i < 4; i++) {
            av_norm_apply(&nm, &raw[i * AV_NPARAMS], out);
            m += out[p] / 4;
            s += out[p] * out[p] / 4;
        }
        CHECK(fabs(m) < 1e-12 && fabs(s - 1) < 1e-12, "param %d normalised: mean %g, E[x^2] %g",
              p, m, s);
    }
    double v[5] = {5, 1, 4, 2, 3};
    CHECK(av_quantile(v, 5, 0.5) == 3 && av_quantile(v, 5, 0) == 1 && av_quantile(v, 5, 1) == 5,
          "quantiles");
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_circle), AV_CASE(test_still),
                                         AV_CASE(test_norm)};
    return AV_TEST_RUN(argc, argv, cases);
}
