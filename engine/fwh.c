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

static inline double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

double fwh_delay(const double d[3], const double u[3], double c)
{
    double du = dot3(d, u), dd = dot3(d, d), a = c * c - dot3(u, u);
    return (sqrt(du * du + a * dd) - du) / a;
}

double fwh_emission_time_linear(double t, const double x0[3], const double w[3],
                                const double y0[3], const double v[3], double c)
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

/* The kernel loop is written over plain arrays so that it vectorises; the
 * clones let the loader pick AVX2/FMA where the CPU has it. */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(__SANITIZE_ADDRESS__)
#define FWH_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define FWH_CLONES
#endif

FWH_CLONES
void fwh_kernel(const fwh_frame *f, const fwh_medium *m, const double x[3], double rho, double xi,
                double zeta, const double *cs, const double *sn, int n, double tau0,
                const fwh_kernel_out *out)
{
    const double c = m->c, ic = 1.0 / c, s = f->rate, s2 = s * s;
    const double ux = m->u[0], uy = m->u[1], uz = m->u[2];
    const double a2 = c * c - (ux * ux + uy * uy + uz * uz), ia2 = 1.0 / a2;
    const double dphi = 2.0 * M_PI / n / s, k4pi = 1.0 / (4.0 * M_PI);
    /* observer relative to the hub, and the constant part e3 zeta */
    double xr[3];
    for (int k = 0; k < 3; k++) xr[k] = x[k] - f->h[k] - f->e3[k] * zeta;
    const double *e1 = f->e1, *e2 = f->e2, *e3 = f->e3;
    double *ot = out->t, *oq = out->q, *o1n = out->k1n, *o2n = out->k2n, *o1p = out->k1p, *o2p = out->k2p,
           *o1r = out->k1r;
    for (int i = 0; i < n; i++) {
        const double co = cs[i], si = sn[i];
        /* in-plane position P = rho e_r + xi e_phi, e_r = (co, si), e_phi = (-si, co) */
        const double p1 = rho * co - xi * si, p2 = rho * si + xi * co;
        double Y[3], V[3], A[3], J[3];
        for (int k = 0; k < 3; k++) {
            double yk = p1 * e1[k] + p2 * e2[k];     /* position rel. hub, in plane */
            double vk = s * (-p2 * e1[k] + p1 * e2[k]); /* e3 x P times rate */
            Y[k] = yk;
            A[k] = -s2 * yk;
            J[k] = -s2 * vk;
            V[k] = vk - m->u[k];                     /* velocity relative to the medium */
        }
        double d0 = xr[0] - Y[0], d1 = xr[1] - Y[1], d2 = xr[2] - Y[2];
        double du = d0 * ux + d1 * uy + d2 * uz, dd = d0 * d0 + d1 * d1 + d2 * d2;
        double g = (sqrt(du * du + a2 * dd) - du) * ia2;
        double R0 = d0 - ux * g, R1 = d1 - uy * g, R2 = d2 - uz * g;
        double r = c * g, ir = 1.0 / r;
        double h0 = R0 * ir, h1 = R1 * ir, h2 = R2 * ir; /* unit radiation vector */
        double Vr = V[0] * h0 + V[1] * h1 + V[2] * h2;
        double VV = V[0] * V[0] + V[1] * V[1] + V[2] * V[2];
        double Ar = A[0] * h0 + A[1] * h1 + A[2] * h2;
        double Jr = J[0] * h0 + J[1] * h1 + J[2] * h2;
        double VA = V[0] * A[0] + V[1] * A[1] + V[2] * A[2];
        double Mr = Vr * ic, omr = 1.0 - Mr, iomr = 1.0 / omr;
        double D = r * omr, iD = 1.0 / D;
        double rd = -Vr;                                   /* dr/dtau */
        double Dd = rd + (VV - r * Ar) * ic;               /* dD/dtau */
        double rdd = -Ar + (VV - Vr * Vr) * ir;            /* d2r/dtau2 */
        double Ddd = rdd + (3.0 * VA - r * Jr) * ic;       /* d2D/dtau2 */
        double iD3 = iD * iD * iD;
        if (ot) ot[i] = tau0 + i * dphi + g;
        if (oq) oq[i] = k4pi * r * iD * (-(rd * Dd + r * Ddd) * iD3 + 3.0 * r * Dd * Dd * iD3 * iD);
        if (o1n) {
            double M2 = VV * ic * ic;
            double c1 = k4pi * ic * ir * iomr * iomr;                 /* K1 = c1 r^ */
            double c2 = k4pi * ir * ir * iomr * iomr;                 /* (r^ - M) term */
            double c3 = k4pi * (r * Ar * ic + c * (Mr - M2)) * ic * ir * ir * iomr * iomr * iomr; /* r^ term */
            double hn = h0 * e3[0] + h1 * e3[1] + h2 * e3[2];
            double Mn = (V[0] * e3[0] + V[1] * e3[1] + V[2] * e3[2]) * ic;
            /* e_phi, e_r in the hub frame */
            double ep0 = -si * e1[0] + co * e2[0], ep1 = -si * e1[1] + co * e2[1], ep2 = -si * e1[2] + co * e2[2];
            double er0 = co * e1[0] + si * e2[0], er1 = co * e1[1] + si * e2[1], er2 = co * e1[2] + si * e2[2];
            double hp = h0 * ep0 + h1 * ep1 + h2 * ep2, hr = h0 * er0 + h1 * er1 + h2 * er2;
            double Mp = (V[0] * ep0 + V[1] * ep1 + V[2] * ep2) * ic;
            o1n[i] = c1 * hn;
            o2n[i] = c2 * (hn - Mn) + c3 * hn;
            o1p[i] = c1 * hp;
            o2p[i] = c2 * (hp - Mp) + c3 * hp;
            o1r[i] = c1 * hr;
        }
    }
}

