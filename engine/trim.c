/* trim.c — longitudinal trim and momentum inflow (see trim.h). */
#include "engine/trim.h"
#include "engine/engine.h"

#include <math.h>
#include <stdio.h>

/* f(lambda) = lambda + v - C_T / (2 sqrt(lambda^2 + mu^2)) and f'. */
static double inflow_f(double l, double mu, double v, double ct, double *df)
{
    double q = l * l + mu * mu;
    double s = sqrt(q);
    *df = 1.0 + ct * l / (2.0 * q * s);
    return l + v - ct / (2.0 * s);
}

/* Largest root bracket [*a, *b] with f(a) < 0 <= f(b). f is increasing for
 * lambda >= 0, so if f(0) <= 0 the bracket is [0, hi]; otherwise every root
 * is negative (windmill/vortex-ring side) and the largest is found by a scan
 * down from 0. */
static int inflow_bracket(double mu, double v, double ct, double *a, double *b)
{
    double lo = -v;                                  /* lambda_i > 0 => lambda > -v */
    double hi = 0.5 * (-v + sqrt(v * v + 2.0 * ct)); /* f(hi) >= 0 */
    double d;
    if (mu == 0.0 || inflow_f(0.0, mu, v, ct, &d) <= 0.0) {
        *a = lo > 0.0 ? lo : 0.0;
        *b = hi;
        return 0;
    }
    const int nscan = 400;
    double x1 = 0.0;
    for (int k = 1; k <= nscan; k++) {
        double x0 = lo * k / nscan; /* lo < 0 here */
        if (inflow_f(x0, mu, v, ct, &d) < 0.0) {
            *a = x0;
            *b = x1;
            return 0;
        }
        x1 = x0;
    }
    return -1;
}

int trim_momentum_inflow(double mu, double v, double ct, double guess, double *lambda, char *err, size_t n)
{
    if (!(mu >= 0.0 && mu < 10.0)) return engine_error(err, n, ENGINE_EINVAL, "mu must lie in [0, 10) (got %g)", mu);
    if (!(ct > 0.0 && ct < 1.0)) return engine_error(err, n, ENGINE_EINVAL, "ct must lie in (0, 1) (got %g)", ct);
    if (!isfinite(v) || fabs(v) > 100.0)
        return engine_error(err, n, ENGINE_EINVAL, "inflow: free-stream normal component out of range (got %g)", v);
    double a, b;
    if (inflow_bracket(mu, v, ct, &a, &b) != 0)
        return engine_error(err, n, ENGINE_ENOCONV, "inflow: no root bracketed (got %g)", v);
    double x = (isfinite(guess) && guess > a && guess < b) ? guess : 0.5 * (a + b);
    for (int it = 0; it < 200; it++) {
        double df, f = inflow_f(x, mu, v, ct, &df);
        if (f < 0.0)
            a = x;
        else
            b = x;
        double xn = (df > 0.0) ? x - f / df : 0.5 * (a + b);
        if (!(xn > a && xn < b)) xn = 0.5 * (a + b); /* Newton left the bracket: bisect */
        if (fabs(xn - x) <= 1e-15 * (fabs(xn) + 1e-300) || b - a <= 1e-16 * fabs(b)) {
            *lambda = xn;
            return 0;
        }
        x = xn;
    }
    *lambda = x;
    return 0;
}

int trim_inflow_ratio(double mu, double ct, double alpha_tpp, double guess, double *lambda, char *err, size_t n)
{
    if (!(fabs(alpha_tpp) < 1.5))
        return engine_error(err, n, ENGINE_EINVAL, "alpha_tpp must lie in (-1.5, 1.5) rad (got %g)", alpha_tpp);
    return trim_momentum_inflow(mu, mu * tan(alpha_tpp), ct, guess, lambda, err, n);
}

int trim_alpha_from_inflow(double lambda, double mu, double ct, double *alpha_tpp, char *err, size_t n)
{
    if (!(mu >= 0.0) || !(ct > 0.0) || !isfinite(lambda))
        return engine_error(err, n, ENGINE_EINVAL, "alpha from inflow: need mu >= 0, ct > 0, finite lambda (got %g)",
                            lambda);
    if (lambda == 0.0 && mu == 0.0)
        return engine_error(err, n, ENGINE_EINVAL, "alpha from inflow: lambda = 0 in hover (got %g)", lambda);
    double li = ct / (2.0 * sqrt(lambda * lambda + mu * mu)); /* induced part */
    if (mu == 0.0) {
        double r = li - lambda;
        *alpha_tpp = fabs(r) <= 1e-9 * fabs(lambda) ? 0.0 : (r > 0 ? M_PI_2 : -M_PI_2);
        return 0;
    }
    *alpha_tpp = atan((li - lambda) / mu);
    return 0;
}

double trim_drag_to_weight(double mu, double ct, double fe_over_a)
{
    return fe_over_a * mu * mu / (2.0 * ct); /* eq. 2.17 */
}

