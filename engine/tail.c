/*
 * tail.c — tail rotor frame.
 */
#include "engine/tail.h"

#include <math.h>

static void cross(const double *a, const double *b, double *c)
{
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}

static int unit(double *a)
{
    double n = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    if (!(n > 1e-12) || !isfinite(n)) return ENGINE_EINVAL;
    for (int k = 0; k < 3; k++) a[k] /= n;
    return 0;
}

int tail_frame(const engine_tail_rotor *t, double R, double phase, fwh_frame *f)
{
    double e3[3] = {t->axis[0], t->axis[1], t->axis[2]}, e1[3], e2[3];
    if (unit(e3)) return ENGINE_EINVAL;
    const double z[3] = {0, 0, 1}, x[3] = {1, 0, 0};
    cross(fabs(e3[2]) < 0.9 ? z : x, e3, e1);
    if (unit(e1)) return ENGINE_EINVAL;
    cross(e3, e1, e2);
    double c = cos(phase), s = sin(phase);
    for (int k = 0; k < 3; k++) {
        f->e1[k] = c * e1[k] + s * e2[k];
        f->e2[k] = -s * e1[k] + c * e2[k];
        f->e3[k] = e3[k];
    }
    f->h[0] = t->x_m / R;
    f->h[1] = t->y_m / R;
    f->h[2] = t->z_m / R;
    f->rate = t->speed_ratio;
    return 0;
}
