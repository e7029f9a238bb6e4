/*
 * fwh.c — compact Farassat 1A kernels and observer-time resampling.
 *
 * Sources: Farassat's Formulation 1A (thickness and loading terms) in the
 * compact form used by ANOPP2 and AcousticAnalogies.jl: a section of volume
 * V radiates p = rho0 V / (4 pi) [ (1/(1-M_r)) d/dtau ( (1/(1-M_r)) d/dtau
 * (1/(r (1-M_r))) ) ] (the monopole source rho0 v_n delta(f) of a rigid body
 * is rho0 d(chi)/dtau, chi its indicator function), and a force per span l on
 * the fluid radiates
 *   4 pi p = l'.r^/(c r (1-M_r)^2) + (l.r^ - l.M)/(r^2 (1-M_r)^2)
 *          + l.r^ (r M'.r^ + c (M_r - M^2)) / (c r^2 (1-M_r)^3).
 */
#include "engine/fwh.h"

#include <math.h>
#include <stddef.h>

static inline double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

double fwh_delay(const double d[3], const double u[3], double c)
{
    double du = dot3(d, u), dd = dot3(d, d), a = c * c - dot3(u, u);
    return (sqrt(du * du + a * dd) - du) / a;
}

double fwh_emission_time_linear(double t, const double x0[3], const double w[3], const double y0[3], const double v[3],
                                double c)
{
    double tau = t;
    for (int it = 0; it < 60; it++) {
        double R[3];
        for (int k = 0; k < 3; k++) R[k] = x0[k] + w[k] * t - y0[k] - v[k] * tau;
        double r = sqrt(dot3(R, R));
        double g = t - tau - r / c;
        double dg = -1.0 + dot3(R, v) / (r * c); /* dg/dtau = -(1 - M_r) */
        double step = g / dg;
        tau -= step;
        if (fabs(step) <= 1e-15 * (1.0 + fabs(tau))) break;
    }
    return tau;
}

/* The kernel loop is written over plain arrays, branch-free (one body
 * specialised for the thickness-only and the full outputs), so that it
 * vectorises; the clones let the loader pick AVX-512 or AVX2/FMA where the
 * CPU has it (runtime dispatch, never -march). */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(__SANITIZE_ADDRESS__)
#define FWH_CLONES __attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
#else
#define FWH_CLONES
#endif

