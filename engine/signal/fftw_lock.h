/*
 * fftw_lock.h — the engine's one FFTW planner lock.
 *
 * FFTW's planner (plan creation and destruction) is not thread-safe: every
 * engine module that plans (metrics.c, fit.c, ...) holds this one
 * process-wide lock around fftw_plan_* and fftw_destroy_plan, so planning in
 * two modules at once cannot race. Executing existing plans on distinct
 * arrays needs no lock. Hot loops never plan: workspaces make their plans
 * once at allocation.
 */
#ifndef FRAME_FFTW_LOCK_H
#define FRAME_FFTW_LOCK_H

void engine_fftw_lock(void);
void engine_fftw_unlock(void);

#endif
