// hemiplot.js — draws one hemisphere response (levels_db[i][j] at elevation_deg[i],
// azimuth_deg[j]) as filled contours in the seed's Lambert conformal conic projection, with
// elevation rings, azimuth spokes, a dB legend and the measured observers.
import { contours } from 'd3-contour';
import { tickStep } from 'd3-array';
import { scaleSequential, scaleDiverging } from 'd3-scale';
import { interpolateViridis, interpolatePuOr } from 'd3-scale-chromatic';
import { makeProjection, project, invert, outline, pathOf } from './projection.js';
import { s, fmt } from './dom.js';

const W = 520, H = 500;

/** Band thresholds: every `step` dB (or about ten "nice" steps when step is 0), from the
 * multiple of step at or below the minimum (so the lowest band covers the whole hemisphere) to
 * the last multiple strictly below the maximum (a band that only touches the maximum has no
 * area). Every band is then non-empty: as many filled-contour paths as thresholds. */
export function bandThresholds(min, max, step = 0) {
  if (!Number.isFinite(min) || !Number.isFinite(max)) return [];
  if (max - min < 1e-9) return [Math.floor(min)];
  const st = step > 0 ? step : tickStep(min, max, 10);
  const out = [];
  const first = Math.floor(min / st + 1e-9);
  const last = Math.max(first, Math.ceil(max / st - 1e-9) - 1); // strictly below the maximum
  for (let k = first; k <= last; k++) out.push(+(k * st).toFixed(10));
  return out;
}

/** The grid, padded with a copy of azimuth 0 at 360 so contours close across the seam. */
export function paddedGrid(resp) {
  const az = resp.azimuth_deg.slice();
  const el = resp.elevation_deg.slice();
  const L = resp.levels_db;
  const naz = az.length;
  const pad = naz > 1 && Math.abs(az[0]) < 1e-9 && az[naz - 1] < 360 - 1e-9;
  if (pad) az.push(360);
  const n = az.length, m = el.length;
  const values = new Float64Array(n * m);
  let min = Infinity, max = -Infinity;
  for (let i = 0; i < m; i++) for (let j = 0; j < n; j++) {
    const raw = L[i] ? L[i][j % naz] : null;
    const v = raw === null || raw === undefined ? NaN : +raw;
    values[i * n + j] = v;
    if (Number.isFinite(v)) { if (v < min) min = v; if (v > max) max = v; }
  }
  return { az, el, n, m, values, min, max };
}

// contour coordinate g (value k sits at g = k + 0.5) → angle, interpolated along the axis
function axisAt(axis, g) {
  const x = Math.min(Math.max(g - 0.5, 0), axis.length - 1);
  const k = Math.min(Math.floor(x), axis.length - 2);
  if (axis.length === 1) return axis[0];
  return axis[k] + (axis[k + 1] - axis[k]) * (x - k);
}

