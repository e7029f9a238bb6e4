// footprint.js — the Footprint view (issue 17): two procedures (straight paths with a start and
// an end height, airspeed, mass and rotor speed) flown by a model over a ground grid and a few
// receivers through POST /footprint (a job when large: followed until it ends). Drawn: the ground
// track of each procedure over its filled SEL or LAmax contours with a legend (metric, dB(A), the
// area inside each level), the receivers (click one: its LA(t) under both procedures), the
// altitude profiles, and the difference B − A on the grid, at the receivers and in contour areas.
// The contours drawn are the server's own polygons (its `contours` MultiPolygons, whose area_m2
// the legend lists); for another metric than the server's contours (LAmax when SEL was asked)
// and for the difference they are filled here from the grid (d3-contour on grid.<metric>).
import { contours as d3contours } from 'd3-contour';
import { geoPath, geoTransform } from 'd3-geo';
import { scaleLinear, scaleSequential, scaleDiverging } from 'd3-scale';
import { interpolateYlOrRd, interpolateRdBu } from 'd3-scale-chromatic';
import { h, s, numberField, selectField, fmt, table } from './dom.js';
import { post, get, problemBox, latest, isAbort, saveBlob } from './api.js';
import { state, set, loadModels } from './state.js';
import { lineChart, PALETTE } from './charts.js';
import { followJob } from './jobs.js';

export const KT = 0.514444; // m/s per knot
const METRIC_TEXT = { sel_dba: 'SEL', lamax_dba: 'LAmax' };

/** The `trajectory` of a straight procedure from (x0, y) at height z0 to (x1, y) at z1: two
 * points, time from the ground speed V cos γ, the flight-path angle from the heights. */
export function straightTrajectory(p) {
  const dx = p.x1_m - p.x0_m, dz = p.z1_m - p.z0_m;
  const len = Math.hypot(dx, dz);
  const v = p.airspeed_kt * KT;
  const gamma = Math.atan2(dz, Math.abs(dx)) * 180 / Math.PI;
  return {
    time_s: [0, +(len / v).toFixed(3)], x_m: [p.x0_m, p.x1_m], y_m: [p.y_m, p.y_m], z_m: [p.z0_m, p.z1_m],
    airspeed_m_s: +v.toFixed(3), flight_path_deg: +gamma.toFixed(3), mass_kg: p.mass_kg, rotor_rpm: p.rotor_rpm,
  };
}

/** Receivers typed one a line: "label x y" or "x y" (metres, ground frame). */
export function parseReceivers(text) {
  const out = [];
  for (const line of text.split(/\n/)) {
    const t = line.trim();
    if (!t) continue;
    const parts = t.split(/[\s,;]+/);
    const nums = parts.filter((w) => w !== '' && Number.isFinite(+w));
    if (nums.length < 2) throw new Error(`receiver line “${t}”: give “label x y” in metres`);
    const label = parts.length > nums.length ? parts[0] : `R${out.length + 1}`;
    out.push({ label, x_m: +nums[nums.length - 2], y_m: +nums[nums.length - 1] });
  }
  if (!out.length) throw new Error('give at least one receiver');
  return out;
}

