/* study_generalisation.c — issue 16, "Generalisation is what the physics is
 * for" (tests/support/generalise.h says what is compared): a truth engine of
 * other resolution and physics options than the model's, levels with 0.3 dB
 * noise at a descent sweep, identified per condition; one step beyond the
 * sweep, /predict with extrapolation auto against the conventional energy
 * extrapolation, at the hot spot and over the region within 10 dB of it.
 * Two sweeps: steeper descent (lambda falling) and shallower (rising).
 * FRAME_GEN_PARTICLES / FRAME_GEN_ITERATIONS size the swarm (default 16 x 20).
 * FRAME_GEN_TRUTH=same|gust|resolution: the controls (generalise.h). Variants study_generalisation_keep_low /
 * _no_inplane (Makefile) run the whole study on an engine without issue 16 items 1 / 2.
 * Build: make build/tests/bench/study_generalisation; run from the tree's root. */
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "server/pool.h"
#include "tests/support/generalise.h"
#include "tests/support/store.h"

int main(void)
{
    api_ctx ctx;
    char dir[64];
    if (ts_store_open(&ctx, dir, 0)) return 2;
    long cores = sysconf(_SC_NPROCESSORS_ONLN);
    char err[128];
    pool *compute = pool_create(cores > 1 ? (int)cores - 1 : 0, err, sizeof err);
    ctx.parallel = pool_parallel;
    ctx.pool = compute;
    ctx.pool_slots = cores > 0 ? (int)cores : 1;
    ctx.compute_threads = (int)(cores > 0 ? cores : 1);
    const char *ep = getenv("FRAME_GEN_PARTICLES"), *ei = getenv("FRAME_GEN_ITERATIONS");
    gen_setup S = {.lam = {0.0175, 0.0135, 0.0095},
                   .lam_target = 0.0055,
                   .particles = ep ? atoi(ep) : 16,
                   .iterations = ei ? atoi(ei) : 20,
                   .search = "[\"gamma0\",\"gamma1s\",\"rr\",\"A\",\"D\"]"};
    gen_result R;
    int rc = 0;
    printf("== generalisation, steeper descent: identified at lambda 0.0175, 0.0135, 0.0095, estimated at 0.0055\n");
    rc |= gen_run(&ctx, &S, &R);
    gen_setup S2 = S;
    S2.lam[0] = 0.0055, S2.lam[1] = 0.0095, S2.lam[2] = 0.0135, S2.lam_target = 0.0175;
    printf("== generalisation, shallower descent: identified at lambda 0.0055, 0.0095, 0.0135, estimated at 0.0175\n");
    rc |= gen_run(&ctx, &S2, &R);
    pool_free(compute);
    ts_store_close(&ctx, dir);
    return rc ? 1 : 0;
}
