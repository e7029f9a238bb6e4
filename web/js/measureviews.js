// measureviews.js — the measurement kinds beyond time histories side by side (issue 14), from
// GET /models/{id}/compare: level maps (measured, modelled, difference) drawn as an x/y map when
// the observers lie on a plane (else on azimuth/elevation, the sphere's view), each with its colour
// scale and a legend naming the metric and the unit; blade 1's C_n M² against azimuth (measured and
// model) with the difference below; measured tip-vortex centres against the model's nearest vortex
// (x–z side view, a line joining each pair).
import { h, s, selectField, fmt } from './dom.js';
import { lineChart, PALETTE } from './charts.js';

const METRICS = [['bvispl_db', 'BVISPL'], ['oaspl_db', 'OASPL'], ['lfspl_db', 'LFSPL'], ['dba', 'dBA']];

// viridis (sequential, colour-blind safe, legible in grey) and a blue–white–red diverging scale
const VIRIDIS = ['#440154', '#482878', '#3e4989', '#31688e', '#26828e', '#1f9e89', '#35b779', '#6ece58', '#b5de2b', '#fde725'];
const DIVERGING = ['#2166ac', '#4393c3', '#92c5de', '#d1e5f0', '#f7f7f7', '#fddbc7', '#f4a582', '#d6604d', '#b2182b'];

function colour(scale, t) {
  const x = Math.max(0, Math.min(1, Number.isFinite(t) ? t : 0)) * (scale.length - 1);
  const i = Math.min(scale.length - 2, Math.floor(x)), f = x - i;
  const a = scale[i], b = scale[i + 1];
  const mix = (k) => Math.round(parseInt(a.slice(k, k + 2), 16) * (1 - f) + parseInt(b.slice(k, k + 2), 16) * f);
  return `rgb(${mix(1)},${mix(3)},${mix(5)})`;
}

/** One map panel: points at (u, v) coloured by value in [lo, hi], with a legend bar. */
function mapPanel({ id, title, pts, lo, hi, scale, legend, uLabel, vLabel, equal = true }) {
  const W = 340, H = 270, pad = 40, lw = 14;
  const us = pts.map((p) => p.u), vs = pts.map((p) => p.v);
  const u0 = Math.min(...us), u1 = Math.max(...us), v0 = Math.min(...vs), v1 = Math.max(...vs);
  // a plane keeps its aspect (metres both ways); azimuth against elevation fills the panel
  const sx0 = (W - 2 * pad - 40) / ((u1 - u0) || 1), sy0 = (H - 2 * pad) / ((v1 - v0) || 1);
  const sx = equal ? Math.min(sx0, sy0) : sx0, sy = equal ? Math.min(sx0, sy0) : sy0, k = sx;
  const X = (u) => pad + 8 + (u - u0) * sx, Y = (v) => H - pad - (v - v0) * sy;
  const svg = s('svg', { viewBox: `0 0 ${W} ${H}`, width: W, height: H, role: 'img', class: 'lv-map', id,
    'aria-label': `${title}: ${pts.length} observers, ${legend}` });
  svg.appendChild(s('text', { x: W / 2 - 20, y: 14, 'text-anchor': 'middle', 'font-size': 12, 'font-weight': 'bold', text: title }));
  const dots = s('g', { class: 'lv-points' });
  for (const p of pts) {
    dots.appendChild(s('circle', { cx: X(p.u).toFixed(1), cy: Y(p.v).toFixed(1), r: 4.2, fill: Number.isFinite(p.val) ? colour(scale, (p.val - lo) / ((hi - lo) || 1)) : '#bbb',
      stroke: p.mark ? '#000' : 'none', 'stroke-width': p.mark ? 2 : 0, class: 'lv-pt' },
    s('title', { text: `${p.label}: ${fmt(p.val, 3)} dB` })));
  }
  svg.appendChild(dots);
  // the extent of each axis at its ends
  const yb = Y(v0) + 12, xl = X(u0) - 3;
  svg.append(s('text', { x: X(u0), y: yb, 'font-size': 9, 'text-anchor': 'middle', text: fmt(u0, 3) }), s('text', { x: X(u1), y: yb, 'font-size': 9, 'text-anchor': 'middle', text: fmt(u1, 3) }),
    s('text', { x: xl, y: Y(v0) + 3, 'font-size': 9, 'text-anchor': 'end', text: fmt(v0, 3) }), s('text', { x: xl, y: Y(v1) + 3, 'font-size': 9, 'text-anchor': 'end', text: fmt(v1, 3) }));
  // axes labels (the hub frame: +x aft, +y advancing side)
  svg.appendChild(s('text', { x: pad + 8 + (u1 - u0) * k / 2, y: H - 8, 'text-anchor': 'middle', 'font-size': 11, text: uLabel }));
  svg.appendChild(s('text', { x: 10, y: H / 2, 'font-size': 11, transform: `rotate(-90 10 ${H / 2})`, 'text-anchor': 'middle', text: vLabel }));
  // legend: a vertical colour bar with its ends and the metric and unit
  const lx = W - 62, ly = pad, lh = H - 2 * pad, g = s('g', { class: 'lv-legend' });
  for (let i = 0; i < 20; i++) g.appendChild(s('rect', { x: lx, y: (ly + lh - (i + 1) * lh / 20).toFixed(1), width: lw, height: (lh / 20 + 0.5).toFixed(1), fill: colour(scale, (i + 0.5) / 20) }));
  g.appendChild(s('text', { x: lx + lw + 2, y: ly + 4, 'font-size': 10, text: fmt(hi, 3) }));
  g.appendChild(s('text', { x: lx + lw + 2, y: ly + lh, 'font-size': 10, text: fmt(lo, 3) }));
  g.appendChild(s('text', { x: W - 2, y: ly - 10, 'text-anchor': 'end', 'font-size': 10, text: legend, class: 'lv-legend-title' }));
  svg.appendChild(g);
  return svg;
}