export function drawHemisphere(container, resp, opts = {}) {
  // range: [min, max] shared by several panels (one colour scale for all); diverging: a
  // difference about 0 (PuOr: purple below 0, orange above, white at 0; the 0 line dashed)
  // legend: the lines above the swatches (metric, unit and reference, radius); unit alone if not given
  const { step = 0, observers = [], chosen = null, onPick, title = '', unit = 'dB', range = null, diverging = false, legend = null } = opts;
  const grid = paddedGrid(resp);
  const elMin = Math.min(...grid.el);
  const elMax = Math.max(...grid.el);
  const p = makeProjection(W - 90, H, { elMin, margin: 46 });
  let lo = grid.min, hi = grid.max;
  if (range && Number.isFinite(range[0]) && Number.isFinite(range[1])) { lo = Math.min(lo, range[0]); hi = Math.max(hi, range[1]); }
  if (diverging && Number.isFinite(lo)) { const a = Math.max(Math.abs(lo), Math.abs(hi), 1e-6); lo = -a; hi = a; }
  const thr = bandThresholds(lo, hi, step);
  const st = thr.length > 1 ? thr[1] - thr[0] : (step || 1);
  const color = diverging
    ? scaleDiverging(interpolatePuOr).domain([thr[0], 0, thr[thr.length - 1] + st])
    : scaleSequential(interpolateViridis).domain([thr[0], thr[thr.length - 1] + st]);
  let missing = 0;
  for (let i = 0; i < grid.m; i++) for (let j = 0; j < grid.n - (grid.az.length > resp.azimuth_deg.length ? 1 : 0); j++) if (!Number.isFinite(grid.values[i * grid.n + j])) missing++;

  const svg = s('svg', { viewBox: `0 0 ${W} ${H}`, role: 'img', 'aria-label': title || 'hemisphere', class: 'hemi-svg' });
  svg.appendChild(s('title', { text: title }));
  const clipId = 'clip-' + Math.random().toString(36).slice(2, 9);
  const outlineD = pathOf(p, outline(elMin), true);
  // directions without a value show the background: light grey, hatched (legible in grey)
  const hatchId = clipId.replace('clip', 'hatch');
  svg.appendChild(s('defs', {}, s('clipPath', { id: clipId }, s('path', { d: outlineD })),
    s('pattern', { id: hatchId, width: 6, height: 6, patternUnits: 'userSpaceOnUse', patternTransform: 'rotate(45)' },
      s('rect', { width: 6, height: 6, fill: '#eee' }), s('line', { x1: 0, y1: 0, x2: 0, y2: 6, stroke: '#9a9a9a', 'stroke-width': 1.2 }))));
  const g = s('g', { 'clip-path': `url(#${clipId})` });
  g.appendChild(s('path', { d: outlineD, class: 'empty', fill: `url(#${hatchId})` }));

  // filled contours: one path per threshold, value ≥ threshold
  const cs = contours().size([grid.n, grid.m]).thresholds(thr)(Array.from(grid.values));
  const bands = s('g', { class: 'bands' });
  for (const c of cs) {
    let d = '';
    for (const poly of c.coordinates) for (const ring of poly) {
      d += pathOf(p, ring.map(([gx, gy]) => [axisAt(grid.az, gx), axisAt(grid.el, gy), gx >= grid.n - 0.5]), true);
    }
    if (!d) continue;
    bands.appendChild(s('path', {
      d, class: 'band', fill: color(c.value + st / 2), 'data-threshold': String(c.value),
    }, s('title', { text: `≥ ${fmt(c.value)} ${unit}` })));
  }
  g.appendChild(bands);
  if (diverging) {
    const zero = contours().size([grid.n, grid.m]).contour(Array.from(grid.values), 0);
    let d = '';
    for (const poly of zero.coordinates) for (const ring of poly) {
      d += pathOf(p, ring.map(([gx, gy]) => [axisAt(grid.az, gx), axisAt(grid.el, gy), gx >= grid.n - 0.5]), true);
    }
    if (d) g.appendChild(s('path', { d, class: 'zero-line', 'aria-hidden': 'true' }));
  }

  // graticule: elevation rings and azimuth spokes
  const gr = s('g', { class: 'graticule', 'aria-hidden': 'true' });
  const ringEls = [];
  for (let e = Math.ceil(elMin / 15) * 15; e < 90; e += 15) if (e > elMin + 1e-9 || e === 0) ringEls.push(e);
  for (const e of ringEls) {
    const pts = [];
    for (let a = 0; a <= 360; a += 2) pts.push([a, e, a >= 360]);
    gr.appendChild(s('path', { d: pathOf(p, pts), class: 'grid-ring' }));
  }
  for (let a = 0; a <= 360; a += 30) {
    gr.appendChild(s('path', { d: pathOf(p, [[a, elMin, a >= 360], [a, Math.min(elMax, 90), a >= 360]]), class: 'grid-spoke' }));
  }
  g.appendChild(gr);
  svg.appendChild(g);
  svg.appendChild(s('path', { d: outlineD, class: 'outline' }));

  // labels
  const lab = s('g', { class: 'labels', 'aria-hidden': 'true' });
  const c0 = project(p, 0, 90);
  for (let a = 0; a <= 360; a += 30) {
    const q = project(p, a, elMin, a >= 360);
    const dx = q[0] - c0[0], dy = q[1] - c0[1], r = Math.hypot(dx, dy) || 1;
    const x = q[0] + dx / r * 14, y = q[1] + dy / r * 14 + 4;
    // the sides' names go on a second line: beside the map there is room for about 40 px
    const name = a === 180 ? ['180° front'] : a === 90 ? ['90°', 'adv.'] : a === 270 ? ['270°', 'retr.'] : [`${a}°`];
    const anchor = dx / r > 0.5 ? 'start' : dx / r < -0.5 ? 'end' : 'middle';
    const tx = (x + (anchor === 'start' ? -6 : anchor === 'end' ? 6 : 0)).toFixed(1);
    const t = s('text', { x: tx, y: (y - (name.length - 1) * 6).toFixed(1), 'text-anchor': anchor });
    name.forEach((line, k) => t.appendChild(s('tspan', { x: tx, dy: k ? '1.1em' : null, text: line })));
    lab.appendChild(t);
  }
  for (const e of ringEls.concat([90])) {
    if (e <= elMin + 1e-9) continue; // the outer ring: its azimuth labels say where it is
    const q = project(p, 180, e);
    lab.appendChild(s('text', { x: (q[0] + 3).toFixed(1), y: (q[1] - 2).toFixed(1), class: 'ring-label', text: `${e}°` }));
  }
  svg.appendChild(lab);

  // legend
  const head = (legend && legend.length ? legend : [unit]).slice(0, 4);
  const top = 16 + head.length * 13;
  const lg = s('g', { class: 'legend', transform: `translate(${W - 82},${top})` });
  const hBox = Math.min(26, (H - top - 30) / Math.max(thr.length, 1));
  head.forEach((line, k) => lg.appendChild(s('text', { x: 0, y: -8 - (head.length - 1 - k) * 13, class: k ? 'legend-head' : 'legend-head legend-metric', text: line })));
  thr.slice().reverse().forEach((t, k) => {
    lg.appendChild(s('rect', { x: 0, y: k * hBox, width: 18, height: hBox, fill: color(t + st / 2), stroke: '#fff', class: 'swatch', 'data-threshold': String(t) }));
    lg.appendChild(s('text', { x: 24, y: k * hBox + hBox - 2, text: `≥ ${fmt(t)}` }));
  });
  if (missing) {
    const y = thr.length * hBox + 8;
    lg.appendChild(s('rect', { x: 0, y, width: 18, height: 14, class: 'swatch-missing', fill: `url(#${hatchId})`, stroke: '#999' }));
    lg.appendChild(s('text', { x: 24, y: y + 12, text: 'no value' }));
  }
  svg.appendChild(lg);

  // observers
  const obsG = s('g', { class: 'observers' });
  observers.forEach((o, k) => {
    const q = project(p, o.azimuth_deg, o.elevation_deg);
    const label = o.label || `observer ${k + 1}`;
    const isChosen = chosen && chosen.label === o.label && chosen.azimuth_deg === o.azimuth_deg && chosen.elevation_deg === o.elevation_deg;
    const c = s('circle', {
      cx: q[0].toFixed(2), cy: q[1].toFixed(2), r: 6, class: 'observer' + (isChosen ? ' chosen' : ''),
      tabindex: 0, role: 'button', 'data-label': label, 'data-az': o.azimuth_deg, 'data-el': o.elevation_deg,
      'aria-label': `${label}: azimuth ${fmt(o.azimuth_deg)}°, elevation ${fmt(o.elevation_deg)}° — show its time history`,
    }, s('title', { text: `${label} (φ ${fmt(o.azimuth_deg)}°, θ ${fmt(o.elevation_deg)}°)` }));
    if (onPick) {
      c.addEventListener('click', (ev) => { ev.stopPropagation(); onPick(o); });
      c.addEventListener('keydown', (ev) => {
        if (ev.key === 'Enter' || ev.key === ' ') { ev.preventDefault(); onPick(o); }
      });
    }
    obsG.appendChild(c);
  });
  svg.appendChild(obsG);

  // clicking elsewhere on the map picks that direction as a virtual observer
  if (onPick) svg.addEventListener('click', (ev) => {
    const pt = svg.createSVGPoint(); pt.x = ev.clientX; pt.y = ev.clientY;
    const loc = pt.matrixTransform(svg.getScreenCTM().inverse());
    const dir = invert(p, [loc.x, loc.y], elMin);
    if (dir) onPick({ label: `φ ${Math.round(dir.azimuth_deg)}°, θ ${Math.round(dir.elevation_deg)}°`,
      azimuth_deg: +dir.azimuth_deg.toFixed(1), elevation_deg: +dir.elevation_deg.toFixed(1) });
  });

  container.replaceChildren(svg);
  svg.dataset.bands = String(thr.length);
  svg.dataset.min = String(grid.min);
  svg.dataset.max = String(grid.max);
  svg.dataset.missing = String(missing);
  return { thresholds: thr, projection: p, min: grid.min, max: grid.max, missing };
}

