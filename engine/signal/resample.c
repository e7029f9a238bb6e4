/*
 * resample.c — band-limited resampling of one period by FFTW (resample.h).
 */
#include "engine/signal/resample.h"

#include "engine/engine.h"
#include "engine/signal/fftw_lock.h"

#include <fftw3.h>
#include <stdlib.h>
#include <string.h>

struct resample_workspace {
    int n, m, h;
    double *in, *out;
    fftw_complex *X; /* [max(n, m)/2 + 1]: the forward spectrum, then the truncated one */
    fftw_plan fwd, inv;
};

resample_workspace *resample_alloc(int n, int m, int *status, char *err, size_t errn)
{
    int st = ENGINE_OK;
    if (!status) status = &st;
    if (n < 1 || m < 1 || n > RESAMPLE_MAX_SAMPLES || m > RESAMPLE_MAX_SAMPLES) {
        *status = engine_error(err, errn, ENGINE_EINVAL, "resample: lengths must be in [1, %d], not %d -> %d",
                               RESAMPLE_MAX_SAMPLES, n, m);
        return NULL;
    }
    resample_workspace *w = calloc(1, sizeof *w);
    if (!w) {
        *status = engine_error(err, errn, ENGINE_ENOMEM, "resample: out of memory");
        return NULL;
    }
    w->n = n;
    w->m = m;
    w->h = (n < m ? n : m) / 2 - 1; /* see resample.h: the former resampler's band */
    int big = n > m ? n : m;
    w->in = fftw_alloc_real((size_t)n);
    w->out = fftw_alloc_real((size_t)m);
    w->X = fftw_alloc_complex((size_t)big / 2 + 1);
    if (!w->in || !w->out || !w->X) {
        resample_free(w);
        *status = engine_error(err, errn, ENGINE_ENOMEM, "resample: out of memory");
        return NULL;
    }
    engine_fftw_lock();
    w->fwd = fftw_plan_dft_r2c_1d(n, w->in, w->X, FFTW_ESTIMATE);
    w->inv = fftw_plan_dft_c2r_1d(m, w->X, w->out, FFTW_ESTIMATE);
    engine_fftw_unlock();
    if (!w->fwd || !w->inv) {
        resample_free(w);
        *status = engine_error(err, errn, ENGINE_ENOMEM, "resample: cannot plan the transforms of %d -> %d", n, m);
        return NULL;
    }
    *status = ENGINE_OK;
    return w;
}

void resample_free(resample_workspace *w)
{
    if (!w) return;
    engine_fftw_lock();
    if (w->fwd) fftw_destroy_plan(w->fwd);
    if (w->inv) fftw_destroy_plan(w->inv);
    engine_fftw_unlock();
    fftw_free(w->in);
    fftw_free(w->out);
    fftw_free(w->X);
    free(w);
}

int resample_in_length(const resample_workspace *w) { return w ? w->n : 0; }
int resample_out_length(const resample_workspace *w) { return w ? w->m : 0; }

int resample_run(resample_workspace *w, const double *x, double *y)
{
    if (!w || !x || !y) return ENGINE_EINVAL;
    memcpy(w->in, x, sizeof(double) * (size_t)w->n);
    fftw_execute(w->fwd); /* X_k = sum_i x_i e^{-2 pi i k i/n}, k <= n/2 */
    /* c2r of length m reads X_0 .. X_{m/2}: keep k <= h (h <= m/2 - 1, so the
     * output's Nyquist line is always 0), clear the rest; then
     * out_j = X_0 + 2 sum_{k=1..h} Re(X_k e^{2 pi i k j/m}) and y = out / n is
     * a_0 + sum a_k cos + b_k sin with a_k = 2 Re X_k / n, b_k = -2 Im X_k / n. */
    int last = w->m / 2;
    for (int k = w->h + 1; k <= last; k++) w->X[k][0] = w->X[k][1] = 0.0;
    fftw_execute(w->inv); /* destroys X: rebuilt by the next forward transform */
    double s = 1.0 / w->n;
    for (int j = 0; j < w->m; j++) y[j] = w->out[j] * s;
    return ENGINE_OK;
}