function levelMaps(lv, label) {
  const obs = lv.observers || [];
  const have = METRICS.filter(([k]) => obs.some((o) => Number.isFinite(o.measured?.[k])));
  if (!have.length) return null;
  const onPlane = !!lv.plane?.on_plane;
  const sel = selectField('Metric', have, { id: 'mx-metric' });
  const box = h('div.lv-maps#mx-maps');
  const draw = () => {
    const key = sel.select.value, name = (METRICS.find((m) => m[0] === key) || [key, key])[1];
    const uv = (o) => (onPlane ? { u: o.x_m, v: o.y_m } : { u: Math.atan2(o.y_m, -o.x_m) * 180 / Math.PI, v: Math.atan2(-o.z_m, Math.hypot(o.x_m, o.y_m)) * 180 / Math.PI });
    const base = obs.map((o) => ({ ...uv(o), label: o.label, meas: o.measured?.[key], mod: o.model?.[key], diff: o.difference?.[key] }));
    const vals = base.flatMap((p) => [p.meas, p.mod]).filter(Number.isFinite);
    const lo = Math.min(...vals), hi = Math.max(...vals);
    const dm = Math.max(0.5, ...base.map((p) => Math.abs(p.diff)).filter(Number.isFinite));
    const hot = new Set((lv.bvispl?.hot_spots || []).map((x) => x.measured_observer));
    const labels = onPlane ? ['x (m, + aft)', 'y (m, + advancing)'] : ['azimuth (deg)', 'elevation below the disc (deg)'];
    box.replaceChildren(
      mapPanel({ id: 'mx-map-measured', title: `measured ${name}`, pts: base.map((p) => ({ ...p, val: p.meas, mark: key === 'bvispl_db' && hot.has(p.label) })), lo, hi, scale: VIRIDIS, legend: `${name} (dB)`, uLabel: labels[0], vLabel: labels[1], equal: onPlane }),
      mapPanel({ id: 'mx-map-model', title: `model ${name}`, pts: base.map((p) => ({ ...p, val: p.mod })), lo, hi, scale: VIRIDIS, legend: `${name} (dB)`, uLabel: labels[0], vLabel: labels[1], equal: onPlane }),
      mapPanel({ id: 'mx-map-difference', title: 'model − measured', pts: base.map((p) => ({ ...p, val: p.diff })), lo: -dm, hi: dm, scale: DIVERGING, legend: `Δ${name} (dB)`, uLabel: labels[0], vLabel: labels[1], equal: onPlane }));
  };
  sel.select.addEventListener('change', draw);
  const b = lv.bvispl;
  const summary = b ? h('p.note#mx-levels-summary', `BVISPL over ${b.observers} observers: rms ${fmt(b.rms_db, 3)} dB, mean ${fmt(b.mean_db, 3)} dB (model − measured), correlation ${fmt(b.correlation, 3)}. ` +
    (b.hot_spots || []).map((x) => `${x.side} hot spot: measured ${fmt(x.measured_db, 4)} dB at ${x.measured_observer}, model ${fmt(x.model_db, 4)} dB at ${x.model_observer} (${fmt(x.distance_m, 2)} m away)`).join('; ')) : null;
  const where = onPlane ? `observers on a plane ${fmt(lv.plane.distance_below_hub_m, 4)} m below the hub` : 'observers off any plane: drawn on azimuth and elevation';
  const wrap = h('div.mx-levels', h('h4', `${label}: levels (${where})`), h('div.controls', sel.el), summary, box);
  draw();
  return wrap;
}

