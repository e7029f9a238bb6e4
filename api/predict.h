/* predict.h — what POST /predict (api/predict.c) tells about its fits, for
 * the tests and the bench: the estimator is fitted once per model version,
 * estimator and extrapolation mode, and kept in memory and in the store.
 * Counters are process-wide and only increase. */
#ifndef FRAME_API_PREDICT_H
#define FRAME_API_PREDICT_H

#include "api/api.h"

/* Requests that reached the estimation (after every validation). */
long api_predict_estimations(void);
/* Fits computed (estimator with its leave-one-out report and the dB report). */
long api_predict_fits(void);
/* Fits rebuilt from the store (no refits, no engine evaluations). */
long api_predict_store_loads(void);
/* Drops the in-memory fits (the store's stay): the next request of each
 * model reads its fit from the store. */
void api_predict_cache_clear(void);
/* Drops model_id's fits from memory (every store) and from ctx's store:
 * its next request fits again (the allocation-failure test measures that
 * path). 0 or a DB_E* code. */
int api_predict_forget(api_ctx *ctx, long long model_id);

#endif
