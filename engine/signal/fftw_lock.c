/* fftw_lock.c — the engine's one FFTW planner lock (see fftw_lock.h). */
#include "engine/signal/fftw_lock.h"

#include <pthread.h>

static pthread_mutex_t fftw_planner_lock = PTHREAD_MUTEX_INITIALIZER;

void engine_fftw_lock(void) { pthread_mutex_lock(&fftw_planner_lock); }

void engine_fftw_unlock(void) { pthread_mutex_unlock(&fftw_planner_lock); }