function procedureEditor(key, title, def) {
  const f = {};
  const fields = [
    ['x0_m', 'Start x (m, east)', 10], ['x1_m', 'End x (m)', 10], ['y_m', 'Track y (m, north)', 10],
    ['z0_m', 'Start height (m)', 10], ['z1_m', 'End height (m)', 10], ['airspeed_kt', 'Airspeed (kt)', 1],
    ['mass_kg', 'Mass (kg)', 10], ['rotor_rpm', 'Rotor speed (rpm)', 1],
  ];
  const fs = h(`fieldset.flight#fp-proc-${key}`, h('legend', title));
  const name = h('input', { type: 'text', id: `fp-${key}-name`, value: def.name, maxlength: '40' });
  const row = h('div.fields', h('div.field', h('label', { for: `fp-${key}-name` }, 'Name'), name));
  for (const [k, label, step] of fields) {
    f[k] = numberField(label, def[k], { id: `fp-${key}-${k.replace(/_/g, '-')}`, step });
    row.appendChild(f[k].el);
  }
  const gamma = h('p.note', { id: `fp-${key}-gamma` });
  const showGamma = () => {
    const t = straightTrajectory(read());
    gamma.textContent = `flight-path angle ${fmt(t.flight_path_deg, 3)}°, ${fmt(t.time_s[1], 3)} s of flight`;
  };
  function read() {
    const p = { name: name.value.trim() || title };
    for (const [k] of fields) p[k] = +f[k].input.value;
    return p;
  }
  for (const [k] of fields) f[k].input.addEventListener('input', showGamma);
  fs.append(row, gamma);
  showGamma();
  return { el: fs, read };
}

