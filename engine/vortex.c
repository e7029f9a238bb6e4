/* vortex.c — Vatistas core, core growth, strength, Biot-Savart (see vortex.h). */
#include "engine/vortex.h"
#include "engine/engine.h"

#include <math.h>
#include <string.h>

double vortex_vatistas(double gamma, double r, double rc, double n)
{
    /* scaled by the larger of rc and r so that large n neither under- nor overflows */
    double ar = fabs(r), m = rc > ar ? rc : ar;
    if (!(m > 0.0)) return 0.0;
    double rn = pow(rc / m, 2.0 * n) + pow(ar / m, 2.0 * n);
    return gamma * r / (2.0 * M_PI * m * m * pow(rn, 1.0 / n)); /* eq. 2.34 */
}

double vortex_core_radius(double r0, double cv, double phi, int growth)
{
    double rc = growth ? sqrt(r0 * r0 + 4.0 * cv * (phi > 0.0 ? phi : 0.0)) : r0; /* eq. 2.36 */
    return rc > VORTEX_RC_MIN ? rc : VORTEX_RC_MIN;
}

double vortex_nominal_strength(double ct, int blades) { return 2.0 * M_PI * ct / blades; /* eq. 2.38 */ }

double vortex_strength(double gamma_nominal, double g0, double g1c, double g1s, double psi_v)
{
    return gamma_nominal * (g0 + g1s * sin(psi_v) + g1c * cos(psi_v)); /* eq. 2.37 */
}