function loadCharts(sl, label) {
  const a = h('div.chart#mx-loads'), d = h('div.chart#mx-loads-diff');
  const wrap = h('div.mx-loads', h('h4', `${label}: blade 1 section loads at r/R = ${fmt(sl.r_over_R, 3)}`),
    h('p.note', `C_n M² difference rms ${fmt(sl.rms_cn_m2, 3)}`), a, d);
  const draw = () => {
    lineChart(a, { title: `C_n M² at ${fmt(sl.r_over_R, 3)} R: measured and model`, x: sl.azimuth_deg, xLabel: 'blade azimuth ψ (deg)', yLabel: 'C_n M²', height: 240,
      series: [{ label: 'measured', values: sl.measured_cn_m2 }, { label: 'model', values: sl.model_cn_m2 }] });
    lineChart(d, { title: 'difference (model − measured)', x: sl.azimuth_deg, xLabel: 'blade azimuth ψ (deg)', yLabel: 'Δ C_n M²', height: 180,
      series: [{ label: 'model − measured', values: sl.difference_cn_m2, color: PALETTE[2] }] });
  };
  requestAnimationFrame(draw);
  return wrap;
}

function vortexChart(vx, label) {
  const cs = vx.centres || [];
  if (!cs.length) return null;
  const W = 640, H = 280, pad = 40;
  const xs = cs.flatMap((c) => [c.measured_m[0], c.model_m[0]]), zs = cs.flatMap((c) => [c.measured_m[2], c.model_m[2]]);
  const x0 = Math.min(...xs), x1 = Math.max(...xs), z0 = Math.min(...zs), z1 = Math.max(...zs);
  const X = (x) => pad + (x - x0) / ((x1 - x0) || 1) * (W - 2 * pad - 120), Z = (z) => H - pad - (z - z0) / ((z1 - z0) || 1) * (H - 2 * pad);
  const svg = s('svg', { viewBox: `0 0 ${W} ${H}`, width: W, height: H, role: 'img', id: 'mx-vortices', 'aria-label': `tip-vortex centres: ${cs.length} measured and the model's nearest` });
  svg.appendChild(s('text', { x: (W - 120) / 2, y: 14, 'text-anchor': 'middle', 'font-size': 12, 'font-weight': 'bold', text: 'tip-vortex centres, side view (x–z)' }));
  for (const c of cs) svg.appendChild(s('line', { x1: X(c.measured_m[0]), y1: Z(c.measured_m[2]), x2: X(c.model_m[0]), y2: Z(c.model_m[2]), stroke: '#999', 'stroke-width': 1 }));
  const gm = s('g', { class: 'vx-measured' }), gd = s('g', { class: 'vx-model' });
  for (const c of cs) {
    gm.appendChild(s('circle', { cx: X(c.measured_m[0]), cy: Z(c.measured_m[2]), r: 4, fill: PALETTE[1], class: 'vx-pt-measured' },
      s('title', { text: `${c.label || ''} ψ_ref ${fmt(c.psi_ref_deg, 3)}°: measured` })));
    const px = X(c.model_m[0]), pz = Z(c.model_m[2]);
    gd.appendChild(s('rect', { x: px - 3.5, y: pz - 3.5, width: 7, height: 7, fill: 'none', stroke: PALETTE[2], 'stroke-width': 2, class: 'vx-pt-model' },
      s('title', { text: `${c.label || ''}: model (blade ${c.blade}, age ${fmt(c.age_deg, 3)}°), ${fmt(c.distance_R, 3)} R away` })));
  }
  svg.append(gm, gd);
  const lg = s('g', { class: 'vx-legend' });
  lg.append(s('circle', { cx: W - 110, cy: 40, r: 4, fill: PALETTE[1] }), s('text', { x: W - 100, y: 44, 'font-size': 11, text: 'measured' }),
    s('rect', { x: W - 113.5, y: 56.5, width: 7, height: 7, fill: 'none', stroke: PALETTE[2], 'stroke-width': 2 }), s('text', { x: W - 100, y: 64, 'font-size': 11, text: 'model (nearest)' }));
  svg.appendChild(lg);
  svg.append(s('text', { x: X(x0), y: H - pad + 20, 'font-size': 9, 'text-anchor': 'middle', text: fmt(x0, 3) }), s('text', { x: X(x1), y: H - pad + 20, 'font-size': 9, 'text-anchor': 'middle', text: fmt(x1, 3) }),
    s('text', { x: pad - 4, y: Z(z0) + 3, 'font-size': 9, 'text-anchor': 'end', text: fmt(z0, 3) }), s('text', { x: pad - 4, y: Z(z1) + 3, 'font-size': 9, 'text-anchor': 'end', text: fmt(z1, 3) }));
  svg.appendChild(s('text', { x: (W - 120) / 2, y: H - 8, 'text-anchor': 'middle', 'font-size': 11, text: 'x (m, + aft)' }));
  svg.appendChild(s('text', { x: 12, y: H / 2, 'font-size': 11, transform: `rotate(-90 12 ${H / 2})`, 'text-anchor': 'middle', text: 'z (m, + up)' }));
  return h('div.mx-vortices', h('h4', `${label}: tip-vortex centres against the wake`),
    h('p.note', `rms distance ${fmt(vx.rms_distance_R, 3)} R over ${cs.length} centres`), svg);
}

/** The measurement block of a compare answer (its `conditions` with levels / section_loads / vortices). */
export function measurementViews(conds) {
  const parts = [];
  for (const c of conds || []) {
    const label = c.label || 'condition';
    if (c.levels) parts.push(levelMaps(c.levels, label));
    if (c.section_loads) parts.push(loadCharts(c.section_loads, label));
    if (c.vortices) parts.push(vortexChart(c.vortices, label));
  }
  const got = parts.filter(Boolean);
  return got.length ? h('div#dx-measurements', h('h3', 'Levels, section loads and vortex positions'), ...got) : null;
}

/** Whether a compare answer carries such kinds. */
export function measurementConditions(c) {
  if (Array.isArray(c.measurements)) return c.measurements;
  return (c.conditions || []).filter((k) => k.levels || k.section_loads || k.vortices);
}