static inline __attribute__((always_inline)) void kernel_body(
    const fwh_frame *f, const fwh_medium *m, const double x[3], double rho, double xi, double zeta,
    const double *restrict cs, const double *restrict sn, int n, double tau0, double *restrict ot, double *restrict oq,
    double *restrict o1n, double *restrict o2n, double *restrict o1p, double *restrict o2p, double *restrict o1r,
    const int dip, const double *restrict mz, const double *restrict mzd, const double *restrict mzdd,
    const double *restrict mzddd, const double *restrict msl, const double *restrict msld, const int mov)
{
    const double c = m->c, ic = 1.0 / c, s = f->rate, s2 = s * s;
    const double ux = m->u[0], uy = m->u[1], uz = m->u[2];
    const double a2 = c * c - (ux * ux + uy * uy + uz * uz), ia2 = 1.0 / a2;
    const double dphi = 2.0 * M_PI / n / s, k4pi = 1.0 / (4.0 * M_PI);
    /* observer relative to the hub, and the constant part e3 zeta */
    double xr[3];
    for (int k = 0; k < 3; k++) xr[k] = x[k] - f->h[k] - f->e3[k] * zeta;
    const double e10 = f->e1[0], e11 = f->e1[1], e12 = f->e1[2];
    const double e20 = f->e2[0], e21 = f->e2[1], e22 = f->e2[2];
    const double e30 = f->e3[0], e31 = f->e3[1], e32 = f->e3[2];
    const double xr0 = xr[0], xr1 = xr[1], xr2 = xr[2];
    for (int i = 0; i < n; i++) {
        const double co = cs[i], si = sn[i];
        /* in-plane position P = rho e_r + xi e_phi, e_r = (co, si), e_phi = (-si, co) */
        const double p1 = rho * co - xi * si, p2 = rho * si + xi * co;
        const double Y0 = p1 * e10 + p2 * e20, Y1 = p1 * e11 + p2 * e21, Y2 = p1 * e12 + p2 * e22;
        const double v0 = s * (-p2 * e10 + p1 * e20), v1 = s * (-p2 * e11 + p1 * e21),
                     v2 = s * (-p2 * e12 + p1 * e22); /* e3 x P times rate */
        double A0 = -s2 * Y0, A1 = -s2 * Y1, A2 = -s2 * Y2;
        double J0 = -s2 * v0, J1 = -s2 * v1, J2 = -s2 * v2;
        double V0 = v0 - ux, V1 = v1 - uy, V2 = v2 - uz; /* velocity relative to the medium */
        double d0 = xr0 - Y0, d1 = xr1 - Y1, d2 = xr2 - Y2;
        if (mov) {
            /* the section displaced along e3 by z(tau) (fwh_kernel_moving) */
            const double z = mz[i], zd = mzd[i], zdd = mzdd[i], zddd = mzddd[i];
            d0 -= e30 * z, d1 -= e31 * z, d2 -= e32 * z;
            V0 += e30 * zd, V1 += e31 * zd, V2 += e32 * zd;
            A0 += e30 * zdd, A1 += e31 * zdd, A2 += e32 * zdd;
            J0 += e30 * zddd, J1 += e31 * zddd, J2 += e32 * zddd;
        }
        double du = d0 * ux + d1 * uy + d2 * uz, dd = d0 * d0 + d1 * d1 + d2 * d2;
        double g = (sqrt(du * du + a2 * dd) - du) * ia2;
        double R0 = d0 - ux * g, R1 = d1 - uy * g, R2 = d2 - uz * g;
        double r = c * g, ir = 1.0 / r;
        double h0 = R0 * ir, h1 = R1 * ir, h2 = R2 * ir; /* unit radiation vector */
        double Vr = V0 * h0 + V1 * h1 + V2 * h2;
        double VV = V0 * V0 + V1 * V1 + V2 * V2;
        double Ar = A0 * h0 + A1 * h1 + A2 * h2;
        double Mr = Vr * ic, omr = 1.0 - Mr, iomr = 1.0 / omr;
        ot[i] = tau0 + i * dphi + g;
        if (!dip) {
            double Jr = J0 * h0 + J1 * h1 + J2 * h2;
            double VA = V0 * A0 + V1 * A1 + V2 * A2;
            double D = r * omr, iD = 1.0 / D;
            double rd = -Vr;                             /* dr/dtau */
            double Dd = rd + (VV - r * Ar) * ic;         /* dD/dtau */
            double rdd = -Ar + (VV - Vr * Vr) * ir;      /* d2r/dtau2 */
            double Ddd = rdd + (3.0 * VA - r * Jr) * ic; /* d2D/dtau2 */
            double iD3 = iD * iD * iD;
            oq[i] = k4pi * r * iD * (-(rd * Dd + r * Ddd) * iD3 + 3.0 * r * Dd * Dd * iD3 * iD);
        } else {
            double M2 = VV * ic * ic;
            double c1 = k4pi * ic * ir * iomr * iomr;                                             /* K1 = c1 r^ */
            double c2 = k4pi * ir * ir * iomr * iomr;                                             /* (r^ - M) term */
            double c3 = k4pi * (r * Ar * ic + c * (Mr - M2)) * ic * ir * ir * iomr * iomr * iomr; /* r^ term */
            double hn = h0 * e30 + h1 * e31 + h2 * e32;
            double Mn = (V0 * e30 + V1 * e31 + V2 * e32) * ic;
            /* e_phi, e_r in the hub frame */
            double ep0 = -si * e10 + co * e20, ep1 = -si * e11 + co * e21, ep2 = -si * e12 + co * e22;
            double er0 = co * e10 + si * e20, er1 = co * e11 + si * e21, er2 = co * e12 + si * e22;
            double hp = h0 * ep0 + h1 * ep1 + h2 * ep2, hr = h0 * er0 + h1 * er1 + h2 * er2;
            double Mp = (V0 * ep0 + V1 * ep1 + V2 * ep2) * ic;
            double hnd = 0.0; /* r^ . dn/dtau */
            if (mov) {
                /* the load normal tilted by the slope: n = e3 - sl e_r, dn/dtau = -sl' e_r - sl rate e_phi */
                const double sl = msl[i], sld = msld[i];
                const double Mr3 = (V0 * er0 + V1 * er1 + V2 * er2) * ic;
                hn -= sl * hr;
                Mn -= sl * Mr3;
                hnd = -sld * hr - sl * s * hp;
            }
            o1n[i] = c1 * hn;
            o2n[i] = c2 * (hn - Mn) + c3 * hn + c1 * hnd;
            o1p[i] = c1 * hp;
            o2p[i] = c2 * (hp - Mp) + c3 * hp;
            o1r[i] = c1 * hr;
        }
    }
}