/* 4-point Lagrange weights at q on nodes x0..x3. */
static inline void lagrange4(double q, double x0, double x1, double x2, double x3, double *w)
{
    double a = q - x0, b = q - x1, cc = q - x2, d = q - x3;
    w[0] = b * cc * d / ((x0 - x1) * (x0 - x2) * (x0 - x3));
    w[1] = a * cc * d / ((x1 - x0) * (x1 - x2) * (x1 - x3));
    w[2] = a * b * d / ((x2 - x0) * (x2 - x1) * (x2 - x3));
    w[3] = a * b * cc / ((x3 - x0) * (x3 - x1) * (x3 - x2));
}

/* Periodically extended node j (any integer). */
static inline double text(const double *t, int n, double period, int j)
{
    int wrap = 0;
    while (j < 0) { j += n; wrap--; }
    while (j >= n) { j -= n; wrap++; }
    return t[j] + wrap * period;
}

void fwh_stencil(const double *t, int n, double period, double q0, double dq, int nq, int *idx,
                 double *w)
{
    const double tend = t[0] + period;
    int j = -1;
    double prev = 0.0;
    for (int k = 0; k < nq; k++) {
        double q = q0 + k * dq - t[0];
        q = t[0] + (q - period * floor(q / period)); /* into [t0, t0 + period) */
        if (q >= tend) q -= period;
        if (j < 0 || q < prev) {
            /* binary search for the interval t[j] <= q < t[j+1] */
            int lo = 0, hi = n; /* t[n] = tend */
            while (hi - lo > 1) {
                int mid = (lo + hi) / 2;
                if (t[mid] <= q) lo = mid; else hi = mid;
            }
            j = lo;
        } else {
            while (j + 1 < n && t[j + 1] <= q) j++;
        }
        prev = q;
        lagrange4(q, text(t, n, period, j - 1), t[j], text(t, n, period, j + 1),
                  text(t, n, period, j + 2), &w[4 * k]);
        idx[k] = j == 0 ? n - 1 : j - 1;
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
