// timehistory.js — the Time histories view: POST /timehistory for one observer (chosen on the
// hemisphere or typed in), the modelled pressure over one revolution with its components, in
// milliseconds or in blade 1's azimuth ψ; the measured record and the residual when the
// observer is a measured one; the spectrum by harmonic as bars (one per harmonic, nothing drawn
// between them); which identified point of the model was used; downloads (CSV, JSON).
// Each compute carries a token: an answer for an observer chosen before is dropped.
import { h, numberField, selectField, fmt, table } from './dom.js';
import { post, problemBox, latest, isAbort, saveBlob } from './api.js';
import { state, set, cached, loadModels, METRICS } from './state.js';
import { conditionEditor } from './condition.js';
import { lineChart } from './charts.js';
import { harmonics, metricsOf, resample } from './signal.js';

/** One revolution as CSV: a # header (what, where, which point), then t (ms), blade 1's
 * azimuth ψ (°), the pressure, its components and the measured record, in Pa. */
export function timeHistoryCsv(resp, r, meta, measured) {
  const N = r.pressure_pa.length;
  const T = resp.period_s;
  const comps = Object.entries(r.components || {}).filter(([, v]) => Array.isArray(v) && v.length === N);
  const lines = [
    `# FRAME time history: one revolution, ${N} samples, period ${T} s; t = 0 when blade 1 passes psi = 0 (received time)`,
    `# model_id: ${resp.model_id ?? meta.modelId}; point_id: ${resp.point_id ?? ''}${meta.pointLabel ? ' (' + meta.pointLabel + ')' : ''}; estimator: ${resp.estimator ?? ''}; point_distance: ${resp.point_distance ?? ''}`,
    `# observer: ${r.label ?? ''} azimuth_deg=${r.azimuth_deg} elevation_deg=${r.elevation_deg} radius_m=${r.radius_m}`,
    `# condition: ${JSON.stringify(resp.condition || {})}`,
    ['t_ms', 'psi_deg', 'pressure_pa', ...comps.map(([k]) => `${k}_pa`), ...(measured ? ['measured_pa'] : [])].join(','),
  ];
  for (let k = 0; k < N; k++) {
    const t = r.time_s && r.time_s.length === N ? r.time_s[k] : k * T / N;
    lines.push([+(t * 1000).toFixed(6), +(360 * k / N).toFixed(6), r.pressure_pa[k], ...comps.map(([, v]) => v[k]), ...(measured ? [measured[k]] : [])].join(','));
  }
  return lines.join('\n') + '\n';
}

