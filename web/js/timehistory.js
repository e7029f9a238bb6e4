// timehistory.js — the Time histories view: POST /timehistory for one observer (chosen on the
// hemisphere or typed in), the modelled pressure over one revolution with its components,
// the measured record and the residual when the observer is a measured one, and spectra by
// harmonic (the response's `harmonics` when present, a DFT of the revolution otherwise).
import { h, numberField, selectField, fmt, table } from './dom.js';
import { post, problemBox } from './api.js';
import { state, set, cached, loadModels, METRICS } from './state.js';
import { conditionEditor } from './condition.js';
import { lineChart } from './charts.js';
import { harmonics, metricsOf, resample } from './signal.js';

export function mountTimeHistory(root) {
  let lastKey = null;
  const modelSel = selectField('Model', [], { id: 'th-model', onChange: (v) => { set({ modelId: +v || v }); compute(); } });
  const labelF = h('input', { type: 'text', id: 'th-label', value: '', maxlength: '64' });
  const azF = numberField('Azimuth φ (°)', 150, { id: 'th-az', min: -360, max: 360 });
  const elF = numberField('Elevation θ (°, below +)', 30, { id: 'th-el', min: -90, max: 90 });
  const rF = numberField('Radius r (m)', 30, { id: 'th-r', min: 0.01 });
  const nF = numberField('Samples per revolution', 1024, { id: 'th-samples', min: 16, max: 16384, step: 1 });
  const ed = conditionEditor('Condition', state.condition, (c) => set({ condition: c }));
  const go = h('button.primary', { type: 'button', id: 'th-compute', text: 'Compute time history', on: { click: () => { state.observer = { ...readObserver(), measured: null }; compute(); } } });
  const errs = h('div.errors');
  const heading = h('h3#th-heading');
  const status = h('p.note', { role: 'status', 'aria-live': 'polite' });
  const cPressure = h('div.chart#th-pressure');
  const cResidual = h('div.chart#th-residual');
  const cSpectrum = h('div.chart#th-spectrum');
  const metricsBox = h('div#th-metrics');

  root.append(
    h('h2', 'Time histories'),
    h('p.note', 'One rotor revolution of acoustic pressure at an observer moving with the hub; t = 0 when blade 1 passes ψ = 0. ' +
      'Pick an observer on the Hemisphere view, or type a direction.'),
    h('div.card',
      h('div.controls', modelSel.el, h('div.field', h('label', { for: 'th-label' }, 'Observer label'), labelF), azF.el, elF.el, rF.el, nF.el),
      ed.el, h('div.controls', go)),
    status, errs, heading, cPressure, cResidual, h('div.grid2', cSpectrum, metricsBox));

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
    const body = { model_id: state.modelId, condition: ed.get(), observers: [obs], samples };
    errs.replaceChildren();
    heading.textContent = `${o.label || 'observer'} — φ ${fmt(o.azimuth_deg)}°, θ ${fmt(o.elevation_deg)}°, r ${fmt(o.radius_m)} m` +
      (measured ? ' (measured)' : '');
    status.textContent = 'computing…';
    let resp;
    try {
      resp = await post('/timehistory', body);
    } catch (e) {
      status.textContent = '';
      errs.appendChild(problemBox(e, 'POST /timehistory'));
      for (const c of [cPressure, cResidual, cSpectrum, metricsBox]) c.replaceChildren();
      // the measured record can still be shown on its own
      if (measured) drawMeasuredOnly(measured);
      return;
    }
    status.textContent = `computed ${new Date().toLocaleTimeString()}`;
    draw(resp, measured);
  }

  function drawMeasuredOnly(m) {
    const N = m.pressure_pa.length;
    const t = m.pressure_pa.map((_, k) => k / N);
    lineChart(cPressure, { title: 'Measured pressure over one revolution', x: t, xLabel: 't / T', yLabel: 'p (Pa)',
      series: [{ label: 'measured', values: m.pressure_pa }] });
  }

  async function draw(resp, measured) {
    const r = resp.observers[0];
    const N = r.pressure_pa.length;
    const T = resp.period_s || (resp.sample_rate_hz ? N / resp.sample_rate_hz : 1);
    const x = r.time_s && r.time_s.length === N ? r.time_s.map((t) => t / T) : r.pressure_pa.map((_, k) => k / N);
    const series = [{ label: 'modelled', values: r.pressure_pa, width: 2 }];
    let meas = null;
    if (measured) {
      meas = resample(measured.pressure_pa, N);
      series.unshift({ label: 'measured', values: meas, width: 2, color: '#7f7f7f', dash: [] });
    }
    for (const [name, v] of Object.entries(r.components || {})) if (Array.isArray(v) && v.length === N) series.push({ label: name, values: v, width: 1 });
    lineChart(cPressure, { title: 'Pressure over one revolution', x, xLabel: 't / T', yLabel: 'p (Pa)', series });

    if (meas) {
      const res = meas.map((v, k) => v - r.pressure_pa[k]);
      lineChart(cResidual, { title: 'Residual: measured − modelled', x, xLabel: 't / T', yLabel: 'Δp (Pa)', height: 180,
        series: [{ label: 'residual', values: res, color: '#d55e00', dash: [] }] });
    } else cResidual.replaceChildren(h('p.note', 'No measured record at this observer: no residual.'));

    let blades = 2;
    try { const m = await cached(`/models/${state.modelId}`); blades = (m.rotor && m.rotor.blades) || 2; } catch { /* keep 2 */ }
    const K = Math.min(Math.floor(N / 2), 40 * blades);
    const hm = r.harmonics && r.harmonics.level_db ? r.harmonics : harmonics(r.pressure_pa, K);
    const k = Math.min(K, hm.level_db.length);
    const sx = hm.harmonic.slice(0, k);
    const sSeries = [{ label: 'modelled', values: hm.level_db.slice(0, k).map(clip), bars: true, color: '#0072b2' }];
    if (meas) sSeries.push({ label: 'measured', values: harmonics(meas, k).level_db.map(clip), points: true, color: '#000000', dash: [] });
    lineChart(cSpectrum, { title: 'Spectrum by harmonic of the rotor frequency', x: sx, xLabel: 'harmonic n (per rev)', yLabel: 'L (dB)', series: sSeries });

    const mm = r.metrics || {};
    const mx = meas ? metricsOf(meas, blades) : {};
    const rows = METRICS.concat([['peak_to_peak', 'peak-to-peak (Pa)']]).map(([key, name]) => {
      const f = key === 'peak_to_peak' ? 'peak_to_peak_pa' : key === 'dba' ? 'dba' : `${key}_db`;
      const a = mm[f], b = mx[f];
      return [name, a, b, a !== undefined && b !== undefined ? a - b : undefined];
    });
    metricsBox.replaceChildren(h('h3', 'Metrics'), table(['metric', 'modelled', 'measured', 'modelled − measured'], rows, { numeric: [1, 2, 3], caption: 'metrics' }));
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
