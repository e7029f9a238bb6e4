/*
 * blade.h — discretised blade geometry, non-dimensional (lengths in R of
 * the rotor the blade belongs to... or of the main rotor for a tail rotor:
 * the caller scales).
 *
 * Spanwise (uniform blade): Gauss-Legendre nodes on [root_cutout, 1], the
 * weights acting as strip widths dr (spectral convergence for the smooth
 * thickness and lower-harmonic loading integrands; tests/engine/
 * test_thickness.c). Chordwise (thickness, chordwise model): Gauss nodes for
 * the NACA 00xx thickness as weight function (blade_naca_gauss), one point
 * source per node carrying its weight's share of the section volume. The
 * blade reference axis (span line, loads, compact sources) is the quarter
 * chord; chord offsets xi are positive toward the leading edge (direction of
 * motion) and the section is pitched by its twist angle (leading edge up).
 *
 * Ownership: blade_geometry owns its arrays (blade_free).
 */
#ifndef FRAME_BLADE_H
#define FRAME_BLADE_H

typedef struct {
    int ns, nc;
    double root, tip;                       /* span limits */
    double *r, *dr, *chord, *pitch, *area;  /* [ns]: radius, width, chord, pitch (rad), section area */
    double *load_w;                         /* [ns]: triangular loading weight, sum load_w dr = 1 */
    double *cell_xi, *cell_zeta, *cell_vol; /* [ns * nc]: chord offset along e_phi, along e3, volume */
} blade_geometry;

/* NACA 00xx: full thickness over t at chord fraction x (open trailing edge). */
double blade_naca_thickness(double x);
/* Integral of blade_naca_thickness over [0, x] and its first moment. */
double blade_naca_area(double x);
double blade_naca_moment(double x);

/* Gauss rule with the NACA thickness as weight on [0, 1]: nc nodes (<= 64).
 * Every int function here returns an engine_status (engine.h): ENGINE_EINVAL
 * for nc out of range, ENGINE_ENOMEM, ENGINE_ENOCONV (the eigen solver). */
int blade_naca_gauss(int nc, double *x, double *w);

/* Uniform blade: chord c, thickness ratio tc, linear twist (rad per unit
 * r, zero pitch at r = 0.75), root cut-out rc, tip 1 (all in the blade's
 * units). Returns ENGINE_OK or ENGINE_ENOMEM (g left empty). */
int blade_build_uniform(blade_geometry *g, int ns, int nc, double rc, double c, double tc, double twist_per_r);
/* Sections given: r, dr, chord, pitch (rad), area per section; nc cells. */
int blade_build_sections(blade_geometry *g, int ns, int nc, const double *r, const double *dr, const double *chord,
                         const double *pitch, const double *area);
/* Scale all lengths by k (e.g. tail rotor in main-rotor R). */
void blade_scale(blade_geometry *g, double k);
void blade_free(blade_geometry *g);

#endif
