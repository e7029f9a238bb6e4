/* ols_rotor.h — the blade of the OLS 1/7-scale model rotor that the engine
 * tests and the bench share (2 blades, R 0.957 m, c 0.1039 m, NACA 0097 t/c
 * 0.0971, -10 deg linear twist, root cutout 0.2 R). Header-only: the engine
 * tests link the engine alone. A test adds what it needs (cd0, a tail rotor). */
#ifndef FRAME_TEST_OLS_ROTOR_H
#define FRAME_TEST_OLS_ROTOR_H

#include "engine/engine.h"

static inline engine_rotor ols_blade(void)
{
    engine_rotor r = {0};
    r.blades = 2;
    r.radius_m = 0.957;
    r.chord_m = 0.1039;
    r.thickness_ratio = 0.0971;
    r.twist_deg = -10.0;
    r.root_cutout = 0.2;
    return r;
}

#endif