void vortex_segment_velocity(const double a[3], const double b[3], double gamma, double rc, const double p[3],
                             double v[3])
{
    double r0[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    double r1[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
    double r2[3] = {p[0] - b[0], p[1] - b[1], p[2] - b[2]};
    double c[3] = {r1[1] * r2[2] - r1[2] * r2[1], r1[2] * r2[0] - r1[0] * r2[2], r1[0] * r2[1] - r1[1] * r2[0]};
    double c2 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    double r0sq = r0[0] * r0[0] + r0[1] * r0[1] + r0[2] * r0[2];
    double l1 = sqrt(r1[0] * r1[0] + r1[1] * r1[1] + r1[2] * r1[2]);
    double l2 = sqrt(r2[0] * r2[0] + r2[1] * r2[1] + r2[2] * r2[2]);
    v[0] = v[1] = v[2] = 0.0;
    if (r0sq <= 0.0 || l1 <= 0.0 || l2 <= 0.0) return;
    if (rc < VORTEX_RC_MIN) rc = VORTEX_RC_MIN;
    double h2 = c2 / r0sq;
    double dot =
        (r0[0] * r1[0] + r0[1] * r1[1] + r0[2] * r1[2]) / l1 - (r0[0] * r2[0] + r0[1] * r2[1] + r0[2] * r2[2]) / l2;
    double f = gamma / (4.0 * M_PI) * dot / (r0sq * sqrt(rc * rc * rc * rc + h2 * h2));
    v[0] = f * c[0];
    v[1] = f * c[1];
    v[2] = f * c[2];
}

/* The hot kernel, vectorised over the points (structure of arrays, no
 * reduction); the node distance |P - node| is shared by consecutive
 * segments. One body, instantiated for a vector width W with a sqrt
 * operation: AVX2 (4 doubles) when the CPU has it, SSE2 (2) otherwise, and
 * a scalar tail. (Explicit vector types because GCC's optimize attribute
 * cannot lift math-errno, which blocks auto-vectorised sqrt at -O2.) */
#define CHAIN_BODY(VT, W, VSQRT)                                                      \
    do {                                                                              \
        int nv = np - np % (W);                                                       \
        for (int k = 0; k + 1 < nn; k++) {                                            \
            const double ax = x[k], ay = y[k], az = z[k];                             \
            const double bx = x[k + 1], by = y[k + 1], bz = z[k + 1];                 \
            const double r0x = bx - ax, r0y = by - ay, r0z = bz - az;                 \
            const double r0sq = r0x * r0x + r0y * r0y + r0z * r0z;                    \
            if (!(r0sq > 0.0)) {                                                      \
                chain_node_dist(bx, by, bz, np, px, lscr);                            \
                continue;                                                             \
            }                                                                         \
            const double ir0s = 1.0 / r0sq, gs = g4pi[k] * ir0s, rc4s = rc4[k];       \
            const double cxs = ay * bz - az * by;                                     \
            const double qbs = by * by + bz * bz;                                     \
            const double eas = r0y * ay + r0z * az, ebs = r0y * by + r0z * bz;        \
            const VT vax = (VT){0} + ax, vbx = (VT){0} + bx, vay = (VT){0} + ay;      \
            const VT vaz = (VT){0} + az, vby = (VT){0} + by, vbz = (VT){0} + bz;      \
            const VT vr0x = (VT){0} + r0x, vea = (VT){0} + eas, veb = (VT){0} + ebs;  \
            const VT vir0 = (VT){0} + ir0s, vg = (VT){0} + gs, vrc4 = (VT){0} + rc4s; \
            const VT vcx2 = (VT){0} + cxs * cxs, vqb = (VT){0} + qbs;                 \
            const VT vtiny = (VT){0} + 1e-300;                                        \
            for (int i = 0; i < nv; i += (W)) {                                       \
                VT p, l1, w;                                                          \
                memcpy(&p, px + i, sizeof p);                                         \
                memcpy(&l1, lscr + i, sizeof l1);                                     \
                memcpy(&w, wz + i, sizeof w);                                         \
                VT u1 = p - vax, u2 = p - vbx;                                        \
                VT l2 = VSQRT(u2 * u2 + vqb);                                         \
                VT cy = u1 * vbz - vaz * u2, cz = vay * u2 - u1 * vby;                \
                VT h2 = (vcx2 + cy * cy + cz * cz) * vir0;                            \
                VT d1 = vr0x * u1 - vea, d2 = vr0x * u2 - veb;                        \
                VT s = VSQRT(vrc4 + h2 * h2);                                         \
                w += vg * cz * (d1 * l2 - d2 * l1) / (l1 * l2 * s + vtiny);           \
                memcpy(lscr + i, &l2, sizeof l2);                                     \
                memcpy(wz + i, &w, sizeof w);                                         \
            }                                                                         \
            for (int i = nv; i < np; i++) {                                           \
                double u1 = px[i] - ax, u2 = px[i] - bx, l1 = lscr[i];                \
                double l2 = sqrt(u2 * u2 + qbs);                                      \
                double cy = u1 * bz - az * u2, cz = ay * u2 - u1 * by;                \
                double h2 = (cxs * cxs + cy * cy + cz * cz) * ir0s;                   \
                double d1 = r0x * u1 - eas, d2 = r0x * u2 - ebs;                      \
                double s = sqrt(rc4s + h2 * h2);                                      \
                wz[i] += gs * cz * (d1 * l2 - d2 * l1) / (l1 * l2 * s + 1e-300);      \
                lscr[i] = l2;                                                         \
            }                                                                         \
        }                                                                             \
    } while (0)

static void chain_node_dist(double ax, double ay, double az, int np, const double *px, double *lscr)
{
    const double q = ay * ay + az * az;
    for (int i = 0; i < np; i++) {
        double u = px[i] - ax;
        lscr[i] = sqrt(u * u + q);
    }
}

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
typedef double vortex_v2 __attribute__((vector_size(16)));
typedef double vortex_v4 __attribute__((vector_size(32)));
#define VSQRT2(v) ((vortex_v2)_mm_sqrt_pd((__m128d)(v)))
#define VSQRT4(v) ((vortex_v4)_mm256_sqrt_pd((__m256d)(v)))

static void chain_sse2(int nn, const double *x, const double *y, const double *z, const double *g4pi, const double *rc4,
                       int np, const double *px, double *wz, double *lscr)
{
    CHAIN_BODY(vortex_v2, 2, VSQRT2);
}

__attribute__((target("avx2,fma"))) static void chain_avx2(int nn, const double *x, const double *y, const double *z,
                                                           const double *g4pi, const double *rc4, int np,
                                                           const double *px, double *wz, double *lscr)
{
    CHAIN_BODY(vortex_v4, 4, VSQRT4);
}

/* AVX-512: 8 doubles, and no divider at all: the inverse distances are kept
 * (lscr holds 1/|P - node|), 1/sqrt by rsqrt14 refined by two Newton steps
 * (relative error ~1e-16, as the exact form). */
__attribute__((target("avx512f"))) static inline __m512d rsqrt_nr(__m512d x)
{
    const __m512d half = _mm512_set1_pd(0.5), three_half = _mm512_set1_pd(1.5);
    __m512d y = _mm512_rsqrt14_pd(x);
    __m512d hx = _mm512_mul_pd(half, x);
    y = _mm512_mul_pd(y, _mm512_fnmadd_pd(hx, _mm512_mul_pd(y, y), three_half));
    y = _mm512_mul_pd(y, _mm512_fnmadd_pd(hx, _mm512_mul_pd(y, y), three_half));
    return y;
}

__attribute__((target("avx512f"))) static void chain_avx512(int nn, const double *x, const double *y, const double *z,
                                                            const double *g4pi, const double *rc4, int np,
                                                            const double *px, double *wz, double *lscr)
{
    const int nv = np - np % 8;
    const __m512d tiny = _mm512_set1_pd(1e-300);
    {
        const double q0 = y[0] * y[0] + z[0] * z[0];
        const __m512d vax = _mm512_set1_pd(x[0]), vq = _mm512_set1_pd(q0);
        for (int i = 0; i < nv; i += 8) {
            __m512d u = _mm512_sub_pd(_mm512_loadu_pd(px + i), vax);
            _mm512_storeu_pd(lscr + i, rsqrt_nr(_mm512_add_pd(_mm512_fmadd_pd(u, u, vq), tiny)));
        }
        for (int i = nv; i < np; i++) {
            double u = px[i] - x[0];
            lscr[i] = 1.0 / sqrt(u * u + q0 + 1e-300);
        }
    }
    for (int k = 0; k + 1 < nn; k++) {
        const double ax = x[k], ay = y[k], az = z[k];
        const double bx = x[k + 1], by = y[k + 1], bz = z[k + 1];
        const double r0x = bx - ax, r0y = by - ay, r0z = bz - az;
        const double r0sq = r0x * r0x + r0y * r0y + r0z * r0z;
        const double qbs = by * by + bz * bz;
        if (!(r0sq > 0.0)) {
            for (int i = 0; i < np; i++) {
                double u = px[i] - bx;
                lscr[i] = 1.0 / sqrt(u * u + qbs + 1e-300);
            }
            continue;
        }
        const double ir0s = 1.0 / r0sq, gs = g4pi[k] * ir0s, rc4s = rc4[k];
        const double cxs = ay * bz - az * by;
        const double eas = r0y * ay + r0z * az, ebs = r0y * by + r0z * bz;
        const __m512d vax = _mm512_set1_pd(ax), vbx = _mm512_set1_pd(bx);
        const __m512d vay = _mm512_set1_pd(ay), vaz = _mm512_set1_pd(az);
        const __m512d vby = _mm512_set1_pd(by), vbz = _mm512_set1_pd(bz);
        const __m512d vr0x = _mm512_set1_pd(r0x), vea = _mm512_set1_pd(eas);
        const __m512d veb = _mm512_set1_pd(ebs), vir0 = _mm512_set1_pd(ir0s);
        const __m512d vg = _mm512_set1_pd(gs), vrc4 = _mm512_set1_pd(rc4s);
        const __m512d vcx2 = _mm512_set1_pd(cxs * cxs), vqb = _mm512_set1_pd(qbs);
        for (int i = 0; i < nv; i += 8) {
            __m512d p = _mm512_loadu_pd(px + i), il1 = _mm512_loadu_pd(lscr + i);
            __m512d u1 = _mm512_sub_pd(p, vax), u2 = _mm512_sub_pd(p, vbx);
            __m512d il2 = rsqrt_nr(_mm512_add_pd(_mm512_fmadd_pd(u2, u2, vqb), tiny));
            __m512d cy = _mm512_fmsub_pd(u1, vbz, _mm512_mul_pd(vaz, u2));
            __m512d cz = _mm512_fmsub_pd(vay, u2, _mm512_mul_pd(u1, vby));
            __m512d c2 = _mm512_fmadd_pd(cz, cz, _mm512_fmadd_pd(cy, cy, vcx2));
            __m512d h2 = _mm512_mul_pd(c2, vir0);
            __m512d d1 = _mm512_fmsub_pd(vr0x, u1, vea), d2 = _mm512_fmsub_pd(vr0x, u2, veb);
            __m512d is = rsqrt_nr(_mm512_fmadd_pd(h2, h2, vrc4));
            __m512d dot = _mm512_fmsub_pd(d1, il1, _mm512_mul_pd(d2, il2));
            __m512d w = _mm512_loadu_pd(wz + i);
            w = _mm512_fmadd_pd(_mm512_mul_pd(vg, cz), _mm512_mul_pd(dot, is), w);
            _mm512_storeu_pd(wz + i, w);
            _mm512_storeu_pd(lscr + i, il2);
        }
        for (int i = nv; i < np; i++) {
            double u1 = px[i] - ax, u2 = px[i] - bx, il1 = lscr[i];
            double il2 = 1.0 / sqrt(u2 * u2 + qbs + 1e-300);
            double cy = u1 * bz - az * u2, cz = ay * u2 - u1 * by;
            double h2 = (cxs * cxs + cy * cy + cz * cz) * ir0s;
            double d1 = r0x * u1 - eas, d2 = r0x * u2 - ebs;
            wz[i] += gs * cz * (d1 * il1 - d2 * il2) / sqrt(rc4s + h2 * h2);
            lscr[i] = il2;
        }
    }
}

int vortex_chain_isa(int isa, int nn, const double *x, const double *y, const double *z, const double *g4pi,
                     const double *rc4, int np, const double *px, double *wz, double *lscr)
{
    if (isa == VORTEX_ISA_AUTO)
        isa = __builtin_cpu_supports("avx512f")                                   ? VORTEX_ISA_AVX512
              : (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) ? VORTEX_ISA_AVX2
                                                                                  : VORTEX_ISA_BASE;
    if ((isa == VORTEX_ISA_AVX512 && !__builtin_cpu_supports("avx512f")) ||
        (isa == VORTEX_ISA_AVX2 && !(__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))))
        return ENGINE_EINVAL;
    if (nn < 2 || np < 1) return 0;
    if (isa == VORTEX_ISA_AVX512) {
        chain_avx512(nn, x, y, z, g4pi, rc4, np, px, wz, lscr);
        return 0;
    }
    chain_node_dist(x[0], y[0], z[0], np, px, lscr);
    if (isa == VORTEX_ISA_AVX2)
        chain_avx2(nn, x, y, z, g4pi, rc4, np, px, wz, lscr);
    else
        chain_sse2(nn, x, y, z, g4pi, rc4, np, px, wz, lscr);
    return 0;
}
#else
int vortex_chain_isa(int isa, int nn, const double *x, const double *y, const double *z, const double *g4pi,
                     const double *rc4, int np, const double *px, double *wz, double *lscr)
{
    if (isa != VORTEX_ISA_AUTO && isa != VORTEX_ISA_BASE) return ENGINE_EINVAL;
    if (nn < 2 || np < 1) return 0;
    chain_node_dist(x[0], y[0], z[0], np, px, lscr);
    CHAIN_BODY(double, 1, sqrt);
    return 0;
}
#endif

void vortex_chain_wz_xaxis(int nn, const double *x, const double *y, const double *z, const double *g4pi,
                           const double *rc4, int np, const double *px, double *wz, double *lscr)
{
    (void)vortex_chain_isa(VORTEX_ISA_AUTO, nn, x, y, z, g4pi, rc4, np, px, wz, lscr);
}
