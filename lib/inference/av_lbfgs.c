/* av_lbfgs: L-BFGS with a strong-Wolfe line search (see av_lbfgs.h). */
#include "av_lbfgs.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define C1 1e-4
#define C2 0.9

const char *av_lbfgs_status_name(int status)
{
    switch (status) {
    case AV_LBFGS_GTOL: return "converged (gradient)";
    case AV_LBFGS_FTOL: return "converged (objective)";
    case AV_LBFGS_MAXITER: return "iteration limit";
    case AV_LBFGS_LINESEARCH: return "line search failed";
    }
    return "unknown";
}

static double dot(const double *a, const double *b, int n)
{
    double s = 0;
    for (int i = 0; i < n; i++)
        s += a[i] * b[i];
    return s;
}

/* ==== Line search ==== */

/* The objective along x + a·d: φ(a) and φ'(a). */
typedef struct line {
    int n, evals, max_evals;
    const double *x, *d;
    double *xt, *gt;          /* the last trial point and its gradient */
    av_lbfgs_fn fn;
    void *ud;
    double phi0, dphi0;
} line;

typedef struct lpoint {
    double a, phi, dphi;
} lpoint;

static lpoint probe(line *L, double a)
{
    for (int i = 0; i < L->n; i++)
        L->xt[i] = L->x[i] + a * L->d[i];
    lpoint p = {a, L->fn(L->ud, L->xt, L->gt), 0};
    L->evals++;
    p.dphi = dot(L->gt, L->d, L->n);
    if (!isfinite(p.phi) || !isfinite(p.dphi)) {
        p.phi = INFINITY;
        p.dphi = NAN;
    }
    return p;
}

static int armijo_fails(const line *L, lpoint p)
{
    return !(p.phi <= L->phi0 + C1 * p.a * L->dphi0);
}

static int curvature_holds(const line *L, lpoint p)
{
    return fabs(p.dphi) <= -C2 * L->dphi0;
}

/* Minimiser of the cubic through (lo, hi) with their slopes, kept inside
 * the middle 80 % of the interval; bisection when the cubic is no help. */
static double cubic_step(lpoint lo, lpoint hi)
{
    double a = lo.a, b = hi.a, mid = 0.5 * (a + b);
    if (!isfinite(lo.phi) || !isfinite(hi.phi) || isnan(lo.dphi) || isnan(hi.dphi))
        return mid;
    double d1 = lo.dphi + hi.dphi - 3 * (lo.phi - hi.phi) / (a - b);
    double disc = d1 * d1 - lo.dphi * hi.dphi;
    if (disc < 0)
        return mid;
    double d2 = (b > a ? 1 : -1) * sqrt(disc);
    double t = b - (b - a) * (hi.dphi + d2 - d1) / (hi.dphi - lo.dphi + 2 * d2);
    double lo_b = fmin(a, b) + 0.1 * fabs(b - a), hi_b = fmax(a, b) - 0.1 * fabs(b - a);
    if (!isfinite(t) || t < lo_b || t > hi_b)
        return mid;
    return t;
}

/* Alg. 3.6: lo satisfies Armijo and has the lower φ; the minimiser is
 * between lo and hi. Returns 0 with *out an acceptable point, -1 if not. */
static int zoom(line *L, lpoint lo, lpoint hi, lpoint *out)
{
    while (L->evals < L->max_evals) {
        lpoint p = probe(L, cubic_step(lo, hi));
        if (armijo_fails(L, p) || p.phi >= lo.phi) {
            hi = p;
        } else {
            if (curvature_holds(L, p)) {
                *out = p;
                return 0;
            }
            if (p.dphi * (hi.a - lo.a) >= 0)
                hi = lo;
            lo = p;
        }
        if (fabs(hi.a - lo.a) < 1e-16 * fmax(1.0, fabs(lo.a)))
            break;
    }
    /* Out of budget: settle for sufficient decrease if we have it. The
     * trial buffers hold the last probe, so re-probe lo when needed. */
    if (lo.a > 0 && !armijo_fails(L, lo)) {
        *out = probe(L, lo.a);
        return 0;
    }
    return -1;
}

/* Alg. 3.5: on success x+a·d and its gradient are in L->xt, L->gt. */
static int wolfe_search(line *L, double a1, lpoint *out)
{
    lpoint prev = {0, L->phi0, L->dphi0};
    double a = a1;
    for (int i = 0; L->evals < L->max_evals; i++) {
        lpoint p = probe(L, a);
        if (armijo_fails(L, p) || (i > 0 && p.phi >= prev.phi))
            return zoom(L, prev, p, out);
        if (curvature_holds(L, p)) {
            *out = p;
            return 0;
        }
        if (p.dphi >= 0)
            return zoom(L, p, prev, out);
        prev = p;
        a *= 2;
    }
    return -1;
}

/* ==== Two-loop recursion ==== */

typedef struct history {
    int m, count, head; /* head: slot of the newest pair */
    double *s, *y, *rho, *alpha;
} history;