export function mountTimeHistory(root) {
  let lastKey = null;
  const modelSel = selectField('Model', [], { id: 'th-model', onChange: (v) => { set({ modelId: +v || v }); compute(); } });
  const labelF = h('input', { type: 'text', id: 'th-label', value: '', maxlength: '64' });
  const azF = numberField('Azimuth φ (°)', 150, { id: 'th-az', min: -360, max: 360 });
  const elF = numberField('Elevation θ (°, below +)', 30, { id: 'th-el', min: -90, max: 90 });
  const rF = numberField('Radius r (m)', 30, { id: 'th-r', min: 0.01 });
  const nF = numberField('Samples per revolution', 1024, { id: 'th-samples', min: 16, max: 16384, step: 1 });
  const axisSel = selectField('Time axis', [['ms', 'time t (ms)'], ['psi', 'blade 1 azimuth ψ (°)']], { id: 'th-axis', onChange: () => { if (last) draw(last.resp, last.measured); } });
  const ed = conditionEditor('Condition', state.condition, (c) => set({ condition: c }));
  const go = h('button.primary', { type: 'button', id: 'th-compute', text: 'Compute time history', on: { click: () => { state.observer = { ...readObserver(), measured: null }; compute(); } } });
  const errs = h('div.errors');
  const heading = h('h3#th-heading');
  const usedEl = h('p.note.used#th-used', { role: 'status', 'aria-live': 'polite' });
  const status = h('p.note', { role: 'status', 'aria-live': 'polite' });
  const cPressure = h('div.chart#th-pressure');
  const cResidual = h('div.chart#th-residual');
  const cSpectrum = h('div.chart#th-spectrum');
  const metricsBox = h('div#th-metrics');
  const dlErr = h('div.errors');
  const dlCsv = h('button', { type: 'button', id: 'th-download-csv', text: 'Download CSV', disabled: true });
  const dlJson = h('button', { type: 'button', id: 'th-download-json', text: 'Download JSON', disabled: true });

  root.append(
    h('h2', 'Time histories'),
    h('p.note', 'One rotor revolution of acoustic pressure at an observer moving with the hub; t = 0 when blade 1 passes ψ = 0 (received time: ' +
      'the propagation delay is in the signal). Pick an observer on the Hemisphere view, or type a direction.'),
    h('div.card',
      h('div.controls', modelSel.el, h('div.field', h('label', { for: 'th-label' }, 'Observer label'), labelF), azF.el, elF.el, rF.el, nF.el, axisSel.el),
      ed.el, h('div.controls', go)),
    status, errs, heading, usedEl, h('div.controls', dlCsv, dlJson), dlErr, cPressure, cResidual, cSpectrum, metricsBox);

  let last = null; // { resp, measured, meta } of the view as drawn
  const req = latest();
  dlCsv.addEventListener('click', () => {
    if (!last) return;
    const r = last.resp.observers[0];
    const meas = last.measured ? resample(last.measured.pressure_pa, r.pressure_pa.length) : null;
    saveBlob(timeHistoryCsv(last.resp, r, last.meta, meas), `frame-timehistory-model${last.meta.modelId}-${(r.label || 'observer').replace(/[^\w.-]+/g, '_')}.csv`, 'text/csv');
  });
  dlJson.addEventListener('click', () => {
    if (!last) return;
    const r = last.resp.observers[0];
    saveBlob(JSON.stringify(last.resp, null, 1), `frame-timehistory-model${last.meta.modelId}-${(r.label || 'observer').replace(/[^\w.-]+/g, '_')}.json`, 'application/json');
  });

  function readObserver() {
    return { label: labelF.value || undefined, azimuth_deg: +azF.input.value, elevation_deg: +elF.input.value, radius_m: +rF.input.value };
  }

  async function compute() {
    if (!state.modelId) { status.textContent = 'choose a model'; return; }
    const o = state.observer || readObserver();
    const measured = o.measured;
    const samples = measured ? Math.min(16384, Math.max(16, measured.pressure_pa.length)) : +nF.input.value || 1024;
    const obs = { azimuth_deg: o.azimuth_deg, elevation_deg: o.elevation_deg, radius_m: o.radius_m };
    if (o.label) obs.label = String(o.label).slice(0, 64);
    const modelId = state.modelId;
    const body = { model_id: modelId, condition: ed.get(), observers: [obs], samples };
    const tok = req.next();
    errs.replaceChildren();
    last = null; dlCsv.disabled = true; dlJson.disabled = true; usedEl.textContent = '';
    heading.textContent = `${o.label || 'observer'} — φ ${fmt(o.azimuth_deg)}°, θ ${fmt(o.elevation_deg)}°, r ${fmt(o.radius_m)} m` +
      (measured ? ' (measured)' : '');
    status.textContent = 'computing…';
    let resp;
    try {
      resp = await post('/timehistory', body, { signal: tok.signal });
    } catch (e) {
      if (isAbort(e) || !tok.current()) return;
      status.textContent = '';
      errs.appendChild(problemBox(e, 'POST /timehistory'));
      for (const c of [cPressure, cResidual, cSpectrum, metricsBox]) c.replaceChildren();
      // the measured record can still be shown on its own
      if (measured) drawMeasuredOnly(measured);
      return;
    }
    if (!tok.current()) return;
    let model = null;
    try { model = await cached(`/models/${modelId}`); } catch { model = null; }
    if (!tok.current()) return;
    status.textContent = `computed ${new Date().toLocaleTimeString()}`;
    const pt = model && resp.point_id !== undefined ? (model.points || []).find((p) => String(p.id) === String(resp.point_id)) : null;
    last = { resp, measured, meta: { modelId, pointLabel: pt ? pt.label : null }, model };
    showUsed(resp, pt, model);
    dlCsv.disabled = false; dlJson.disabled = false;
    draw(resp, measured);
  }

  /** Which of the model's identified points the server used, how far the condition is from it. */
  function showUsed(resp, pt, model) {
    const r = resp.observers[0];
    const c = pt && pt.condition;
    usedEl.replaceChildren(h('strong', 'Computed: '), `model ${resp.model_id ?? model?.id ?? '—'}, ` +
      (resp.point_id !== undefined ? `identified point ${pt && pt.label ? `“${pt.label}” ` : ''}(id ${resp.point_id})` : 'parameters as given') +
      (c ? ` at μ ${fmt(c.mu)}, λ ${fmt(c.lambda)}` : '') +
      (resp.estimator ? `, estimator ${resp.estimator}` : '') +
      (Number.isFinite(resp.point_distance) ? `, scaled distance from the condition ${fmt(resp.point_distance, 3)}` : '') +
      ` — observer φ ${fmt(r.azimuth_deg)}°, θ ${fmt(r.elevation_deg)}°, r ${fmt(r.radius_m)} m; T = ${fmt(resp.period_s * 1000)} ms, ${r.pressure_pa.length} samples.`);
    usedEl.dataset.pointId = resp.point_id === undefined ? '' : String(resp.point_id);
  }

  function axis(N, T, time) {
    if (axisSel.select.value === 'psi') return { x: [...Array(N).keys()].map((k) => 360 * k / N), label: 'blade 1 azimuth ψ (°)' };
    return { x: time && time.length === N ? time.map((t) => t * 1000) : [...Array(N).keys()].map((k) => k * T * 1000 / N), label: 't (ms)' };
  }

  function drawMeasuredOnly(m) {
    const N = m.pressure_pa.length;
    const T = m.sample_rate_hz ? N / m.sample_rate_hz : 1;
    const ax = axis(N, T, null);
    lineChart(cPressure, { title: 'Measured pressure over one revolution', x: ax.x, xLabel: ax.label, yLabel: 'p (Pa)',
      series: [{ label: 'measured', values: m.pressure_pa }] });
  }

  async function draw(resp, measured) {
    const r = resp.observers[0];
    const N = r.pressure_pa.length;
    const T = resp.period_s || (resp.sample_rate_hz ? N / resp.sample_rate_hz : 1);
    const ax = axis(N, T, r.time_s);
    const series = [{ label: 'modelled', values: r.pressure_pa, width: 2 }];
    let meas = null;
    if (measured) {
      meas = resample(measured.pressure_pa, N);
      series.unshift({ label: 'measured', values: meas, width: 2, color: '#7f7f7f', dash: [] });
    }
    for (const [name, v] of Object.entries(r.components || {})) if (Array.isArray(v) && v.length === N) series.push({ label: name, values: v, width: 1 });
    lineChart(cPressure, { title: `Pressure over one revolution (T = ${fmt(T * 1000)} ms)`, x: ax.x, xLabel: ax.label, yLabel: 'p (Pa)', series });

    if (meas) {
      const res = meas.map((v, k) => v - r.pressure_pa[k]);
      lineChart(cResidual, { title: 'Residual: measured − modelled', x: ax.x, xLabel: ax.label, yLabel: 'Δp (Pa)', height: 180,
        series: [{ label: 'residual', values: res, color: '#d55e00', dash: [] }] });
    } else cResidual.replaceChildren(h('p.note', 'No measured record at this observer: no residual.'));

    const blades = (last && last.model && last.model.rotor && last.model.rotor.blades) || 2;
    const K = Math.min(Math.floor(N / 2), 40 * blades);
    const hm = r.harmonics && r.harmonics.level_db ? r.harmonics : harmonics(r.pressure_pa, K);
    const k = Math.min(K, hm.level_db.length);
    const sx = hm.harmonic.slice(0, k);
    // one bar per harmonic (modelled left of n, measured right of it): a harmonic spectrum has
    // nothing between harmonics, so no line joins them
    const sSeries = [{ label: 'modelled', values: hm.level_db.slice(0, k).map(clip), bars: { size: meas ? 0.36 : 0.5, align: meas ? -1 : 0 }, color: '#0072b2' }];
    if (meas) sSeries.push({ label: 'measured', values: harmonics(meas, k).level_db.map(clip), bars: { size: 0.36, align: 1 }, color: '#000000', dash: [] });
    lineChart(cSpectrum, { title: 'Spectrum by harmonic of the rotor frequency (bars: one per harmonic)', x: sx, xLabel: 'harmonic n (per rev)', yLabel: 'L (dB re 20 µPa)',
      series: sSeries, integerX: true });

    const mm = r.metrics || {};
    const mx = meas ? metricsOf(meas, blades) : {};
    const rows = METRICS.concat([['peak_to_peak', 'peak-to-peak (Pa)']]).map(([key, name]) => {
      const f = key === 'peak_to_peak' ? 'peak_to_peak_pa' : key === 'dba' ? 'dba' : `${key}_db`;
      const a = mm[f], b = mx[f];
      return [name, a, b, a !== undefined && b !== undefined ? a - b : undefined];
    });
    metricsBox.replaceChildren(h('h3', 'Metrics'), h('p.note', 'Levels in dB re 20 µPa (dBA A-weighted), peak-to-peak in Pa.'),
      table(['metric', 'modelled', 'measured', 'modelled − measured'], rows, { numeric: [1, 2, 3], caption: 'metrics' }));
  }
  const clip = (v) => (Number.isFinite(v) ? Math.max(v, 0) : null);

  async function fillModels() {
    try {
      const models = await loadModels();
      modelSel.select.replaceChildren(...models.map((m) => h('option', { value: String(m.id), text: `${m.id} — ${m.name}` })));
      if (!state.modelId && models.length) set({ modelId: models[models.length - 1].id });
      if (state.modelId) modelSel.select.value = String(state.modelId);
    } catch (e) { errs.appendChild(problemBox(e, 'GET /models')); }
  }

  return {
    async show() {
      await fillModels();
      ed.set(state.condition);
      const o = state.observer;
      if (o) {
        labelF.value = o.label || '';
        azF.input.value = String(o.azimuth_deg); elF.input.value = String(o.elevation_deg); rF.input.value = String(o.radius_m);
      }
      const key = JSON.stringify([state.modelId, state.condition, o && [o.label, o.azimuth_deg, o.elevation_deg, o.radius_m]]);
      if (o && key !== lastKey) { lastKey = key; compute(); }
    },
  };
}