FWH_CLONES
static void kernel_thin(const fwh_frame *f, const fwh_medium *m, const double x[3], double rho, double xi, double zeta,
                        const double *cs, const double *sn, int n, double tau0, double *ot, double *oq)
{
    kernel_body(f, m, x, rho, xi, zeta, cs, sn, n, tau0, ot, oq, NULL, NULL, NULL, NULL, NULL, 0, NULL, NULL, NULL,
                NULL, NULL, NULL, 0);
}

FWH_CLONES
static void kernel_dipole(const fwh_frame *f, const fwh_medium *m, const double x[3], double rho, double xi,
                          double zeta, const double *cs, const double *sn, int n, double tau0, double *ot, double *o1n,
                          double *o2n, double *o1p, double *o2p, double *o1r)
{
    kernel_body(f, m, x, rho, xi, zeta, cs, sn, n, tau0, ot, NULL, o1n, o2n, o1p, o2p, o1r, 1, NULL, NULL, NULL, NULL,
                NULL, NULL, 0);
}

/* Chunks of at most FWH_CHUNK samples when the caller does not want some
 * outputs (written to a stack scratch instead). */
#define FWH_CHUNK 256

/* The same with the section moving along e3 (fwh_kernel_moving): not
 * vectorised clones, used only when a blade hook moves the blades. */
static void kernel_thin_mov(const fwh_frame *f, const fwh_medium *m, const double x[3], double rho, double xi,
                            double zeta, const double *cs, const double *sn, int n, double tau0, double *ot, double *oq,
                            const fwh_motion *mv)
{
    kernel_body(f, m, x, rho, xi, zeta, cs, sn, n, tau0, ot, oq, NULL, NULL, NULL, NULL, NULL, 0, mv->z, mv->zd,
                mv->zdd, mv->zddd, mv->sl, mv->sld, 1);
}

static void kernel_dipole_mov(const fwh_frame *f, const fwh_medium *m, const double x[3], double rho, double xi,
                              double zeta, const double *cs, const double *sn, int n, double tau0, double *ot,
                              double *o1n, double *o2n, double *o1p, double *o2p, double *o1r, const fwh_motion *mv)
{
    kernel_body(f, m, x, rho, xi, zeta, cs, sn, n, tau0, ot, NULL, o1n, o2n, o1p, o2p, o1r, 1, mv->z, mv->zd, mv->zdd,
                mv->zddd, mv->sl, mv->sld, 1);
}

