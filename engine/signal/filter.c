/* filter.c — harmonic band filter of a periodic record (filter.h). */
#include "engine/signal/filter.h"
#include "engine/engine.h"
#include "engine/signal/fftw_lock.h"

#include <fftw3.h>
#include <stdlib.h>
#include <string.h>

struct filter_workspace {
    int n;
    double *buf;        /* [n] the record, then the filtered record times n */
    fftw_complex *spec; /* [n / 2 + 1] */
    fftw_plan fwd, inv;
};

filter_workspace *filter_alloc(int n)
{
    if (n < 2) return NULL;
    filter_workspace *f = calloc(1, sizeof *f);
    if (!f) return NULL;
    f->n = n;
    f->buf = fftw_alloc_real((size_t)n);
    f->spec = fftw_alloc_complex((size_t)n / 2 + 1);
    if (f->buf && f->spec) {
        engine_fftw_lock();
        /* ESTIMATE: planning must not touch the buffers, and one transform
         * per record does not repay a measured plan */
        f->fwd = fftw_plan_dft_r2c_1d(n, f->buf, f->spec, FFTW_ESTIMATE);
        f->inv = fftw_plan_dft_c2r_1d(n, f->spec, f->buf, FFTW_ESTIMATE);
        engine_fftw_unlock();
    }
    if (!f->fwd || !f->inv) {
        filter_free(f);
        return NULL;
    }
    return f;
}

void filter_free(filter_workspace *f)
{
    if (!f) return;
    if (f->fwd || f->inv) {
        engine_fftw_lock();
        if (f->fwd) fftw_destroy_plan(f->fwd);
        if (f->inv) fftw_destroy_plan(f->inv);
        engine_fftw_unlock();
    }
    fftw_free(f->buf);
    fftw_free(f->spec);
    free(f);
}

int filter_samples(const filter_workspace *f) { return f ? f->n : 0; }

int filter_harmonics(filter_workspace *f, const double *in, double *out, int lo, int hi)
{
    if (!f || !in || !out) return ENGINE_EINVAL;
    int n = f->n, h = n / 2;
    lo = lo < 0 ? 0 : lo;
    hi = hi > h ? h : hi;
    if (hi < lo) {
        memset(out, 0, sizeof(double) * (size_t)n);
        return ENGINE_OK;
    }
    memcpy(f->buf, in, sizeof(double) * (size_t)n);
    fftw_execute(f->fwd);
    for (int k = 0; k <= h; k++)
        if (k < lo || k > hi) f->spec[k][0] = f->spec[k][1] = 0;
    fftw_execute(f->inv); /* unnormalised: n times the kept part */
    for (int i = 0; i < n; i++) out[i] = f->buf[i] / n;
    return ENGINE_OK;
}

int filter_lowpass(filter_workspace *f, const double *in, double *out, int hi)
{
    return filter_harmonics(f, in, out, 1, hi);
}
