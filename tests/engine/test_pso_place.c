/* test_pso_place.c — pso_place (engine/ident/pso.h): before the first
 * generation a particle starts where it is placed (the identification puts
 * one at the registry defaults); outside the bounds, out of range or after a
 * generation it is refused and the swarm is unchanged. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdlib.h>
#include <string.h>

#include "engine/engine.h"
#include "engine/ident/pso.h"

static void place(void **state)
{
    (void)state;
    const double lo[2] = {-1, 0}, hi[2] = {1, 10};
    char err[128];
    pso_workspace *ws = pso_alloc(2, 8, lo, hi, 3, NULL, err, sizeof err);
    assert_non_null(ws);
    const double x[2] = {0.25, 7.5}, out[2] = {0.25, 11};
    double before[16];
    memcpy(before, pso_positions(ws), sizeof before);
    assert_int_equal(pso_place(ws, 3, out), ENGINE_EINVAL);
    assert_int_equal(pso_place(ws, 8, x), ENGINE_EINVAL);
    assert_memory_equal(before, pso_positions(ws), sizeof before);
    assert_int_equal(pso_place(ws, 3, x), ENGINE_OK);
    assert_true(pso_positions(ws)[6] == 0.25 && pso_positions(ws)[7] == 7.5);
    assert_memory_equal(before, pso_positions(ws), 6 * sizeof(double)); /* the others keep their start */
    /* the placed particle's error is its own: the global best after one generation */
    double e[8];
    for (int i = 0; i < 8; i++) e[i] = i == 3 ? 0.0 : 1.0;
    assert_int_equal(pso_tell(ws, e), 1); /* the generation count */
    double be;
    const double *b = pso_best(ws, &be);
    assert_true(be == 0.0 && b[0] == 0.25 && b[1] == 7.5);
    assert_int_equal(pso_place(ws, 0, x), ENGINE_EINVAL);
    pso_free(ws);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(place)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