/** The map of one answer block: filled contours of grid[metric], the track, the receivers. */
function drawMap(el, { grid, metric, levels, color, track, receivers, chosen, onPick, title, id, features }) {
  el.replaceChildren();
  const xs = grid.x_m, ys = grid.y_m, nx = xs.length, ny = ys.length;
  const step = nx > 1 ? xs[1] - xs[0] : 1;
  const W = 520, pad = { l: 48, r: 18, t: 10, b: 36 };
  // the map covers the grid points' rectangle: no level is extrapolated beyond the outer points,
  // so a band's drawn area is the server's area_m2 (marching squares inside the grid)
  const spanX = xs[nx - 1] - xs[0] || step, spanY = ys[ny - 1] - ys[0] || step;
  const Hh = Math.round((W - pad.l - pad.r) * spanY / spanX) + pad.t + pad.b;
  const sx = scaleLinear().domain([xs[0], xs[0] + spanX]).range([pad.l, W - pad.r]);
  const sy = scaleLinear().domain([ys[0], ys[0] + spanY]).range([Hh - pad.b, pad.t]);
  // d3-contour puts value (i, j) in the pixel [j, j+1] x [i, i+1]: its centre is the grid point
  const gx = (c) => sx(xs[0] + (c - 0.5) * step), gy = (c) => sy(ys[0] + (c - 0.5) * step);
  const path = geoPath(geoTransform({ point(x, y) { this.stream.point(gx(x), gy(y)); } }));
  const vals = [];
  for (let i = 0; i < ny; i++) for (let j = 0; j < nx; j++) {
    const v = grid[metric]?.[i]?.[j];
    vals.push(v === null || v === undefined || !Number.isFinite(v) ? -1e9 : v);
  }
  const svg = s('svg', { viewBox: `0 0 ${W} ${Hh}`, id, role: 'img', 'aria-label': title, class: 'fp-map' });
  const rect = { x: pad.l, y: pad.t, width: W - pad.l - pad.r, height: Hh - pad.t - pad.b };
  svg.appendChild(s('defs', null, s('clipPath', { id: `${id}-clip` }, s('rect', rect))));
  svg.appendChild(s('rect', { ...rect, class: 'fp-ground' }));
  const bands = s('g', { class: 'fp-contours', 'clip-path': `url(#${id}-clip)` });
  if (features) {
    // the server's own rings (GeoJSON MultiPolygons in metres): what its area_m2 measures
    const mpath = geoPath(geoTransform({ point(x, y) { this.stream.point(sx(x), sy(y)); } }));
    for (const f of features) {
      const lev = f.properties.level_db;
      if (!levels.includes(lev) || !f.geometry?.coordinates?.length) continue;
      bands.appendChild(s('path', { d: mpath(f.geometry), fill: color(lev), class: 'fp-band', 'data-level': String(lev), 'data-source': 'server' }));
    }
  } else {
    const polys = d3contours().size([nx, ny]).thresholds(levels)(vals);
    polys.forEach((mp, k) => {
      if (!mp.coordinates.length) return;
      bands.appendChild(s('path', { d: path(mp), fill: color(levels[k]), class: 'fp-band', 'data-level': String(levels[k]) }));
    });
  }
  svg.appendChild(bands);
  // axes: x east, y north, metres
  const ax = s('g', { class: 'fp-axis' });
  for (const t of sx.ticks(6)) {
    ax.appendChild(s('line', { x1: sx(t), x2: sx(t), y1: Hh - pad.b, y2: Hh - pad.b + 4 }));
    ax.appendChild(s('text', { x: sx(t), y: Hh - pad.b + 15, 'text-anchor': 'middle', text: String(t) }));
  }
  for (const t of sy.ticks(5)) {
    ax.appendChild(s('line', { x1: pad.l - 4, x2: pad.l, y1: sy(t), y2: sy(t) }));
    ax.appendChild(s('text', { x: pad.l - 6, y: sy(t) + 4, 'text-anchor': 'end', text: String(t) }));
  }
  ax.appendChild(s('text', { x: (pad.l + W - pad.r) / 2, y: Hh - 4, 'text-anchor': 'middle', text: 'x, east (m)' }));
  ax.appendChild(s('text', { x: 12, y: (pad.t + Hh - pad.b) / 2, 'text-anchor': 'middle', transform: `rotate(-90 12 ${(pad.t + Hh - pad.b) / 2})`, text: 'y, north (m)' }));
  svg.appendChild(ax);
  for (const tr of track || []) {
    const pts = tr.x_m.map((x, k) => `${sx(x)},${sy(tr.y_m[k])}`).join(' ');
    svg.appendChild(s('polyline', { points: pts, class: 'fp-track', stroke: tr.stroke || '#000', 'stroke-dasharray': tr.dash || null }));
    const n = tr.x_m.length - 1;
    const x1 = sx(tr.x_m[n]), y1 = sy(tr.y_m[n]), x0 = sx(tr.x_m[n - 1]), y0 = sy(tr.y_m[n - 1]);
    const a = Math.atan2(y1 - y0, x1 - x0);
    svg.appendChild(s('path', { class: 'fp-arrow', fill: tr.stroke || '#000',
      d: `M${x1},${y1} L${x1 - 10 * Math.cos(a - 0.4)},${y1 - 10 * Math.sin(a - 0.4)} L${x1 - 10 * Math.cos(a + 0.4)},${y1 - 10 * Math.sin(a + 0.4)} Z` }));
  }
  (receivers || []).forEach((r, k) => {
    const c = s('circle', { cx: sx(r.x_m), cy: sy(r.y_m), r: 6, class: `observer fp-receiver${k === chosen ? ' chosen' : ''}`,
      tabindex: '0', role: 'button', 'data-label': r.label, 'aria-label': `receiver ${r.label} at x ${r.x_m} m, y ${r.y_m} m` });
    c.appendChild(s('title', { text: `${r.label} (${r.x_m}, ${r.y_m}) m` }));
    c.addEventListener('click', () => onPick && onPick(k));
    c.addEventListener('keydown', (ev) => { if (ev.key === 'Enter' || ev.key === ' ') { ev.preventDefault(); onPick && onPick(k); } });
    svg.appendChild(c);
    svg.appendChild(s('text', { x: sx(r.x_m) + 8, y: sy(r.y_m) - 7, class: 'fp-rlabel', text: r.label }));
  });
  el.appendChild(svg);
  el.dataset.bands = String(bands.childNodes.length);
  return svg;
}

/** Legend: the metric and its unit, one swatch per level with the area inside it. */
function legendBox(id, head, levels, color, areas, fmtLevel) {
  return h(`div.fp-legend#${id}`, h('p.fp-legend-title', head),
    h('ul', levels.map((l, k) => h('li', h('span.swatch', { style: `background:${color(l)}` }),
      h('span', fmtLevel(l)), areas ? h('span.num', areas[k] === undefined ? '' : `${fmt(areas[k] / 1e6, 3)} km²`) : null))));
}

