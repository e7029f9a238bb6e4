/* dissimilar_effect.h — a test-only physical effect written through the
 * effect interface (engine/effects.h) and registered with effects_register:
 * blade 1 carries a fraction `dissimilar_blade.thrust_offset` more mean
 * thrust than the others (a blade out of track or with a pitch-link
 * offset). Its signature: every rotor harmonic, including those that are
 * not multiples of the blade count. */
#ifndef FRAME_TEST_DISSIMILAR_EFFECT_H
#define FRAME_TEST_DISSIMILAR_EFFECT_H

#include "engine/effects.h"

extern const effects_effect dissimilar_blade_effect;

#endif
