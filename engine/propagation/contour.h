/*
 * contour.h — the region where a gridded field is at or above a level, as closed rings
 * (issue 17: footprint contours as GeoJSON polygons).
 *
 * The field v[i][j] (row i at y0 + i step, column j at x0 + j step) is taken as bilinear along
 * each cell edge (marching squares: the level crosses an edge at the linear interpolation of its
 * two end values). Saddle cells (corners alternately above and below) are resolved by the mean
 * of the four corners: at or above the level, the two corners above are joined through the
 * centre. The grid is bordered by values below every level, so every contour closes: where the
 * region reaches the grid's edge the ring runs along the edge (the region is the part inside
 * the rectangle of the grid points; nothing is extrapolated beyond it). Non-finite values are
 * below every level.
 *
 * Rings are oriented with the region on their left: outer rings counter-clockwise (positive
 * shoelace area), holes clockwise (negative), as GeoJSON (RFC 7946) wants them; each hole is
 * assigned to the smallest outer ring containing it. The region's area is the sum of the rings'
 * signed areas (the shoelace formula over the joined rings: the same polygon pieces as a
 * cell-by-cell sum).
 */
#ifndef FRAME_CONTOUR_H
#define FRAME_CONTOUR_H

#include <stddef.h>

typedef struct {
    int nrings;
    int *start;   /* nrings + 1 offsets into the points; ring r is points start[r] .. start[r+1]-1 (not repeated) */
    double *xy;   /* x, y of each point */
    double *area; /* signed shoelace area of each ring (m^2 when x, y are metres) */
    int *outer;   /* per ring: itself for an outer ring, for a hole the outer ring holding it (-1: none) */
    double total; /* the area where the field is at or above the level: the sum of area[] */
} contour_rings;

/* The rings of v >= lev. v[((size_t)i * nx + j) * stride] is the value at row i, column j
 * (nx, ny >= 2; step > 0). out is filled (free it with contour_rings_free, also after a
 * failure). ENGINE_EINVAL for bad sizes, ENGINE_ENOMEM. */
int contour_rings_level(const double *v, size_t stride, int nx, int ny, double x0, double y0, double step, double lev,
                        contour_rings *out, char *err, size_t errn);
void contour_rings_free(contour_rings *r);

#endif