void fwh_kernel_moving(const fwh_frame *f, const fwh_medium *m, const double x[3], double rho, double xi, double zeta,
                       const double *cs, const double *sn, int n, double tau0, const fwh_motion *mv,
                       const fwh_kernel_out *out)
{
    if (!mv) {
        fwh_kernel(f, m, x, rho, xi, zeta, cs, sn, n, tau0, out);
        return;
    }
    const double dphi = 2.0 * M_PI / n / f->rate;
    double sc[7][FWH_CHUNK];
    for (int i0 = 0; i0 < n; i0 += FWH_CHUNK) {
        const int nc = n - i0 < FWH_CHUNK ? n - i0 : FWH_CHUNK;
        double *o[7] = {out->t, out->q, out->k1n, out->k2n, out->k1p, out->k2p, out->k1r};
        double *p[7];
        for (int k = 0; k < 7; k++) p[k] = o[k] ? o[k] + i0 : &sc[k][0];
        const fwh_motion mc = {mv->z + i0, mv->zd + i0, mv->zdd + i0, mv->zddd + i0, mv->sl + i0, mv->sld + i0};
        if (out->q || !out->k1n) kernel_thin_mov(f, m, x, rho, xi, zeta, cs + i0, sn + i0, nc, 0.0, p[0], p[1], &mc);
        if (out->k1n)
            kernel_dipole_mov(f, m, x, rho, xi, zeta, cs + i0, sn + i0, nc, 0.0, p[0], p[2], p[3], p[4], p[5], p[6],
                              &mc);
        const double dchunk = 2.0 * M_PI / nc / f->rate;
        for (int i = 0; i < nc; i++) p[0][i] += tau0 + i0 * dphi + i * (dphi - dchunk);
    }
}

void fwh_kernel(const fwh_frame *f, const fwh_medium *m, const double x[3], double rho, double xi, double zeta,
                const double *cs, const double *sn, int n, double tau0, const fwh_kernel_out *out)
{
    const int thick = out->q != NULL || !out->k1n, dip = out->k1n != NULL;
    if (out->t && (!thick || out->q) && (!dip || (out->k2n && out->k1p && out->k2p && out->k1r))) {
        if (thick) kernel_thin(f, m, x, rho, xi, zeta, cs, sn, n, tau0, out->t, out->q);
        if (dip)
            kernel_dipole(f, m, x, rho, xi, zeta, cs, sn, n, tau0, out->t, out->k1n, out->k2n, out->k1p, out->k2p,
                          out->k1r);
        return;
    }
    /* some outputs not wanted: chunks through scratch (same values) */
    const double dphi = 2.0 * M_PI / n / f->rate;
    double sc[7][FWH_CHUNK];
    for (int i0 = 0; i0 < n; i0 += FWH_CHUNK) {
        const int nc = n - i0 < FWH_CHUNK ? n - i0 : FWH_CHUNK;
        double *o[7] = {out->t, out->q, out->k1n, out->k2n, out->k1p, out->k2p, out->k1r};
        double *p[7];
        for (int k = 0; k < 7; k++) p[k] = o[k] ? o[k] + i0 : &sc[k][0];
        /* the body's time origin: sample i0 of the full grid */
        double t0 = tau0 + i0 * dphi;
        /* the kernels use cs/sn of the chunk; the reception time grid step
         * is 2 pi / n / rate of the full grid, so pass n through a shifted
         * origin and correct the step below */
        if (thick) kernel_thin(f, m, x, rho, xi, zeta, cs + i0, sn + i0, nc, 0.0, p[0], p[1]);
        if (dip) kernel_dipole(f, m, x, rho, xi, zeta, cs + i0, sn + i0, nc, 0.0, p[0], p[2], p[3], p[4], p[5], p[6]);
        if (o[0]) {
            const double dchunk = 2.0 * M_PI / nc / f->rate;
            for (int i = 0; i < nc; i++) p[0][i] += t0 + i * (dphi - dchunk);
        }
    }
}

/* Two passes: the interval of every query (a merge, scalar), then the
 * 4-point Lagrange weights (branch-free, one division per query, so the
 * loop vectorises). The node products D_a = prod_{b != a} (x_a - x_b) are
 * of order h^3 (h the node spacing), their product h^12 stays far from
 * underflow for any grid the engine allows. */
