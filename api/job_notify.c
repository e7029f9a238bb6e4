/* job_notify.c — api/job_notify.h over db_listen. */
#include "api/job_notify.h"

struct api_job_listener {
    db_listener *l;
};

api_job_listener *api_job_listen(api_ctx *ctx, int queued)
{
    char err[256];
    db_listener *d = ctx && ctx->store
                         ? db_listen(ctx->store, queued ? DB_LISTEN_QUEUED : DB_LISTEN_CHANGES, err, sizeof err)
                         : NULL;
    if (!d) return NULL;
    api_job_listener *l = malloc(sizeof *l);
    if (!l) {
        db_listen_close(d);
        return NULL;
    }
    l->l = d;
    return l;
}

int api_job_listen_wait(api_job_listener *l, int timeout_ms, int64_t *ids, int max)
{
    return l ? db_listen_wait(l->l, timeout_ms, ids, max) : DB_EINVAL;
}

void api_job_listen_close(api_job_listener *l)
{
    if (!l) return;
    db_listen_close(l->l);
    free(l);
}
