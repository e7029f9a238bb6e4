/* wake.c — Beddoes prescribed wake (see wake.h). */
#include "engine/wake.h"
#include "engine/engine.h"
#include "engine/trim.h"

#include <math.h>
#include <stdio.h>

/* Eq. 2.25 is eq. 2.19 in the total down-flow l = lambda_i0 - mu_z:
 * l = -mu_z + C_T / (2 sqrt(l^2 + mu_x^2)). */
int wake_mean_induced_inflow(double mux, double muz, double ct, double *lambda_i0, char *err, size_t n)
{
    double l;
    int rc = trim_momentum_inflow(fabs(mux), muz, ct, NAN, &l, err, n);
    if (rc) return rc;
    *lambda_i0 = l + muz;
    return 0;
}

double wake_skew_angle(double mux, double muz, double lambda_i0)
{
    return atan2(fabs(mux), fabs(lambda_i0 - muz)); /* = |atan(mu_x/(lambda_i0 - mu_z))|, eq. 2.26 */
}

int wake_init(wake_model *w, const wake_params *p, char *err, size_t n)
{
    if (!w || !p) return engine_error(err, n, ENGINE_EINVAL, "wake: no model or parameters (got %g)", 0.0);
    if (!(p->mu >= 0.0 && p->mu < 1.0))
        return engine_error(err, n, ENGINE_EINVAL, "wake: mu must lie in [0, 1) (got %g)", p->mu);
    if (!(p->ct > 0.0 && p->ct < 0.1))
        return engine_error(err, n, ENGINE_EINVAL, "wake: ct must lie in (0, 0.1) (got %g)", p->ct);
    if (!(fabs(p->alpha_tpp) < 0.8))
        return engine_error(err, n, ENGINE_EINVAL, "wake: alpha_tpp must lie within +-0.8 rad (got %g)", p->alpha_tpp);
    if (!isfinite(p->A) || !isfinite(p->B) || !isfinite(p->C))
        return engine_error(err, n, ENGINE_EINVAL, "wake: A, B, C must be finite (got %g)", (double)(p->A));
    if (!(p->rr > 0.0 && p->rr <= 1.5))
        return engine_error(err, n, ENGINE_EINVAL, "wake: rr must lie in (0, 1.5] (got %g)", p->rr);
    if (!(p->D > 0.0 && p->D <= 2.0))
        return engine_error(err, n, ENGINE_EINVAL, "wake: D must lie in (0, 2] (got %g)", (double)(p->D));
    w->p = *p;
    w->mux = p->mu * cos(p->alpha_tpp);
    w->muz = p->mu * sin(p->alpha_tpp);
    int rc = wake_mean_induced_inflow(w->mux, w->muz, p->ct, &w->lambda_i0, err, n);
    if (rc) return rc;
    w->chi = wake_skew_angle(w->mux, w->muz, w->lambda_i0);
    w->lambda1 = 0.145 + 27.0 * p->ct; /* eq. 2.31b */
    return 0;
}

double wake_vortex_radius(const wake_model *w, double phi)
{
    if (!w->p.contraction) return w->p.rr;
    return w->p.rr * (w->p.D + (1.0 - w->p.D) * exp(-w->lambda1 * phi)); /* eq. 2.31a */
}

double wake_inflow(const wake_model *w, double x, double y, double rv)
{
    double ay = fabs(y);
    return w->lambda_i0 * (w->p.A * w->chi * (x / rv - ay * ay * ay) + 2.0 * w->p.B * w->mux * y / rv + w->p.C);
}

void wake_position_cs(const wake_model *w, double c, double s, double phi, double rv, double *x, double *y, double *z)
{
    double ay = fabs(rv * s);
    *x = rv * c + w->mux * phi; /* eq. 2.30a */
    *y = rv * s;                /* eq. 2.30b */
    *z = w->muz * phi -
         w->lambda_i0 *
             (w->p.A * w->chi * (c + w->mux * phi / (2.0 * rv) - ay * ay * ay) + 2.0 * w->p.B * w->mux * s + w->p.C) *
             phi; /* eq. 2.29 */
}

void wake_position(const wake_model *w, double psi_v, double phi, double *x, double *y, double *z)
{
    wake_position_cs(w, cos(psi_v), sin(psi_v), phi, wake_vortex_radius(w, phi), x, y, z);
}
