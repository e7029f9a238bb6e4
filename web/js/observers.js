// observers.js — measured observers of a dataset condition, in (φ, θ, r).

/** Direction of an observer given either by (φ, θ, r) or hub-frame (x, y, z). */
export function direction(o) {
  if (o.azimuth_deg !== undefined && o.elevation_deg !== undefined) {
    return { azimuth_deg: o.azimuth_deg, elevation_deg: o.elevation_deg, radius_m: o.radius_m };
  }
  const x = o.x_m || 0, y = o.y_m || 0, z = o.z_m || 0;
  const r = Math.hypot(x, y, z);
  const az = ((Math.atan2(y, x) * 180 / Math.PI) + 360) % 360;
  const el = r > 0 ? Math.asin(-z / r) * 180 / Math.PI : 90;
  return { azimuth_deg: +az.toFixed(3), elevation_deg: +el.toFixed(3), radius_m: r };
}

export function observersOf(dataset, conditionIndex) {
  const c = dataset && dataset.conditions && dataset.conditions[conditionIndex];
  if (!c) return [];
  return (c.observers || []).map((o) => ({
    label: o.label, ...direction(o),
    measured: o.pressure_pa ? { pressure_pa: o.pressure_pa, sample_rate_hz: o.sample_rate_hz, noise_pa: o.noise_pa } : null,
  }));
}