/* d = -H·g with H the L-BFGS inverse Hessian approximation. */
static void direction(const history *h, int n, const double *g, double *d)
{
    for (int i = 0; i < n; i++)
        d[i] = -g[i];
    int k = h->head;
    for (int c = 0; c < h->count; c++, k = (k - 1 + h->m) % h->m) {
        const double *s = h->s + (size_t)k * n, *y = h->y + (size_t)k * n;
        h->alpha[k] = h->rho[k] * dot(s, d, n);
        for (int i = 0; i < n; i++)
            d[i] -= h->alpha[k] * y[i];
    }
    if (h->count > 0) {
        const double *s = h->s + (size_t)h->head * n, *y = h->y + (size_t)h->head * n;
        double gamma = dot(s, y, n) / dot(y, y, n);
        for (int i = 0; i < n; i++)
            d[i] *= gamma;
    }
    k = (h->head - h->count + 1 + h->m) % h->m;
    for (int c = 0; c < h->count; c++, k = (k + 1) % h->m) {
        const double *s = h->s + (size_t)k * n, *y = h->y + (size_t)k * n;
        double b = h->rho[k] * dot(y, d, n);
        for (int i = 0; i < n; i++)
            d[i] += (h->alpha[k] - b) * s[i];
    }
}

/* Stores s = x1 - x0, y = g1 - g0 unless the curvature yᵀs is not positive. */
static void remember(history *h, int n, const double *x0, const double *x1, const double *g0,
                     const double *g1)
{
    int k = (h->head + 1) % h->m;
    double *s = h->s + (size_t)k * n, *y = h->y + (size_t)k * n;
    for (int i = 0; i < n; i++) {
        s[i] = x1[i] - x0[i];
        y[i] = g1[i] - g0[i];
    }
    double sy = dot(s, y, n);
    if (!(sy > 1e-12 * sqrt(dot(s, s, n) * dot(y, y, n))))
        return;
    h->rho[k] = 1.0 / sy;
    h->head = k;
    if (h->count < h->m)
        h->count++;
}

/* ==== The minimiser ==== */

int av_lbfgs_minimize(int n, double *x, av_lbfgs_fn fn, void *ud,
                      const av_lbfgs_options *opt, av_lbfgs_result *res, av_error *err)
{
    if (n < 1 || opt->m < 1 || opt->max_iter < 0 || opt->max_linesearch < 1)
        return av_error_set(err, "L-BFGS: bad options (n=%d, m=%d, max_iter=%d, "
                            "max_linesearch=%d)", n, opt->m, opt->max_iter,
                            opt->max_linesearch);
    history h = {.m = opt->m, .head = opt->m - 1};
    h.s = malloc((size_t)opt->m * n * sizeof *h.s);
    h.y = malloc((size_t)opt->m * n * sizeof *h.y);
    h.rho = malloc((size_t)opt->m * sizeof *h.rho);
    h.alpha = malloc((size_t)opt->m * sizeof *h.alpha);
    double *g = malloc((size_t)n * sizeof *g), *d = malloc((size_t)n * sizeof *d);
    double *xt = malloc((size_t)n * sizeof *xt), *gt = malloc((size_t)n * sizeof *gt);
    int rc = -1;
    memset(res, 0, sizeof *res);
    if (!h.s || !h.y || !h.rho || !h.alpha || !g || !d || !xt || !gt) {
        av_error_set(err, "L-BFGS: out of memory for %d variables", n);
        goto done;
    }
    double f = fn(ud, x, g);
    res->evaluations = 1;
    if (!isfinite(f)) {
        av_error_set(err, "L-BFGS: the objective is not finite at the start point");
        goto done;
    }
    rc = 0;
    res->status = AV_LBFGS_MAXITER;
    for (int it = 0;; it++) {
        double gn = sqrt(dot(g, g, n)), xn = sqrt(dot(x, x, n));
        res->f = f;
        res->gnorm = gn;
        res->iterations = it;
        if (gn <= opt->gtol * fmax(1.0, xn)) {
            res->status = AV_LBFGS_GTOL;
            break;
        }
        if (it >= opt->max_iter)
            break;
        direction(&h, n, g, d);
        double dg = dot(d, g, n);
        if (!(dg < 0)) { /* not a descent direction (rounding): restart */
            h.count = 0;
            for (int i = 0; i < n; i++)
                d[i] = -g[i];
            dg = -gn * gn;
        }
        line L = {n, 0, opt->max_linesearch, x, d, xt, gt, fn, ud, f, dg};
        lpoint p;
        double a1 = h.count == 0 ? fmin(1.0, 1.0 / gn) : 1.0;
        int ok = wolfe_search(&L, a1, &p);
        res->evaluations += L.evals;
        if (ok != 0) {
            res->status = AV_LBFGS_LINESEARCH;
            break;
        }
        remember(&h, n, x, xt, g, gt);
        double fprev = f;
        f = p.phi;
        memcpy(x, xt, (size_t)n * sizeof *x);
        memcpy(g, gt, (size_t)n * sizeof *g);
        if ((fprev - f) <= opt->ftol * fmax(1.0, fmax(fabs(fprev), fabs(f)))) {
            res->f = f;
            res->gnorm = sqrt(dot(g, g, n));
            res->iterations = it + 1;
            res->status = AV_LBFGS_FTOL;
            break;
        }
    }
done:
    free(h.s);
    free(h.y);
    free(h.rho);
    free(h.alpha);
    free(g);
    free(d);
    free(xt);
    free(gt);
    return rc;
}
