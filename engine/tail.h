/*
 * tail.h — the tail rotor as a second rotating source.
 *
 * Frame: thrust axis e3 = rotor.tail.axis (normalised); e1 = unit(z x e3)
 * (or unit(x x e3) when the axis is near z), e2 = e3 x e1; the blades turn
 * right-handed about e3 (as the main rotor about +z) at speed_ratio times the
 * main rotor; tail blade 1 is at angle phase (rad) from e1 when main blade 1
 * is at psi = 0. Lengths in main-rotor R, time in 1 / Omega_main.
 *
 * When speed_ratio x blades is not a whole number the tail signal is not
 * periodic over the main revolution: engine.c (tail_observer) evaluates it
 * over the tail's own revolution and places its harmonics at the nearest
 * main-rotor lines (engine/signal/metrics.h, metrics_place).
 */
#ifndef FRAME_TAIL_H
#define FRAME_TAIL_H

#include "engine/engine.h"
#include "engine/fwh.h"

/* 0, or -1 if the axis is not a usable direction. */
int tail_frame(const engine_tail_rotor *t, double main_radius_m, double phase_rad, fwh_frame *f);

#endif
