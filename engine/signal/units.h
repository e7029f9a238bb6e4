/* units.h — the physical constants and reference values every module uses,
 * defined once. SI units. */
#ifndef FRAME_ENGINE_SIGNAL_UNITS_H
#define FRAME_ENGINE_SIGNAL_UNITS_H

#define UNITS_PREF_PA   20e-6     /* reference pressure of sound pressure levels, Pa */
#define UNITS_G0        9.80665   /* standard gravity, m/s^2 (ISO 2533) */
#define UNITS_R_AIR     287.05287 /* specific gas constant of dry air, J/(kg K) (ISO 2533) */
#define UNITS_GAMMA_AIR 1.4       /* ratio of specific heats of air */

/* Level (dB re 20 uPa) of a mean-square pressure (Pa^2); -1000 dB below 1e-30 Pa^2. */
#define UNITS_LEVEL_DB(ms_pa2) ((ms_pa2) > 1e-30 ? 10.0 * log10((ms_pa2) / (UNITS_PREF_PA * UNITS_PREF_PA)) : -1000.0)

#endif