double trim_hub_force_to_weight(double mu, double ct, double solidity, double cd0)
{
    if (cd0 <= 0.0 || mu <= 0.0) return 0.0;
    double m = mu > TRIM_HUB_FORCE_MU_FADE ? mu : TRIM_HUB_FORCE_MU_FADE;
    double h = solidity * cd0 / 8.0 * (1.0 + 4.6 * m * m) / (m * ct); /* eq. 2.18 */
    if (mu < TRIM_HUB_FORCE_MU_FADE) h *= (mu / TRIM_HUB_FORCE_MU_FADE) * (mu / TRIM_HUB_FORCE_MU_FADE);
    return h;
}

double trim_alpha_tpp(double mu, double ct, double fe_over_a, double solidity, double cd0, double gamma,
                      double ax_over_g, double load_factor)
{
    double nf = load_factor > 0.0 ? load_factor : 1.0;
    double dw = trim_drag_to_weight(mu, ct, fe_over_a);          /* D_f / T */
    double hw = trim_hub_force_to_weight(mu, ct, solidity, cd0); /* H / T */
    return -(dw + hw) - (gamma + ax_over_g) / nf;                /* eq. 2.16 */
}

double trim_qsam_flight_path(double gamma, double ax_over_g) { return gamma + ax_over_g; }

static int flight_validate(const trim_flight *f, char *err, size_t n)
{
    if (!(f->airspeed_m_s >= 0.0 && f->airspeed_m_s < 200.0))
        return engine_error(err, n, ENGINE_EINVAL, "airspeed_m_s must lie in [0, 200) (got %g)", f->airspeed_m_s);
    if (!(fabs(f->flight_path_rad) < 1.0))
        return engine_error(err, n, ENGINE_EINVAL, "flight_path_deg must lie within +-57 deg (got %g)",
                            f->flight_path_rad);
    if (!(f->mass_kg > 0.0)) return engine_error(err, n, ENGINE_EINVAL, "mass_kg must be > 0 (got %g)", f->mass_kg);
    if (!(f->rotor_rpm > 0.0))
        return engine_error(err, n, ENGINE_EINVAL, "rotor_rpm must be > 0 (got %g)", f->rotor_rpm);
    if (!(f->density_kg_m3 > 0.0) || !(f->sound_speed_m_s > 0.0))
        return engine_error(err, n, ENGINE_EINVAL, "density and sound speed must be > 0 (got %g)", f->density_kg_m3);
    if (!(f->radius_m > 0.0)) return engine_error(err, n, ENGINE_EINVAL, "radius_m must be > 0 (got %g)", f->radius_m);
    if (!(f->flat_plate_area_m2 >= 0.0) || !(f->cd0 >= 0.0) || !(f->solidity >= 0.0))
        return engine_error(err, n, ENGINE_EINVAL, "flat_plate_area_m2, cd0 and solidity must be >= 0 (got %g)",
                            f->cd0);
    if (!(fabs(f->bank_rad) < 1.4))
        return engine_error(err, n, ENGINE_EINVAL, "bank_deg must lie within +-80 deg (got %g)", f->bank_rad);
    if (!isfinite(f->accel_m_s2) || fabs(f->accel_m_s2) > 3.0 * UNITS_G0)
        return engine_error(err, n, ENGINE_EINVAL, "accel_m_s2 must lie within +-3 g (got %g)", f->accel_m_s2);
    return 0;
}

int trim_from_flight(const trim_flight *f, trim_result *out, char *err, size_t n)
{
    if (!f || !out) return engine_error(err, n, ENGINE_EINVAL, "trim: no flight or output (got %g)", 0.0);
    int rc = flight_validate(f, err, n);
    if (rc) return rc;
    double area = M_PI * f->radius_m * f->radius_m;
    double vt = f->rotor_rpm * 2.0 * M_PI / 60.0 * f->radius_m; /* Omega R */
    double nf = 1.0 / cos(f->bank_rad);                         /* load factor */
    out->tip_speed_m_s = vt;
    out->load_factor = nf;
    out->mu = f->airspeed_m_s / vt;                                             /* eq. 2.8 */
    out->mach_hover = vt / f->sound_speed_m_s;                                  /* eq. 2.6 */
    out->ct = nf * f->mass_kg * UNITS_G0 / (f->density_kg_m3 * area * vt * vt); /* eq. 2.21 */
    if (!(out->ct < 1.0))
        return engine_error(err, n, ENGINE_EINVAL, "trim: thrust coefficient out of range (got %g)", out->ct);
    out->drag_to_weight = trim_drag_to_weight(out->mu, out->ct, f->flat_plate_area_m2 / area);
    out->hub_force_to_weight = trim_hub_force_to_weight(out->mu, out->ct, f->solidity, f->cd0);
    out->alpha_tpp = trim_alpha_tpp(out->mu, out->ct, f->flat_plate_area_m2 / area, f->solidity, f->cd0,
                                    f->flight_path_rad, f->accel_m_s2 / UNITS_G0, nf);
    if (!(fabs(out->alpha_tpp) < 1.5))
        return engine_error(err, n, ENGINE_EINVAL, "trim: tip-path-plane angle out of range (rad) (got %g)",
                            out->alpha_tpp);
    return trim_inflow_ratio(out->mu, out->ct, out->alpha_tpp, NAN, &out->lambda, err, n);
}
