// hemisphere.js — the Hemisphere view: POST /hemisphere (or /predict with a hemisphere grid)
// for a model at a condition, drawn by hemiplot.js; measured observers of a dataset marked
// (click one for its time history); a second panel for another condition or conventional
// interpolation side by side.
import { h, selectField, numberField, debounce, fmt } from './dom.js';
import { post, problemBox, latest, isAbort, download } from './api.js';
import { state, set, cached, loadModels, loadDatasets, METRICS } from './state.js';
import { conditionEditor } from './condition.js';
import { drawHemisphere } from './hemiplot.js';
import { observersOf } from './observers.js';
import { flightEditor, usedConditionText } from './flight.js';
import { mountMeasured } from './measured.js';

export function mountHemisphere(root) {
  const ui = {};
  const opts = { metric: 'bvispl', via: 'hemisphere', estimator: 'auto', extrapolation: 'auto', step: 0, azStep: 15, elStep: 15, samples: 256, radius: 0, input: 'condition', convParam: 'lambda' };
  let observers = [];
  let compare = false, methodB = 'physics';
  let seq = 0;
  let model = null;   // the chosen model's record (its rotor: radius, name)
  let dataset = null; // the chosen dataset's record
  const modelReq = latest(), datasetReq = latest();

  const modelSel = selectField('Model', [], { id: 'hemi-model', onChange: (v) => chooseModel(v) });
  const metricSel = selectField('Metric', METRICS, { value: opts.metric, id: 'hemi-metric', onChange: (v) => { opts.metric = v; shareMetric(); redraw(); } });
  const shareNote = h('p.note#hemi-share', { role: 'status', 'aria-live': 'polite' });
  /** Side by side, both panels show one metric: conventional interpolation knows band sums only
   * (OASPL, or dBA), so with it panel A shows the same. */
  function shareMetric() {
    if (compare && methodB === 'conventional' && !['oaspl', 'dba'].includes(opts.metric)) {
      opts.metric = 'oaspl';
      metricSel.select.value = 'oaspl';
      shareNote.textContent = 'Conventional interpolation maps band sums only: both panels show OASPL.';
    } else shareNote.textContent = '';
  }
  const viaSel = selectField('Computed by', [['hemisphere', 'POST /hemisphere (nearest identified point)'], ['predict', 'POST /predict (estimated at the condition)']],
    { value: opts.via, id: 'hemi-via', onChange: (v) => { opts.via = v; syncInput(); redraw(); } });
  const estSel = selectField('Estimator', [['auto', 'auto (rbf, linear or nearest by the points)'], ['rbf', 'radial basis functions'], ['linear', 'linear (Delaunay)'],
    ['nearest', 'nearest point'], ['neural', 'neural network']],
    { value: opts.estimator, id: 'hemi-estimator', onChange: (v) => { opts.estimator = v; redraw(); } });
  estSel.el.hidden = true;
  const extSel = selectField('Beyond the points', [['auto', 'auto (per parameter, tested on the hull\'s vertices)'], ['hold', 'hold the parameters at the nearest boundary'],
    ['trend', 'carry the estimator\'s trend on']],
    { value: opts.extrapolation, id: 'hemi-extrapolation', onChange: (v) => { opts.extrapolation = v; redraw(); } });
  extSel.el.hidden = true;
  // input mode: the four governing parameters, or a dimensional flight trimmed by POST /predict
  const inputRow = h('fieldset.radio-row#hemi-input', h('legend', 'Input'),
    ...[['condition', 'condition (μ, M_H, C_T, λ)'], ['flight', 'flight (airspeed, path, mass, rpm, atmosphere)']].map(([v, t]) => {
      const r = h('input', { type: 'radio', name: 'hemi-input', id: `hemi-input-${v}`, value: v, checked: v === opts.input });
      r.addEventListener('change', () => { if (r.checked) { opts.input = v; syncInput(); redraw(); } });
      return h('label', { for: `hemi-input-${v}` }, r, t);
    }));
  const flightEd = flightEditor('Flight', (kind) => { if (kind === 'input') redrawSoon(); else redraw(); });
  flightEd.el.hidden = true;
  const used = h('p.note.used#hemi-used', { role: 'status', 'aria-live': 'polite' });
  function syncInput() {
    const flight = opts.input === 'flight';
    edA.el.hidden = flight;
    flightEd.el.hidden = !flight;
    viaSel.select.disabled = flight; // a flight is trimmed by /predict only
    estSel.el.hidden = !(flight || opts.via === 'predict');
    extSel.el.hidden = estSel.el.hidden;
  }
  const stepSel = selectField('Band width', [[0, 'auto'], [1, '1 dB'], [2, '2 dB'], [3, '3 dB'], [5, '5 dB']],
    { value: 0, id: 'hemi-band', onChange: (v) => { opts.step = +v; render(); } });
  const azF = numberField('Azimuth step (°)', opts.azStep, { min: 1, max: 180, onChange: (v) => { opts.azStep = v; redraw(); } });
  const elF = numberField('Elevation step (°)', opts.elStep, { min: 1, max: 90, onChange: (v) => { opts.elStep = v; redraw(); } });
  const nF = numberField('Samples per revolution', opts.samples, { min: 16, max: 16384, step: 1, id: 'hemi-samples', onChange: (v) => { opts.samples = v; redraw(); } });
  const rF = numberField('Radius (m)', 30, { min: 0.01, id: 'hemi-radius', onChange: (v) => { opts.radius = v; redraw(); } });
  const dsSel = selectField('Measured observers from dataset', [['', '— none —']], { id: 'hemi-dataset', onChange: (v) => chooseDataset(v) });
  const condSel = selectField('Dataset condition', [], { id: 'hemi-dscond', onChange: (v) => chooseCondition(+v) });
  condSel.el.hidden = true;

  const edA = conditionEditor('Condition A', state.condition, (c, kind) => { set({ condition: c }); if (kind === 'input') redrawSoon(); else redraw(); });
  const edB = conditionEditor('Condition B', state.condition, (c, kind) => { bTouched = true; if (kind === 'input') redrawSoon(); else redraw(); });
  const copyBtn = h('button', { type: 'button', text: 'Copy A to B', on: { click: () => { edB.set(edA.get()); redraw(); } } });
  const methodSel = selectField('Panel B method', [['physics', 'physics-based (as A)'], ['conventional', 'conventional interpolation of measured hemispheres']],
    { id: 'hemi-methodB', onChange: (v) => { methodB = v; convParam.el.hidden = v !== 'conventional'; convNote.hidden = v !== 'conventional'; shareMetric(); redraw(); } });
  const convParam = selectField('Interpolated in', [['lambda', 'λ'], ['mu', 'μ'], ['ct', 'C_T'], ['mach_hover', 'M_H']],
    { id: 'hemi-conv-param', value: opts.convParam, onChange: (v) => { opts.convParam = v; redraw(); } });
  convParam.el.hidden = true;
  const convNote = h('p.note', 'Conventional interpolation (RNM-style, energy basis) between the measured hemispheres ticked in the list below (at least two, ' +
    'imported with their governing parameters); OASPL or dBA only.');
  convNote.hidden = true;
  const cmpBox = h('input', { type: 'checkbox', id: 'hemi-compare' });
  let bTouched = false;
  cmpBox.addEventListener('change', () => { compare = cmpBox.checked;
    if (compare && !bTouched) edB.set(edA.get()); // B starts from condition A
    bBox.hidden = !compare; panelB.wrap.hidden = !compare; shareMetric(); redraw(); });
  const bBox = h('div.card', edB.el, h('div.controls', methodSel.el, convParam.el, copyBtn), convNote);
  bBox.hidden = true;

  const computeBtn = h('button.primary', { type: 'button', id: 'hemi-compute', text: 'Compute', on: { click: () => redraw() } });
  const live = h('p.note', { role: 'status', 'aria-live': 'polite', id: 'hemi-status' });

  function panel(name) {
    const key = name.at(-1).toLowerCase();
    const caption = h('h3', name);
    const err = h('div.errors');
    const warn = h('div.warning', { id: `hemi-warn-${key}`, role: 'status', hidden: true });
    const plot = h('div.hemi', { id: `hemi-plot-${key}` });
    const info = h('p.note');
    const dlErr = h('div.errors');
    const dl = h('div.controls.downloads', { id: `hemi-download-${key}` });
    const wrap = h('div.hemi-panel.card', caption, err, warn, plot, info, dl, dlErr);
    const pn = { key, wrap, caption, err, warn, plot, info, dl, dlErr, resp: null, req: null, seq: -1, net: latest() };
    return pn;
  }
  const FORMATS = [['json', 'JSON', 'json'], ['csv', 'CSV', 'csv'], ['aam-netcdf', 'AAM netCDF', 'nc'], ['norah2-hem', 'NORAH2 .hem', 'hem'], ['bands-csv', '1/3-octave bands CSV', 'csv']];
  /** Buttons that fetch what the panel shows again, in a file format of the service. */
  function downloads(pn) {
    const [path, body] = pn.req || [];
    if (!path) { pn.dl.replaceChildren(); return; }
    const allowed = path === '/predict' ? ['json', 'csv'] : body.method === 'conventional' ? ['json', 'csv'] : FORMATS.map((f) => f[0]);
    pn.dl.replaceChildren(h('span.note', 'Download: '), ...FORMATS.filter((f) => allowed.includes(f[0])).map(([fm, label, ext]) => h('button', {
      type: 'button', class: 'download', dataset: { format: fm }, text: label, 'aria-label': `download panel ${pn.key.toUpperCase()} as ${label}`,
      on: { click: async (ev) => {
        const b = ev.currentTarget;
        b.disabled = true; pn.dlErr.replaceChildren();
        const name = `frame-hemisphere-${body.model_id ? 'model' + body.model_id : 'conventional'}-${body.metric}-r${fmt(body.radius_m)}m${fm === 'bands-csv' ? '-bands' : ''}.${ext}`;
        try { await download('POST', path, { ...body, format: fm }, name); } catch (e) { pn.dlErr.replaceChildren(problemBox(e, `${path} (${fm})`)); }
        finally { b.disabled = false; }
      } } })));
  }
  const panelA = panel('Panel A'), panelB = panel('Panel B');
  panelB.wrap.hidden = true;

  root.append(
    h('h2', 'Acoustic hemisphere'),
    h('p.note', 'Lambert conformal conic projection (seed §4.4, Fig. 4.13): front (φ 180°) at the top, the seam at the back (φ 0°), ' +
      'advancing side (φ 90°) on the right, straight down (θ 90°) at the centre; rings are elevations, spokes azimuths. ' +
      'Click an observer (or anywhere on the map) for its time history.'),
    h('div.card',
      h('div.controls', modelSel.el, metricSel.el, viaSel.el, estSel.el, extSel.el, stepSel.el, azF.el, elF.el, nF.el, rF.el),
      h('div.controls', dsSel.el, condSel.el),
      inputRow, edA.el, flightEd.el,
      h('div.controls', h('label.inline', { for: 'hemi-compare' }, cmpBox, 'Side by side: a second condition or method'), computeBtn)),
    bBox, shareNote, live, used, h('p.note#hemi-dsnote', { role: 'status', 'aria-live': 'polite' }),
    h('div.hemi-wrap', panelA.wrap, panelB.wrap));
  const measured = mountMeasured(root, {
    grid: () => ({ azimuth_step_deg: opts.azStep, elevation_step_deg: opts.elStep, samples: opts.samples, step: opts.step }),
    modelId: () => state.modelId,
    condition: () => edA.get(),
    onSelection: () => { if (compare && methodB === 'conventional') redraw(); },
  });

  const redrawSoon = debounce(() => redraw(), 600);

  function request(cond, method, flight) {
    const base = { model_id: state.modelId, condition: { ...cond } };
    const grid = { metric: opts.metric, azimuth_step_deg: opts.azStep, elevation_step_deg: opts.elStep, radius_m: opts.radius };
    if (method === 'conventional') {
      // measured spheres hold band levels: their sum (oaspl) or its A-weighting (dba)
      const metric = opts.metric === 'dba' ? 'dba' : 'oaspl';
      return ['/hemisphere', { method: 'conventional', hemispheres: measured.selected(), parameter: opts.convParam, condition: { ...cond },
        ...grid, metric }];
    }
    const est = { estimator: opts.estimator, extrapolation: opts.extrapolation, samples: opts.samples };
    if (flight) return ['/predict', { model_id: state.modelId, flight, ...est, ...grid }];
    if (opts.via === 'predict') return ['/predict', { ...base, ...est, ...grid }];
    return ['/hemisphere', { ...base, ...grid, samples: opts.samples }];
  }

  async function fill(pn, cond, method, my, flight) {
    const [path, body] = request(cond, method, flight);
    pn.err.replaceChildren();
    pn.plot.classList.add('busy');
    const tok = pn.net.next(); // a newer request supersedes (and aborts) this panel's older one
    try {
      const resp = await post(path, body, { signal: tok.signal });
      if (my !== seq || !tok.current()) return;
      pn.resp = resp; pn.req = [path, body]; pn.seq = my;
      const held = resp.extrapolated && resp.extrapolation ? resp.extrapolation.held : [];
      const extra = resp.extrapolated ? ' — extrapolated beyond the identified points' +
        (resp.extrapolation ? ` (${resp.extrapolation.mode}: ${held.length ? `held ${held.join(', ')}` : 'every parameter follows the trend'})` : '') : '';
      pn.info.textContent = `${path}${method === 'conventional' ? ` (conventional, hemispheres ${body.hemispheres.join(', ')}, ${resp.metric || body.metric})` : ''}: ` +
        `${resp.elevation_deg.length} × ${resp.azimuth_deg.length} directions at r = ${fmt(resp.radius_m ?? opts.radius)} m` +
        (resp.estimator ? `, estimator ${resp.estimator}` : '') + extra;
      if (pn === panelA) showUsed(resp, !!flight);
      warnings(pn);
      downloads(pn);
      render();
    } catch (e) {
      if (my !== seq || isAbort(e) || !tok.current()) return;
      pn.resp = null; pn.req = null;
      pn.plot.replaceChildren();
      pn.info.textContent = '';
      pn.warn.hidden = true;
      pn.dl.replaceChildren();
      pn.err.appendChild(problemBox(e, `${path}${method === 'conventional' ? ' (conventional)' : ''}`));
      if (pn === panelA) used.textContent = '';
    } finally {
      if (tok.current()) pn.plot.classList.remove('busy');
    }
  }

  /** Levels a rotor cannot make at that distance, or an observer inside the rotor: said
   * beside the map, not left for the user to notice. */
  function warnings(pn) {
    const r = pn.resp;
    const out = [];
    const R = model && model.rotor && model.rotor.radius_m;
    const radius = r.radius_m ?? opts.radius;
    if (R && Number.isFinite(radius) && radius < 1.05 * R) {
      out.push(`The sphere radius ${fmt(radius)} m is ${fmt(radius / R, 2)} R, inside about one rotor radius (R = ${fmt(R)} m): the observers are in the rotor's near field, ` +
        'where these levels mean little; use a radius of several R.');
    }
    const metric = r.metric || opts.metric;
    if (metric !== 'peak_to_peak') {
      const v = r.levels_db.flat().filter((x) => x !== null && Number.isFinite(+x));
      const max = v.length ? Math.max(...v) : NaN;
      if (max >= 150) out.push(`Levels up to ${fmt(max)} dB re 20 µPa are implausible for rotor noise at r = ${fmt(radius)} m` +
        (R ? ` (${fmt(radius / R, 2)} R)` : '') + ': check the radius and the condition.');
    }
    pn.warn.replaceChildren(...out.map((t) => h('p', h('strong', 'Warning: '), t)));
    pn.warn.hidden = !out.length;
  }

  const metricName = (m) => (METRICS.find((x) => x[0] === m) || [0, m])[1].split(' (')[0];
  const unitOf = (m) => (m === 'peak_to_peak' ? 'Pa' : m === 'dba' ? 'dB(A) re 20 µPa' : 'dB re 20 µPa');

  /** Both panels (side by side) on one colour scale: the range over both. */
  function drawPanel(pn, range) {
    if (!pn.resp) return;
    const metric = pn.resp.metric || opts.metric;
    const radius = pn.resp.radius_m ?? opts.radius;
    const r = drawHemisphere(pn.plot, pn.resp, {
      step: opts.step, observers, chosen: state.observer, title: `${metricName(metric)} on the hemisphere at r = ${fmt(radius)} m`,
      unit: unitOf(metric), legend: [metricName(metric), ...unitOf(metric).replace('dB(A) re', 'dB(A)|re').split('|'), `r = ${fmt(radius)} m`],
      range, onPick: (o) => pick(o),
    });
    pn.plot.dataset.thresholds = r.thresholds.join(',');
    pn.plot.dataset.metric = metric;
  }
  function render() {
    const both = compare && panelA.resp && panelB.resp && panelA.seq === panelB.seq;
    let range = null;
    if (both) {
      const v = [panelA.resp, panelB.resp].flatMap((r) => r.levels_db.flat()).filter((x) => x !== null && Number.isFinite(+x)).map(Number);
      range = [Math.min(...v), Math.max(...v)];
      const mA = panelA.resp.metric || opts.metric, mB = panelB.resp.metric || opts.metric;
      shareNote.textContent = (mA === mB ? `Panels A and B: ${metricName(mA)} at r = ${fmt(panelA.resp.radius_m)} m` + 
        (panelA.resp.radius_m !== panelB.resp.radius_m ? ` and ${fmt(panelB.resp.radius_m)} m` : '') + `, one colour scale (${fmt(range[0], 3)}–${fmt(range[1], 3)} ${unitOf(mA)}).`
        : `Panel A shows ${metricName(mA)}, panel B ${metricName(mB)}: not comparable.`) +
        (methodB === 'conventional' && !['oaspl', 'dba'].includes(opts.metric) ? '' : '');
    } else if (!compare) shareNote.textContent = '';
    drawPanel(panelA, range);
    if (compare) drawPanel(panelB, range);
  }

  async function redraw() {
    if (!state.modelId) return;
    const my = ++seq;
    live.textContent = 'computing…';
    const flight = opts.input === 'flight' ? flightEd.get() : null;
    panelA.caption.textContent = flight ? `A: flight ${flightEd.summary()}` : `A: ${edA.summary()}`;
    const jobs = [fill(panelA, edA.get(), 'physics', my, flight)];
    if (compare) {
      panelB.caption.textContent = `B: ${edB.summary()}${methodB === 'conventional' ? ' — conventional interpolation' : ''}`;
      jobs.push(fill(panelB, edB.get(), methodB, my));
    }
    await Promise.all(jobs);
    if (my === seq) live.textContent = `drawn ${new Date().toLocaleTimeString()}`;
  }

  /** The condition the server used (trimmed from the flight, or as given) and whether the
   * model extrapolates there. */
  function showUsed(resp, fromFlight) {
    if (!resp.condition) { used.textContent = ''; return; }
    used.replaceChildren(...usedConditionText(resp, fromFlight));
    used.classList.toggle('extrapolated', !!resp.extrapolated);
    used.dataset.extrapolated = resp.extrapolated === undefined ? '' : String(!!resp.extrapolated);
    if (fromFlight) {
      // the trimmed condition becomes condition A (and the starting point of B)
      const c = resp.condition;
      edA.set({ mu: c.mu, mach_hover: c.mach_hover, ct: c.ct, lambda: c.lambda });
      set({ condition: edA.get() });
    }
  }

  function pick(o) {
    const ds = state.datasetId ? { dataset_id: state.datasetId, condition_index: state.conditionIndex } : {};
    set({ observer: { ...o, radius_m: o.radius_m || opts.radius, ...ds } });
    location.hash = '#/timehistory';
  }

  const dsNote = () => document.getElementById('hemi-dsnote') || { textContent: '' };
  /** One rotor: the same stored rotor, or the same name and radius (a dataset stores its own
   * copy of the rotor it was measured on). */
  function sameRotor(m, ds) {
    if (!m || !ds) return true;
    if (m.rotor_id !== undefined && String(m.rotor_id) === String(ds.rotor_id)) return true;
    const a = m.rotor || {}, b = ds.rotor || {};
    return !!a.name && a.name === b.name && Math.abs((a.radius_m || 0) - (b.radius_m || 0)) <= 1e-3 * Math.max(a.radius_m || 0, b.radius_m || 0);
  }
  const defaultRadius = (m) => +(m.rotor.radius_m * 3.4).toFixed(2);
  function setRadius(r) { opts.radius = r; rF.input.value = String(r); }

  async function chooseModel(id, keepCondition = false) {
    const tok = modelReq.next(); // a slower answer for a model chosen before must not win
    set({ modelId: id ? +id || id : null });
    if (!id) return;
    let m;
    try { m = await cached(`/models/${id}`); } catch (e) {
      if (!tok.current()) return;
      panelA.err.replaceChildren(problemBox(e, `GET /models/${id}`));
      return;
    }
    if (!tok.current()) return;
    model = m;
    const pt = (m.points || [])[0];
    if (!keepCondition && pt && pt.condition) {
      const c = { mu: pt.condition.mu, mach_hover: pt.condition.mach_hover, ct: pt.condition.ct, lambda: pt.condition.lambda };
      edA.set(c); edB.set(c); set({ condition: edA.get() });
    }
    if (m.rotor) flightEd.rotor(m.rotor);
    // the microphones of a dataset belong to its rotor: with a model of another rotor they go
    if (dataset && !sameRotor(m, dataset)) {
      dsNote().textContent = `Dataset ${dataset.id} was measured on ${dataset.rotor?.name || 'another rotor'}, not on model ${m.id}'s ${m.rotor?.name || 'rotor'}: ` +
        'its microphones are no longer shown.';
      datasetReq.cancel();
      dataset = null; observers = [];
      dsSel.select.value = ''; condSel.el.hidden = true;
      set({ datasetId: null, conditionIndex: 0 });
    }
    // the radius: the dataset's microphones', else one for this model's rotor (never the last model's)
    if (dataset && observers.length && observers[0].radius_m) setRadius(+observers[0].radius_m.toFixed(3));
    else if (m.rotor && m.rotor.radius_m) setRadius(defaultRadius(m));
    redraw();
  }

  async function chooseDataset(id) {
    const tok = datasetReq.next();
    set({ datasetId: id || null, conditionIndex: 0 });
    observers = []; dataset = null;
    dsNote().textContent = '';
    condSel.el.hidden = !id;
    if (!id) { if (model) setRadius(defaultRadius(model)); render(); return; }
    let ds;
    try { ds = await cached(`/datasets/${id}`); } catch (e) {
      if (tok.current()) panelA.err.replaceChildren(problemBox(e, `GET /datasets/${id}`));
      return;
    }
    if (!tok.current()) return;
    dataset = ds;
    condSel.select.replaceChildren(...ds.conditions.map((c, k) => h('option', { value: String(k), text: c.label || `condition ${k + 1}` })));
    if (model && !sameRotor(model, ds)) {
      // a model of the dataset's rotor: one identified from it, else the newest of that rotor
      const ms = await loadModels();
      let found = ms.find((m) => String(m.dataset_id) === String(ds.id));
      if (!found) {
        for (const m of ms) {
          let full = null;
          try { full = await cached(`/models/${m.id}`); } catch { full = null; }
          if (full && sameRotor(full, ds)) { found = m; break; }
        }
      }
      if (!tok.current()) return;
      if (found) {
        dsNote().textContent = `Dataset ${ds.id} was measured on ${ds.rotor?.name || 'its rotor'}: model ${found.id} of that rotor chosen (model ${model.id} is of ${model.rotor?.name || 'another rotor'}).`;
        modelSel.select.value = String(found.id);
        await chooseModel(found.id, true);
        if (!tok.current()) return;
      } else {
        dsNote().textContent = `No model of dataset ${ds.id}'s rotor (${ds.rotor?.name || '—'}): its microphones are marked, but the levels are model ${model.id}'s (${model.rotor?.name || 'another rotor'}).`;
      }
    }
    chooseCondition(0, ds);
  }

  function chooseCondition(k, ds) {
    ds = ds || dataset;
    if (!ds) return;
    set({ conditionIndex: k });
    condSel.select.value = String(k);
    observers = observersOf(ds, k);
    const c = ds.conditions[k];
    if (c && c.condition) { edA.set(c.condition); set({ condition: edA.get() }); }
    if (observers.length && observers[0].radius_m) setRadius(+observers[0].radius_m.toFixed(3));
    redraw();
  }

  async function init() {
    let models = [], datasets = [];
    try { models = await loadModels(); } catch (e) { panelA.err.replaceChildren(problemBox(e, 'GET /models')); }
    try { datasets = await loadDatasets(); } catch (e) { panelA.err.appendChild(problemBox(e, 'GET /datasets')); }
    modelSel.select.replaceChildren(...models.map((m) => h('option', { value: String(m.id), text: `${m.id} — ${m.name}` })));
    dsSel.select.replaceChildren(h('option', { value: '', text: '— none —' }),
      ...datasets.map((d) => h('option', { value: String(d.id), text: `${d.id} — ${d.name}` })));
    if (!models.length) { live.textContent = 'no models yet: identify one first'; return; }
    const id = state.modelId && models.some((m) => String(m.id) === String(state.modelId)) ? state.modelId : models[models.length - 1].id;
    modelSel.select.value = String(id);
    if (state.datasetId) { dsSel.select.value = String(state.datasetId); await chooseModel(id, true); chooseDataset(state.datasetId); }
    else await chooseModel(id);
  }

  let started = false;
  return {
    show() {
      if (!started) { started = true; init(); measured.refresh(); return; }
      // another view may have changed the model or dataset
      if (state.modelId && modelSel.select.value !== String(state.modelId)) { modelSel.select.value = String(state.modelId); chooseModel(state.modelId); }
      else render();
    },
  };
}

