// fixtures.mjs — deterministic stand-ins the browser test serves (through Playwright's
// request interception) for endpoints this build cannot answer yet, so the UI's drawing is
// checked whatever the state of the engine. Each is shaped as api/openapi.json says.

const RAD = Math.PI / 180;
export const PEAK = { azimuth_deg: 120, elevation_deg: 40 };

/** Angle between two directions (φ, θ), degrees. */
function angle(a1, e1, a2, e2) {
  const c = Math.sin(e1 * RAD) * Math.sin(e2 * RAD) + Math.cos(e1 * RAD) * Math.cos(e2 * RAD) * Math.cos((a1 - a2) * RAD);
  return Math.acos(Math.max(-1, Math.min(1, c))) / RAD;
}

/** A hemisphere with one lobe at PEAK: 71.3 dB far from it up to 98.7 dB near it. */
export function hemisphere(req = {}) {
  const da = 10, de = 10;
  const az = [], el = [];
  for (let a = 0; a < 360; a += da) az.push(a);
  for (let e = 0; e <= 90; e += de) el.push(e);
  const levels = el.map((e) => az.map((a) => {
    const d = angle(a, e, PEAK.azimuth_deg, PEAK.elevation_deg + 3);
    return +(71.3 + 27.4 * Math.exp(-(d * d) / (2 * 28 * 28)) + 0.8 * Math.cos(2 * a * RAD)).toFixed(3);
  }));
  return { azimuth_deg: az, elevation_deg: el, levels_db: levels, metric: req.metric || 'bvispl', radius_m: req.radius_m || 3.25,
    condition: req.condition };
}

const N = 256;
function wave(az, el, scale = 1, shift = 0) {
  const out = [];
  for (let k = 0; k < N; k++) {
    const t = k / N;
    out.push(scale * (3 * Math.sin(2 * Math.PI * 2 * t + shift) + 1.2 * Math.cos(2 * Math.PI * 4 * t) +
      6 * Math.exp(-(((t * 2) % 1 - 0.3) ** 2) / 0.0006) * Math.cos(az * RAD / 2)) + 0.01 * el);
  }
  return out;
}

// observers at known places: the projection puts front at the top, advancing on the right,
// retreating on the left and straight down at the centre
export const OBSERVERS = [
  { label: 'front', azimuth_deg: 180, elevation_deg: 0 },
  { label: 'advancing', azimuth_deg: 90, elevation_deg: 0 },
  { label: 'retreating', azimuth_deg: 270, elevation_deg: 0 },
  { label: 'down', azimuth_deg: 0, elevation_deg: 90 },
  { label: 'peak', ...PEAK },
  { label: 'mic4', azimuth_deg: 150, elevation_deg: 45 },
  { label: 'xyz', x_m: -1.625, y_m: 1.625, z_m: -2.2981 },
];

export const ROTOR = { name: 'OLS 1/7 scale', blades: 2, radius_m: 0.957, chord_m: 0.1039, thickness_ratio: 0.0971,
  twist_deg: -10, root_cutout: 0.2, flat_plate_area_m2: 0, cd0: 0.008 };

export function datasetInput() {
  const mk = (o, k) => {
    const pos = o.x_m !== undefined ? { x_m: o.x_m, y_m: o.y_m, z_m: o.z_m } : { azimuth_deg: o.azimuth_deg, elevation_deg: o.elevation_deg, radius_m: 3.25 };
    // one revolution exactly: T = 2π R / (M_H a0)
    return { label: o.label, ...pos, sample_rate_hz: +(N * 0.62 * 340.3 / (2 * Math.PI * ROTOR.radius_m)).toFixed(6), pressure_pa: wave(o.azimuth_deg ?? 135, o.elevation_deg ?? 45, 1, k * 0.1).map((v) => +v.toFixed(4)), noise_pa: 0.2 };
  };
  return {
    name: 'UI test: synthetic OLS', source: 'simulation', rotor: ROTOR,
    conditions: [
      { label: 'baseline', condition: { mu: 0.164, mach_hover: 0.62, ct: 0.0054, lambda: 0.0135 }, phase_reference: 'once_per_rev',
        observers: OBSERVERS.map(mk) },
      { label: 'steeper', condition: { mu: 0.15, mach_hover: 0.62, ct: 0.0054, lambda: 0.005 }, phase_reference: 'once_per_rev',
        observers: OBSERVERS.slice(0, 3).map(mk) },
    ],
  };
}

export function dataset(id = 'fx1') {
  return { id, ...datasetInput(), created_at: '2026-01-01T00:00:00Z' };
}
export function datasetList(id = 'fx1') {
  return { datasets: [{ id, name: 'UI test: synthetic OLS', source: 'simulation', rotor_name: ROTOR.name, conditions: 2, observers: 10,
    created_at: '2026-01-01T00:00:00Z' }], limit: 50, offset: 0 };
}

export function timehistory(req) {
  const n = req.samples || 1024;
  const period = 1 / 4.0;
  return {
    sample_rate_hz: n / period, samples: n, period_s: period, condition: req.condition,
    observers: req.observers.map((o) => {
      const az = o.azimuth_deg ?? 135, el = o.elevation_deg ?? 45;
      const th = [], ld = [], bvi = [], p = [];
      for (let k = 0; k < n; k++) {
        const t = k / n;
        th.push(-1.5 * Math.exp(-((((t * 2) % 1) - 0.5) ** 2) / 0.002));
        ld.push(2.8 * Math.sin(2 * Math.PI * 2 * t));
        bvi.push(5 * Math.exp(-((((t * 2) % 1) - 0.3) ** 2) / 0.0006) * Math.cos(az * RAD / 2));
        p.push(th[k] + ld[k] + bvi[k]);
      }
      return { label: o.label, azimuth_deg: az, elevation_deg: el, radius_m: o.radius_m || 3.25,
        time_s: p.map((_, k) => k * period / n), pressure_pa: p, components: { thickness: th, loading: ld, bvi },
        metrics: { oaspl_db: 104.1, bvispl_db: 99.2, lfspl_db: 100.3, peak_to_peak_pa: 9.1, dba: 95.5 } };
    }),
  };
}

/** A measured hemisphere on FRAME's grid (GET /hemispheres/{id}?grid=frame shape) with a
 * hole: no value at elevations 30–60° and azimuths 60–120° (a region the microphones missed). */
export function measuredFrame(id, q) {
  const da = +(q.get('azimuth_step_deg') || 15), de = +(q.get('elevation_step_deg') || 15);
  const az = [], el = [];
  for (let a = 0; a < 360 - 1e-9; a += da) az.push(a);
  for (let e = 0; e <= 90 + 1e-9; e += de) el.push(e);
  const hole = (a, e) => e >= 30 && e <= 60 && a >= 60 && a <= 120;
  const levels = el.map((e) => az.map((a) => (hole(a, e) ? null : +(78 + 10 * Math.sin(e * RAD) + 3 * Math.cos(a * RAD)).toFixed(3))));
  return { id, azimuth_deg: az, elevation_deg: el, levels_db: levels, metric: 'oaspl', radius_m: +(q.get('radius_m') || 60),
    note: 'fixture', missing: levels.flat().filter((v) => v === null).length };
}
export function measuredList(id) {
  return { hemispheres: [{ id, name: 'UI test: sphere with a hole', format: 'aam-netcdf', radius_m: 60, bands: 31, missing_cells: 9,
    condition: { mu: 0.164, mach_hover: 0.62, ct: 0.0054, lambda: 0.0135 }, created_at: '2026-01-01T00:00:00Z' }], limit: 200, offset: 0 };
}
