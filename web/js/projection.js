// projection.js — the acoustic hemisphere in the Lambert conformal conic projection of the
// seed (§4.4, Fig. 4.13): front (φ = 180°) at the top, the seam at the back (φ = 0°), the
// advancing side (φ = 90°) on the right, straight down (θ = 90°) at the centre; elevation
// rings are the parallels, azimuth spokes the meridians.
//
// Observer direction → geographic coordinates: longitude = φ, latitude = θ, so the point
// straight below the rotor is the north pole (the apex of the cone) and the tip-path plane the
// equator. The projection is rotated by 180° in longitude, so that its central meridian is the
// front (φ = 180°) and its cut — where the cone is split and unrolled — the back (φ = 0° = 360°),
// then turned by 180° in the plane (angle), so the front points up; turning also mirrors east and
// west, which puts φ = 90° (the advancing side) on the right, as seen from above... as the seed
// draws it: looking down on the hemisphere from the rotor.
import { geoConicConformal } from 'd3-geo';

// Standard parallels near the pole: a cone constant n ≈ 0.9, so the unrolled cone leaves a
// narrow wedge (≈ 35°) at the seam, as in Fig. 4.13.
export const PARALLELS = [45, 80];
const EPS = 1e-7;

/** φ, θ (deg) → [lon, lat] fed to the projection. `seamRight` keeps φ = 360 on the other side
 * of the cut than φ = 0 (the padded grid column). */
export function toGeo(az, el, seamRight = false) {
  let a = ((az % 360) + 360) % 360;
  if (seamRight && a < EPS) a = 360;
  a = Math.min(Math.max(a, EPS), 360 - EPS);
  return [a, Math.max(-89.999, Math.min(89.999999, el))];
}

/** The projection fitted to width × height for elevations from elMin to 90. */
export function makeProjection(width, height, { elMin = 0, margin = 28 } = {}) {
  const p = geoConicConformal().parallels(PARALLELS).rotate([180, 0]).angle(180).precision(0.2);
  const ring = outline(elMin).map(([a, e]) => toGeo(a, e, a === 360));
  p.fitExtent([[margin, margin], [width - margin, height - margin]], { type: 'MultiPoint', coordinates: ring });
  return p;
}

/** Screen position of direction (φ, θ). */
export function project(p, az, el, seamRight = false) {
  return p(toGeo(az, el, seamRight));
}

/** Direction (φ in [0, 360), θ) at screen position, or null outside the hemisphere. */
export function invert(p, xy, elMin = 0) {
  const g = p.invert(xy);
  if (!g || !Number.isFinite(g[0]) || !Number.isFinite(g[1])) return null;
  const az = ((g[0] % 360) + 360) % 360;
  const el = g[1];
  if (el < elMin - 1e-6 || el > 90) return null;
  return { azimuth_deg: az, elevation_deg: el };
}

/** Boundary of the projected hemisphere as (φ, θ): the outer ring from φ = 0 round to 360,
 * then along the seam to the centre. */
export function outline(elMin = 0, step = 2) {
  const pts = [];
  for (let a = 0; a <= 360; a += step) pts.push([a, elMin]);
  pts.push([360, 90]);
  return pts;
}

/** SVG path through (φ, θ) points, projected. */
export function pathOf(p, pts, close = false) {
  let d = '';
  for (let i = 0; i < pts.length; i++) {
    const [a, e, right] = pts[i];
    const xy = project(p, a, e, right ?? a >= 360);
    d += (i ? 'L' : 'M') + xy[0].toFixed(2) + ',' + xy[1].toFixed(2);
  }
  return close ? d + 'Z' : d;
}
