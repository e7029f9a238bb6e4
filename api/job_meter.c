/* job_meter.c — see job_meter.h. */
#include "api/job_meter.h"

#include <string.h>

void api_job_meter_init(api_job_meter *m, int nsets, int nphases, const char *const *names, const double *budgets)
{
    memset(m, 0, sizeof *m);
    m->nsets = nsets > 0 ? nsets : 1;
    m->nphases = nphases < 1 ? 1 : nphases > API_METER_MAX_PHASES ? API_METER_MAX_PHASES : nphases;
    for (int k = 0; k < m->nphases; k++) {
        m->name[k] = names[k];
        m->budget[k] = budgets[k] > 0 ? budgets[k] : 0;
    }
}

void api_job_meter_budget(api_job_meter *m, int k, double budget)
{
    if (k >= 0 && k < m->nphases) m->budget[k] = budget > 0 ? budget : 0;
}

void api_job_meter_at(api_job_meter *m, int set, int k, double frac)
{
    m->set = set < 0 ? 0 : set >= m->nsets ? m->nsets - 1 : set;
    m->phase = k < 0 ? 0 : k >= m->nphases ? m->nphases - 1 : k;
    m->frac = frac < 0 ? 0 : frac > 1 ? 1 : frac;
}

static double per_set(const api_job_meter *m)
{
    double s = 0;
    for (int k = 0; k < m->nphases; k++) s += m->budget[k];
    return s;
}

/* Budget spent up to the current position. */
static double spent(const api_job_meter *m)
{
    double s = m->set * per_set(m);
    for (int k = 0; k < m->phase; k++) s += m->budget[k];
    return s + m->frac * m->budget[m->phase];
}

void api_job_meter_claim(api_job_meter *m, double now_s)
{
    m->claim_start = spent(m);
    m->t0 = now_s;
}

double api_job_meter_progress(const api_job_meter *m)
{
    double total = m->nsets * per_set(m);
    if (!(total > 0)) return 0;
    double p = spent(m) / total;
    return p < 0 ? 0 : p > 0.999 ? 0.999 : p; /* 1 is the store's, once the job has succeeded */
}

double api_job_meter_eta(const api_job_meter *m, double now_s)
{
    double done = spent(m) - m->claim_start, dt = now_s - m->t0;
    if (!(done > 0) || !(dt > 0)) return -1;
    double left = m->nsets * per_set(m) - spent(m);
    return left > 0 ? left * dt / done : 0;
}

const char *api_job_meter_phase(const api_job_meter *m) { return m->name[m->phase]; }