/* Pass 2 of fwh_stencil: the weights of nb queries qb in the intervals jb. */
FWH_CLONES __attribute__((optimize("vect-cost-model=unlimited"))) static void stencil_weights(
    const double *restrict t, int n, double period, int nb, const int *restrict jb, const double *restrict qb,
    int *restrict io, double *restrict wo)
{
    for (int kb = 0; kb < nb; kb++) {
        const int jj = jb[kb];
        const double q = qb[kb];
        const int b0 = jj < 1, b2 = jj + 1 >= n, b3 = jj + 2 >= n; /* wrapped nodes */
        const int i0 = jj - 1 + b0 * n, i2 = jj + 1 - b2 * n, i3 = jj + 2 - b3 * n;
        const double x0 = t[i0] - b0 * period, x1 = t[jj];
        const double x2 = t[i2] + b2 * period, x3 = t[i3] + b3 * period;
        const double a = q - x0, b = q - x1, cc = q - x2, d = q - x3;
        const double d01 = x0 - x1, d02 = x0 - x2, d03 = x0 - x3, d12 = x1 - x2, d13 = x1 - x3, d23 = x2 - x3;
        const double D0 = d01 * d02 * d03, D1 = -d01 * d12 * d13, D2 = d02 * d12 * d23, D3 = -d03 * d13 * d23;
        const double D01 = D0 * D1, D23 = D2 * D3, inv = 1.0 / (D01 * D23);
        wo[4 * kb] = b * cc * d * (D1 * D23) * inv;
        wo[4 * kb + 1] = a * cc * d * (D0 * D23) * inv;
        wo[4 * kb + 2] = a * b * d * (D01 * D3) * inv;
        wo[4 * kb + 3] = a * b * cc * (D01 * D2) * inv;
        io[kb] = i0;
    }
}

#define FWH_SBLOCK 256

/* Pass 1 as a count instead of a per-query search: the node copies t[j] + m
 * period are walked once in increasing order, each adding one at the first
 * query at or after it; a prefix sum over the block then gives every query
 * its interval F = m n + j (no data-dependent branch per query, which the
 * scalar merge paid in mispredictions: node spacing against the query step
 * varies with the Doppler factor). */
FWH_CLONES
void fwh_stencil(const double *t, int n, double period, double q0, double dq, int nq, int *idx, double *w)
{
    const double t0 = t[0], idq = 1.0 / dq;
    double qb[FWH_SBLOCK];
    int jb[FWH_SBLOCK], cnt[FWH_SBLOCK + 1];
    /* the interval of the first query: period count m, node j (t[j] <= q0 - m period < t[j + 1]) */
    double m = floor((q0 - t0) / period), qr = q0 - period * m;
    if (qr >= t0 + period) m += 1.0, qr -= period;
    if (qr < t0) m -= 1.0, qr += period;
    int lo = 0, hi = n; /* t[n] = t0 + period */
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (t[mid] <= qr)
            lo = mid;
        else
            hi = mid;
    }
    int j = lo;     /* the current query's interval */
    int cj = j + 1; /* the next node copy to count: node cj (mod n) of period cm */
    double cm = m;
    if (cj == n) cj = 0, cm += 1.0;
    for (int k0 = 0; k0 < nq; k0 += FWH_SBLOCK) {
        const int nb = nq - k0 < FWH_SBLOCK ? nq - k0 : FWH_SBLOCK;
        const double qs = q0 + k0 * dq, qlast = q0 + (k0 + nb - 1) * dq;
        for (int kb = 0; kb <= nb; kb++) cnt[kb] = 0;
        for (;;) {
            const double T = t[cj] + period * cm;
            if (T > qlast) break;
            double e = ceil((T - qs) * idq);
            int kt = e < 0.0 ? 0 : (e > nb - 1 ? nb - 1 : (int)e);
            cnt[kt]++;
            if (++cj == n) cj = 0, cm += 1.0;
        }
        for (int kb = 0; kb < nb; kb++) {
            j += cnt[kb];
            while (j >= n) j -= n, m += 1.0;
            jb[kb] = j;
            qb[kb] = q0 + (k0 + kb) * dq - period * m;
        }
        stencil_weights(t, n, period, nb, jb, qb, idx + k0, w + 4 * (size_t)k0);
    }
}

void fwh_apply(const int *idx, const double *w, int nq, const double *s, double *out)
{
    for (int k = 0; k < nq; k++) {
        const double *sp = s + idx[k], *wk = w + 4 * k;
        out[k] += wk[0] * sp[0] + wk[1] * sp[1] + wk[2] * sp[2] + wk[3] * sp[3];
    }
}

void fwh_pad(double *s, int n)
{
    s[n] = s[0];
    s[n + 1] = s[1 % n];
    s[n + 2] = s[2 % n];
}