export function mountFootprint(root) {
  const modelSel = selectField('Model', [], { id: 'fp-model', onChange: (v) => set({ modelId: +v || v }) });
  const metricSel = selectField('Contours of', [['sel_dba', 'SEL (sound exposure level)'], ['lamax_dba', 'LAmax (maximum A-weighted level)']],
    { id: 'fp-metric', value: 'sel_dba', onChange: () => last && draw() });
  const groundSel = selectField('Ground', [['soft', 'soft (grassland, 200 kPa·s/m²)'], ['hard', 'hard']], { id: 'fp-ground', value: 'soft' });
  const gx = numberField('Grid half-width x (m)', 1000, { id: 'fp-grid-x', min: 50, step: 50 });
  const gy = numberField('Grid half-width y (m)', 500, { id: 'fp-grid-y', min: 50, step: 50 });
  const gs = numberField('Grid step (m)', 100, { id: 'fp-grid-step', min: 10, step: 10 });
  // contour levels asked of the server (its areas are what the legend shows): lowest, highest, step
  const lvLo = numberField('Lowest level (dB(A))', 40, { id: 'fp-level-lo', step: 1 });
  const lvHi = numberField('Highest level (dB(A))', 100, { id: 'fp-level-hi', step: 1 });
  const lvStep = numberField('Level step (dB)', 5, { id: 'fp-level-step', min: 0.5, step: 0.5 });
  const procA = procedureEditor('a', 'Procedure A', { name: 'level 150 m', x0_m: -1200, x1_m: 1200, y_m: 0, z0_m: 150, z1_m: 150, airspeed_kt: 60, mass_kg: 1450, rotor_rpm: 394 });
  const procB = procedureEditor('b', 'Procedure B', { name: '6° descent', x0_m: -1200, x1_m: 1200, y_m: 0, z0_m: 300, z1_m: 48, airspeed_kt: 60, mass_kg: 1450, rotor_rpm: 394 });
  const recText = h('textarea', { id: 'fp-receivers', rows: '4', cols: '28', spellcheck: 'false' });
  recText.value = 'M1 0 0\nM2 0 150\nM3 -600 0\nM4 600 -150';
  const go = h('button.primary', { type: 'button', id: 'fp-compute', text: 'Compute footprints' });
  const status = h('p.note#fp-status', { role: 'status', 'aria-live': 'polite' });
  const errs = h('div.errors#fp-errors');
  const out = h('div#fp-out', { hidden: true });
  const mapA = h('div.fp-mapbox#fp-map-a'), mapB = h('div.fp-mapbox#fp-map-b'), mapD = h('div.fp-mapbox#fp-map-diff');
  const headA = h('h3#fp-head-a'), headB = h('h3#fp-head-b'), headD = h('h3#fp-head-diff');
  const legA = h('div#fp-legend-a-box'), legB = h('div#fp-legend-b-box'), legD = h('div#fp-legend-diff-box');
  const profile = h('div.chart#fp-profile');
  const lat = h('div.chart#fp-lat');
  const latHead = h('h3#fp-lat-head', 'LA(t) at a receiver: click one on a map');
  const diffTable = h('div#fp-diff-table');
  const areaTable = h('div#fp-area-table');
  const dlJson = h('button', { type: 'button', id: 'fp-download-json', text: 'Download JSON' });
  const note = h('p.note#fp-note');

  root.append(
    h('h2', 'Footprint'),
    h('p.note', 'Noise on the ground along a flight path, from the model’s source at each point’s own condition (POST /footprint): ' +
      'spherical spreading, ISO 9613-1 absorption, ground reflection, A-weighting. Ground frame: x east, y north, heights above ground, metres. ' +
      'Two procedures are flown over the same grid and receivers; the third panel is their difference.'),
    h('div.card',
      h('div.controls', modelSel.el, metricSel.el, groundSel.el, gx.el, gy.el, gs.el, lvLo.el, lvHi.el, lvStep.el,
        h('div.field', h('label', { for: 'fp-receivers' }, 'Receivers (label x y, m; one a line)'), recText)),
      h('div.grid2', procA.el, procB.el),
      h('div.controls', go)),
    status, errs);
  out.append(
    note,
    h('div.fp-panels',
      h('div.fp-panel', headA, mapA, legA),
      h('div.fp-panel', headB, mapB, legB),
      h('div.fp-panel', headD, mapD, legD)),
    h('div.grid2',
      h('div', h('h3', 'Altitude profiles'), profile),
      h('div', latHead, lat)),
    h('div.grid2', h('div', h('h3', 'Receivers: A, B and B − A'), diffTable), h('div', h('h3', 'Area inside each contour'), areaTable)),
    h('div.controls.downloads', dlJson));
  root.append(out);

  let last = null; // { doc, req, procs, chosen }
  const req = latest();
  let job = null;

  async function fillModels() {
    try {
      const models = await loadModels();
      modelSel.select.replaceChildren(...models.map((m) => h('option', { value: String(m.id), text: `${m.name} (#${m.id})` })));
      const pick = models.find((m) => String(m.id) === String(state.modelId)) || models.find((m) => /206/.test(m.name)) || models[0];
      if (pick) modelSel.select.value = String(pick.id);
    } catch (e) { errs.replaceChildren(problemBox(e, 'GET /models')); }
  }

  function request() {
    const a = procA.read(), b = procB.read();
    const hx = +gx.input.value, hy = +gy.input.value, st = +gs.input.value;
    const metric = metricSel.select.value;
    const lo = +lvLo.input.value, hi = +lvHi.input.value, ls = +lvStep.input.value;
    if (!(ls > 0) || !(hi >= lo) || (hi - lo) / ls > 31) throw new Error('contour levels: give lowest ≤ highest and a step that makes at most 32 levels');
    const levels_db = [];
    for (let l = lo; l <= hi + 1e-9; l += ls) levels_db.push(+l.toFixed(3));
    return {
      procs: [a, b],
      body: {
        model_id: +modelSel.select.value,
        trajectory: straightTrajectory(a),
        alternatives: [{ name: b.name, trajectory: straightTrajectory(b) }],
        ground: { type: groundSel.select.value },
        receivers: parseReceivers(recText.value),
        grid: { x_min_m: -hx, x_max_m: hx, y_min_m: -hy, y_max_m: hy, step_m: st, height_m: 1.2 },
        metrics: ['sel_dba', 'lamax_dba'],
        contours: { metric, levels_db },
      },
    };
  }

  async function compute() {
    errs.replaceChildren();
    let r;
    try { r = request(); } catch (e) { errs.replaceChildren(problemBox(e, 'The request')); return; }
    if (job) { job.stop(); job = null; }
    const tok = req.next();
    go.disabled = true;
    status.textContent = 'computing the footprints…';
    status.classList.add('busy');
    const done = () => { go.disabled = false; status.classList.remove('busy'); };
    try {
      const ans = await post('/footprint', r.body, { signal: tok.signal });
      if (!tok.current()) return;
      if (ans && ans.job_id !== undefined && !ans.receivers) {
        status.textContent = `a large request: job ${ans.job_id} computes it…`;
        job = followJob(ans.job_id, {
          onUpdate: (j) => { if (tok.current() && j.progress !== undefined) status.textContent = `job ${ans.job_id}: ${j.state}${Number.isFinite(j.progress) ? `, ${Math.round(j.progress * 100)} %` : ''}`; },
          onEnd: async (j) => {
            if (!tok.current()) return;
            try {
              let jj = j;
              if (jj && jj.state === 'succeeded' && !jj.result) jj = await get(`/jobs/${ans.job_id}`);
              if (!tok.current()) return;
              if (!jj || jj.state !== 'succeeded') {
                errs.replaceChildren(problemBox(new Error(jj ? `job ${ans.job_id} ${jj.state}: ${jj.error || jj.message || ''}` : 'the job went away'), 'POST /footprint'));
                status.textContent = '';
              } else show(r, jj.result);
            } catch (e) { if (tok.current()) errs.replaceChildren(problemBox(e, `GET /jobs/${ans.job_id}`)); }
            done();
          },
        });
        return;
      }
      show(r, ans);
      done();
    } catch (e) {
      if (isAbort(e) || !tok.current()) return;
      errs.replaceChildren(problemBox(e, 'POST /footprint'));
      status.textContent = '';
      done();
    }
  }

  function show(r, doc) {
    last = { r, doc, chosen: last && last.chosen !== undefined ? last.chosen : 0 };
    status.textContent = `computed in ${fmt(doc.compute_s, 3)} s: ${doc.source_evaluations ?? '?'} source evaluations, ${doc.emission_times} emission times of procedure A every ${doc.emission_step_s} s`;
    draw();
  }

  function draw() {
    const { r, doc } = last;
    const metric = metricSel.select.value;
    const alt = (doc.alternatives || [])[0];
    const [pa, pb] = r.procs;
    const mtxt = METRIC_TEXT[metric];
    out.hidden = false;
    if (!doc.grid?.[metric] || !alt?.grid?.[metric]) {
      errs.replaceChildren(problemBox(new Error(`the answer has no ${mtxt} grid: compute again`), 'Footprint'));
      return;
    }
    // levels: the server's contour levels when they are of this metric, else every 5 dB over both grids
    let levels = null, areasA = null;
    const fc = doc.contours;
    if (fc && fc.properties?.metric === metric) {
      levels = fc.features.map((f) => f.properties.level_db);
      areasA = fc.features.map((f) => f.properties.area_m2);
    } else {
      const all = [...doc.grid[metric].flat(), ...alt.grid[metric].flat()].filter(Number.isFinite);
      const lo = Math.min(...all), hi = Math.max(...all);
      levels = [];
      for (let l = 5 * Math.ceil(lo / 5); l <= hi; l += 5) levels.push(l);
    }
    let areasB = fc && fc.properties?.metric === metric && alt.contours ? alt.contours.features.map((f) => f.properties.area_m2) : null;
    if (areasA && areasB) { // the legend lists the levels reached on either map
      const keep = levels.map((_, k) => areasA[k] > 0 || areasB[k] > 0);
      if (keep.some(Boolean)) {
        levels = levels.filter((_, k) => keep[k]);
        areasA = areasA.filter((_, k) => keep[k]);
        areasB = areasB.filter((_, k) => keep[k]);
      }
    }
    const color = scaleSequential(interpolateYlOrRd).domain([levels[0] - 5, levels[levels.length - 1] + 2]);
    const trA = { ...straightTrajectory(pa), stroke: '#000' }, trB = { ...straightTrajectory(pb), stroke: '#0072b2', dash: '7 4' };
    const recs = doc.receivers;
    const pick = (k) => { last.chosen = k; draw(); };
    headA.textContent = `A: ${pa.name} — ${mtxt}`;
    headB.textContent = `B: ${pb.name} — ${mtxt}`;
    headD.textContent = `Difference B − A — Δ${mtxt}`;
    // the server's contour polygons when they are of this metric, else filled here from the grid
    const ownA = areasA ? fc.features : null, ownB = areasB && alt.contours ? alt.contours.features : null;
    drawMap(mapA, { grid: doc.grid, metric, levels, color, track: [trA], receivers: recs, chosen: last.chosen, onPick: pick, id: 'fp-svg-a', title: `${mtxt} contours of procedure A, ${pa.name}`, features: ownA });
    drawMap(mapB, { grid: alt.grid, metric, levels, color, track: [trB], receivers: recs, chosen: last.chosen, onPick: pick, id: 'fp-svg-b', title: `${mtxt} contours of procedure B, ${pb.name}`, features: ownB });
    const lvText = (l) => `≥ ${fmt(l, 4)} dB(A)`;
    const unitHead = `${mtxt}, dB(A)${metric === 'sel_dba' ? ' re 20 µPa²·s' : ' re 20 µPa'} — area inside`;
    legA.replaceChildren(legendBox('fp-legend-a', unitHead, levels, color, areasA, lvText));
    legB.replaceChildren(legendBox('fp-legend-b', unitHead, levels, color, areasB, lvText));
    // the difference B − A: diverging, symmetric about 0 dB, red where B is louder
    const dk = `delta_${metric}`;
    const dg = alt.grid[dk];
    const dvals = (dg || []).flat().filter(Number.isFinite);
    const dmax = Math.max(1, Math.ceil(Math.max(...dvals.map(Math.abs), 0)));
    const dstep = dmax <= 4 ? 1 : dmax <= 10 ? 2 : 5;
    const dlev = [];
    for (let l = -Math.ceil(dmax / dstep) * dstep; l <= dmax; l += dstep) dlev.push(l);
    const dcol = scaleDiverging((t) => interpolateRdBu(1 - t)).domain([-dmax, 0, dmax]);
    // a level band [l, l + step) is filled with the colour of its middle
    const dfill = (l) => dcol(Math.min(dmax, l + dstep / 2));
    drawMap(mapD, { grid: { ...alt.grid, [dk]: dg }, metric: dk, levels: dlev, color: dfill, track: [trA, trB], receivers: recs, chosen: last.chosen, onPick: pick, id: 'fp-svg-diff', title: `difference of ${mtxt}, B minus A` });
    legD.replaceChildren(legendBox('fp-legend-diff', `Δ${mtxt} (B − A), dB — red: B louder, blue: B quieter`, dlev, dfill, null,
      (l) => `${sgn(l)} to ${sgn(l + dstep)} dB`));
    note.textContent = `${recs.length} receivers and a ${doc.grid.x_m.length} × ${doc.grid.y_m.length} grid at ${fmt(doc.grid.height_m)} m; ` +
      `${doc.ground?.type || ''} ground; ${doc.sources?.length ?? '?'} source conditions for A.`;
    // altitude profiles: height against x along each track
    const n = 41, x0 = Math.min(pa.x0_m, pa.x1_m, pb.x0_m, pb.x1_m), x1 = Math.max(pa.x0_m, pa.x1_m, pb.x0_m, pb.x1_m);
    const xsP = Array.from({ length: n }, (_, k) => x0 + (x1 - x0) * k / (n - 1));
    const zAt = (p, x) => {
      const lo = Math.min(p.x0_m, p.x1_m), hi = Math.max(p.x0_m, p.x1_m);
      if (x < lo - 1e-9 || x > hi + 1e-9) return null;
      return p.z0_m + (p.z1_m - p.z0_m) * (x - p.x0_m) / ((p.x1_m - p.x0_m) || 1);
    };
    lineChart(profile, { title: 'Height above ground along the track', x: xsP, xLabel: 'x, east (m)', yLabel: 'height (m)', height: 220,
      series: [{ label: `A: ${pa.name}`, values: xsP.map((x) => zAt(pa, x)), color: PALETTE[0] },
        { label: `B: ${pb.name}`, values: xsP.map((x) => zAt(pb, x)), color: PALETTE[1] }] });
    // LA(t) at the chosen receiver, both procedures on one time axis
    const k = Math.min(last.chosen, recs.length - 1);
    const ra = recs[k], rb = alt.receivers[k];
    latHead.textContent = `LA(t) at receiver ${ra.label} (x ${fmt(ra.x_m)} m, y ${fmt(ra.y_m)} m)`;
    if (ra.history && rb?.history) {
      const ts = [...new Set([...ra.history.time_s, ...rb.history.time_s])].sort((p, q) => p - q);
      // each history linearly interpolated at the union of both one's times, inside its own span
      const at = (hh) => ts.map((t) => {
        const tt = hh.time_s, la = hh.la_dba;
        if (t < tt[0] || t > tt[tt.length - 1]) return null;
        let q = 0;
        while (q + 1 < tt.length - 1 && tt[q + 1] < t) q++;
        const a = la[q], b = la[Math.min(q + 1, tt.length - 1)];
        if (a === null || b === null) return t === tt[q] ? a : null;
        const u = tt[q + 1] > tt[q] ? (t - tt[q]) / (tt[q + 1] - tt[q]) : 0;
        return a + Math.min(1, Math.max(0, u)) * (b - a);
      });
      lineChart(lat, { title: `A-weighted level at ${ra.label}`, x: ts, xLabel: 'time (s, reception)', yLabel: 'LA (dB(A))', height: 220,
        series: [{ label: `A: ${pa.name}`, values: at(ra.history), color: PALETTE[0] }, { label: `B: ${pb.name}`, values: at(rb.history), color: PALETTE[1] }] });
      lat.dataset.receiver = ra.label;
    } else lat.replaceChildren(h('p.note', 'no LA(t) in the answer'));
    // receivers table and contour areas
    const dr = alt.delta_receivers || [];
    diffTable.replaceChildren(table(['receiver', 'x (m)', 'y (m)', 'SEL A', 'SEL B', 'ΔSEL', 'LAmax A', 'LAmax B', 'ΔLAmax'],
      recs.map((x, q) => h(`tr${q === k ? '.selected' : ''}`, [x.label, x.x_m, x.y_m, x.sel_dba, alt.receivers[q].sel_dba, dr[q]?.sel_dba,
        x.lamax_dba, alt.receivers[q].lamax_dba, dr[q]?.lamax_dba].map((v, i) => h(i ? 'td.num' : 'td', i >= 3 ? (i === 5 || i === 8 ? signed(v, 1) : db1(v)) : fmt(v))))),
      { caption: 'levels at the receivers, dB(A)', numeric: [1, 2, 3, 4, 5, 6, 7, 8] }));
    if (fc && alt.contour_areas) {
      areaTable.replaceChildren(table([`${METRIC_TEXT[fc.properties.metric] || fc.properties.metric} level`, 'A (km²)', 'B (km²)', 'B − A (km²)'],
        fc.features.map((f, q) => [f, q]).filter(([f, q]) => f.properties.area_m2 > 0 || alt.contour_areas[q]?.area_m2 > 0)
          .map(([f, q]) => [`${fmt(f.properties.level_db, 4)} dB(A)`, f.properties.area_m2 / 1e6, alt.contour_areas[q]?.area_m2 / 1e6,
            signed(alt.contour_areas[q]?.delta_area_m2 / 1e6)]), { caption: 'contour areas', numeric: [1, 2, 3] }));
    } else areaTable.replaceChildren();
  }

  const sgn = (v) => (v === 0 ? '0' : `${v > 0 ? '+' : '−'}${fmt(Math.abs(v), 3)}`);
  // levels to 0.1 dB; areas to 3 significant digits
  const db1 = (v) => (Number.isFinite(v) ? v.toFixed(1) : '—');
  function signed(v, decimals) {
    if (!Number.isFinite(v)) return '—';
    const a = decimals === 1 ? Math.abs(v).toFixed(1) : fmt(Math.abs(v), 3);
    return `${+a === 0 ? '±' : v > 0 ? '+' : '−'}${a}`;
  }

  go.addEventListener('click', compute);
  dlJson.addEventListener('click', () => { if (last) saveBlob(JSON.stringify(last.doc, null, 1), 'frame-footprint.json', 'application/json'); });
  window.addEventListener('resize', () => { if (last) draw(); });
  fillModels();
  return { show() { if (!modelSel.select.options.length) fillModels(); } };
}
