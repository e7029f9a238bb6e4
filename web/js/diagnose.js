// diagnose.js — Diagnose and fix: where the model fails against a dataset
// (GET /models/{id}/compare), which missing effects explain the residual
// (GET /models/{id}/diagnose), "add this effect and re-identify" (POST /identify with
// parent_model_id and the effect switched on), and the lineage with its error falling
// version by version (GET /models/{id}/history).
// Nothing runs on opening the view (a diagnosis is seconds of server time): the user picks the
// pair and clicks. Every request carries a token (api.js latest()): a late answer to an older
// pair is dropped, never drawn under a newer selection.
import { h, selectField, numberField, table, fmt } from './dom.js';
import { get, post, problemBox, latest, isAbort } from './api.js';
import { state, set, cached, loadModels, loadDatasets, loadEffects, uncache, modelDatasets, datasetRotorName, knownRotorName } from './state.js';
import { lineChart } from './charts.js';
import { jobPanel, numOrStr } from './identify.js';
import { effectTags } from './models.js';
import { measurementViews, measurementConditions } from './measureviews.js';

const METRIC_KEYS = [['bvispl_db', 'BVISPL'], ['oaspl_db', 'OASPL'], ['lfspl_db', 'LFSPL'], ['dba', 'dBA'], ['peak_to_peak_pa', 'peak-to-peak']];

/** Per-microphone RMS figures of a comparison: each record's residual RMS over the revolution
 * (√ mean r²), then the RMS of those over the records; the same for the records' noise_pa. */
export function perMicrophone(c) {
  const recs = [];
  for (const k of c.conditions || []) for (const o of k.observers || []) {
    const r = o.residual_pa;
    if (!Array.isArray(r) || !r.length) continue;
    recs.push({ label: `${k.label ? k.label + ' / ' : ''}${o.label || ''}`, rms: Math.sqrt(r.reduce((s, v) => s + v * v, 0) / r.length),
      noise: Number.isFinite(o.noise_pa) ? o.noise_pa : null });
  }
  if (!recs.length) return null;
  const rms = Math.sqrt(recs.reduce((s, x) => s + x.rms * x.rms, 0) / recs.length);
  const worst = recs.reduce((a, b) => (b.rms > a.rms ? b : a));
  const nz = recs.filter((x) => x.noise !== null);
  const noise = nz.length ? Math.sqrt(nz.reduce((s, x) => s + x.noise * x.noise, 0) / nz.length) : null;
  return { n: recs.length, rms, worst, noise };
}

export function mountDiagnose(root) {
  const modelSel = selectField('Model', [], { id: 'dx-model' });
  const dsSel = selectField('Dataset', [], { id: 'dx-dataset' });
  const runBtn = h('button.primary', { type: 'button', id: 'dx-run', text: 'Compare and diagnose' });
  const rotorNote = h('p.note#dx-rotor-note', { role: 'status', 'aria-live': 'polite' });
  // the re-fit starts from the parent and the diagnosis' suggested parameters and searches only
  // the parent's searched parameters plus the new effect's own: a small swarm suffices
  const partF = numberField('Re-identify: particles (blank = server default)', 12, { id: 'dx-particles', min: 4, max: 10000, step: 1 });
  const iterF = numberField('generations', 10, { id: 'dx-iterations', min: 1, max: 100000, step: 1 });
  const stallF = numberField('stop after generations without progress', 5, { id: 'dx-stall', min: 1, max: 100000, step: 1 });
  const status = h('p.note#dx-status', { role: 'status', 'aria-live': 'polite' });
  const compareBox = h('div#dx-compare'), candBox = h('div#dx-candidates'), histBox = h('div#dx-history');
  const trendBox = h('div'), trendChart = h('div.chart#dx-trend'), obsChart = h('div.chart#dx-observer');
  const job = jobPanel('dx-job');
  root.append(h('h2', 'Diagnose and fix'),
    h('p.note', 'Compare a model with a dataset, rank the physical effects it lacks by how much of the residual their signatures explain, ' +
      'add one and re-identify; the history shows the error version by version. Choose the pair, then click "Compare and diagnose".'),
    h('div.card', h('div.controls', modelSel.el, dsSel.el, runBtn), rotorNote, h('div.controls', partF.el, iterF.el, stallF.el)), status,
    h('div.card', h('h3', 'Where the model fails'), compareBox, trendBox, trendChart, obsChart),
    h('div.card', h('h3', 'Candidate effects, best first'), candBox, job.el),
    h('div.card', h('h3', 'Model history'), histBox));
  const req = latest();
  let datasets = [];
  let userEpoch = 0; // bumped by the user's own choice of dataset or click: a pre-selection in flight then yields
  modelSel.select.addEventListener('change', () => { set({ modelId: numOrStr(modelSel.select.value) }); pickDatasetFor(modelSel.select.value); });
  dsSel.select.addEventListener('change', () => { userEpoch++; set({ datasetId: numOrStr(dsSel.select.value) || null }); pairChanged(); });
  runBtn.addEventListener('click', () => { userEpoch++; run(); });

  /** The selection changed: what is shown belongs to another pair, so it goes (and any answer
   * still on its way is ignored). */
  function pairChanged() {
    req.cancel();
    const mid = modelSel.select.value, did = dsSel.select.value;
    for (const b of [compareBox, candBox, histBox, trendBox, trendChart, obsChart]) b.replaceChildren();
    compareBox.appendChild(h('p.note', mid && did ? `Model ${mid} against dataset ${did}: click "Compare and diagnose".` : 'Choose a model and a dataset.'));
    status.textContent = '';
    checkRotors();
  }

  /** Says whether the model and the dataset are of the same rotor. */
  async function checkRotors() {
    const mid = modelSel.select.value, did = dsSel.select.value;
    rotorNote.textContent = '';
    rotorNote.classList.remove('warning');
    if (!mid || !did) return;
    let m, d;
    try { m = await cached(`/models/${mid}`); } catch { return; }
    const ds = datasets.find((x) => String(x.id) === String(did));
    if (!ds) return;
    const dname = await datasetRotorName(ds);
    if (modelSel.select.value !== mid || dsSel.select.value !== did) return;
    const mname = m.rotor?.name;
    const same = String(m.rotor_id) === String(ds.rotor_id) || (mname && dname && mname === dname);
    rotorNote.textContent = `Model rotor: ${mname || '—'}; dataset rotor: ${dname || '—'}` +
      (same ? '.' : ' — different rotors: the model cannot explain this dataset; the service refuses or labels such a comparison.');
    rotorNote.classList.toggle('warning', !same);
    rotorNote.dataset.same = String(!!same);
    return d;
  }

  /** Pre-select a dataset the model was identified from (its record names it), else none. */
  async function pickDatasetFor(mid) {
    const epoch = userEpoch;
    let m = null;
    try { m = mid ? await cached(`/models/${mid}`) : null; } catch { m = null; }
    if (modelSel.select.value !== String(mid) || epoch !== userEpoch) return;
    const own = modelDatasets(m).filter((id) => datasets.some((d) => String(d.id) === id));
    if (own.length) { dsSel.select.value = own[0]; set({ datasetId: numOrStr(own[0]) }); }
    else if (!datasets.some((d) => String(d.id) === String(dsSel.select.value))) dsSel.select.value = '';
    pairChanged();
    if (m && !own.length) {
      rotorNote.textContent = '';
      compareBox.replaceChildren(h('p.note', `Model ${mid} names no dataset it was identified from (seeded models have none): choose a dataset of its rotor (${m.rotor?.name || '—'}).`));
      checkRotors();
    }
  }

  async function run() {
    const mid = modelSel.select.value, did = dsSel.select.value;
    if (!mid) return;
    const tok = req.next();
    status.textContent = `model ${mid}${did ? ` against dataset ${did}` : ''}: asking the service…`;
    for (const b of [compareBox, candBox, histBox, trendBox, trendChart, obsChart]) b.replaceChildren();
    compareBox.appendChild(h('p.note.busy', 'comparing'));
    const q = `?dataset=${encodeURIComponent(did)}`;
    const tasks = [history(mid, tok)];
    if (did) { candBox.appendChild(h('p.note.busy', 'diagnosing')); tasks.push(compare(mid, q, tok), diagnose(mid, q, tok)); }
    else { compareBox.replaceChildren(h('p.note', 'Choose a dataset to compare against.')); candBox.replaceChildren(); }
    await Promise.all(tasks);
    if (tok.current()) status.textContent = `model ${mid}${did ? ` against dataset ${did}` : ''}: done`;
  }

  async function compare(mid, q, tok) {
    let c;
    try { c = await get(`/models/${mid}/compare${q}`, { signal: tok.signal }); } catch (e) {
      if (isAbort(e) || !tok.current()) return;
      compareBox.replaceChildren(problemBox(e, 'GET /models/{id}/compare')); return;
    }
    if (!tok.current()) return;
    trendBox.replaceChildren(); trendChart.replaceChildren(); obsChart.replaceChildren();
    const conds = c.conditions || [];
    const sm = c.summary || {};
    const bands = Object.entries(sm.bands || {});
    const pm = perMicrophone(c);
    const p = Number.isFinite(c.p) ? c.p : 2;
    if (!conds.some((k) => (k.observers || []).length)) {
      // levels, section loads, vortex centres only (issue 14): no pressure figures to show
      compareBox.replaceChildren(h('p#dx-error', `Objective per condition (the mean squared misses over their uncertainties, 1 = at the noise): ` +
        conds.map((k) => `${k.label || ''} ${fmt(k.objective)}${k.extrapolated ? ' (model point extrapolated)' : ''}`).join('; ') + '.'),
      c.differences ? h('p.note', `differences: ${c.differences}`) : null);
      const mv0 = measurementViews(measurementConditions(c));
      if (mv0) compareBox.appendChild(mv0);
      return;
    }
    compareBox.replaceChildren(...[
      pm ? h('p.headline#dx-rms', h('strong', `Residual per microphone: RMS ${fmt(pm.rms)} Pa`),
        ` — each record's RMS over the revolution, then the RMS over the ${pm.n} microphone record${pm.n === 1 ? '' : 's'} ` +
        `(largest ${fmt(pm.worst.rms)} Pa at ${pm.worst.label})` +
        (pm.noise !== null ? `; measurement noise per microphone: RMS ${fmt(pm.noise)} Pa.` : '.')) : null,
      h('p', { id: 'dx-error' }, `Fit error ${fmt(c.error)} Pa (p = ${fmt(p)}): the sum over ${conds.length} condition${conds.length === 1 ? '' : 's'} ` +
        `of each condition's ${fmt(p)}-norm over its microphones, so it grows with the number of microphones` +
        (Number.isFinite(c.noise_floor) ? `; the noise floor on that scale is ${fmt(c.noise_floor)} Pa.` : '.')),
      c.rotor_mismatch || c.warning ? h('p.warning', String(c.warning || 'the model and the dataset are of different rotors')) : null,
      sm.text ? h('p#dx-summary', sm.text) : null,
      bands.length ? h('div#dx-bands', h('h3', 'Residual energy by band'), h('ul.bands', bands.map(([b, v]) => {
        const share = Math.max(0, Math.min(1, v.share || 0));
        return h('li', { dataset: { band: b } }, h('span.band-name', b.replace(/_/g, ' ')), h('span.bar', { style: `width:${(share * 8).toFixed(2)}rem`, 'aria-hidden': 'true' }),
          ` ${Math.round(share * 100)} %`);
      }))) : null,
      (sm.worst_observers || []).length ? h('p.note#dx-worst', 'Worst observers (p-norm of the residual): ' + sm.worst_observers.slice(0, 6).map((w) =>
        `${w.observer} (φ ${fmt(w.azimuth_deg)}°, θ ${fmt(w.elevation_deg)}°) ${fmt(w.pnorm_pa)} Pa`).join('; ')) : null,
      table(['condition', 'μ', 'λ', 'error (Pa, p-norm over microphones)', 'extrapolated', 'observers'], conds.map((k) => [k.label || '', k.condition?.mu, k.condition?.lambda, k.error,
        k.extrapolated ? 'yes' : 'no', (k.observers || []).length]), { numeric: [1, 2, 3, 5], caption: 'errors by condition' }),
      (c.failures || []).length ? h('div', h('h3', 'Failures, worst first'), h('ol#dx-failures', (c.failures || []).slice(0, 12).map((f) =>
        h('li', `${f.condition} / ${f.observer}: ${f.what || f.summary || f.metric || ''}`)))) : h('p.note', 'No failures beyond the noise reported per observer and metric.')].filter(Boolean));
    // levels, section loads, vortex centres (issue 14), side by side
    const mv = measurementViews(measurementConditions(c));
    if (mv) compareBox.appendChild(mv);
    // trends: a metric measured against modelled across the conditions, for one observer
    const labels = [...new Set(conds.flatMap((k) => (k.observers || []).map((o) => o.label)))];
    if (!labels.length) return;
    const obsSel = selectField('Observer', labels.map((l) => [l, l]), { id: 'dx-trend-observer' });
    const metSel = selectField('Metric', METRIC_KEYS, { id: 'dx-trend-metric' });
    const condSel = selectField('Condition (time history)', conds.map((k, i) => [i, k.label || `condition ${i + 1}`]), { id: 'dx-th-cond' });
    const drawTrend = () => {
      const lab = obsSel.select.value, m = metSel.select.value;
      const x = [], meas = [], mod = [];
      conds.forEach((k, i) => {
        const o = (k.observers || []).find((v) => v.label === lab);
        x.push(i + 1); meas.push(o && o.measured ? o.measured[m] ?? null : null); mod.push(o && o.modelled ? o.modelled[m] ?? null : null);
      });
      lineChart(trendChart, { title: `${METRIC_KEYS.find((v) => v[0] === m)[1]} trend at ${lab}: measured against modelled`, x, xLabel: 'condition #', integerX: true,
        yLabel: m.endsWith('_pa') ? 'Pa' : 'dB re 20 µPa', height: 220, series: [{ label: 'measured', values: meas, points: true }, { label: 'modelled', values: mod, points: true }] });
      const k = conds[+condSel.select.value] || conds[0];
      const o = (k.observers || []).find((v) => v.label === lab);
      if (o && o.time_s) lineChart(obsChart, { title: `${k.label || ''} / ${lab}: measured, modelled, residual`, x: o.time_s.map((t) => t * 1000), xLabel: 't (ms)', yLabel: 'p (Pa)', height: 220,
        series: [{ label: 'measured', values: o.measured_pa }, { label: 'modelled', values: o.modelled_pa }, { label: 'residual', values: o.residual_pa }] });
      else obsChart.replaceChildren(h('p.note', `${lab} was not measured at this condition.`));
    };
    for (const sel of [obsSel, metSel, condSel]) sel.select.addEventListener('change', drawTrend);
    trendBox.replaceChildren(h('div.controls', obsSel.el, metSel.el, condSel.el));
    drawTrend();
  }

  async function diagnose(mid, q, tok) {
    let d;
    try { d = await get(`/models/${mid}/diagnose${q}`, { signal: tok.signal }); } catch (e) {
      if (isAbort(e) || !tok.current()) return;
      candBox.replaceChildren(problemBox(e, 'GET /models/{id}/diagnose')); return;
    }
    if (!tok.current()) return;
    const cands = d.candidates || [];
    const list = h('ol#dx-candidate-list');
    for (const c of cands) {
      const ev = c.evidence || {};
      const share = Math.max(0, Math.min(1, c.explained_share || 0));
      list.appendChild(h('li.candidate', { dataset: { effect: c.effect } },
        h('strong', c.effect), ' — explains ', h('span.bar', { style: `width:${(share * 8).toFixed(2)}rem`, 'aria-hidden': 'true' }), ` ${Math.round(share * 100)} % of the residual; `,
        `expected error reduction ${Math.round((c.expected_error_reduction || 0) * 100)} %`,
        c.confirmed_error !== undefined ? `; confirmed error ${fmt(c.confirmed_error)} Pa` : '',
        c.confirmed_reduced_chi2 !== undefined ? `; re-fitted with it: χ² ${fmt(c.confirmed_chi2)} (${fmt(c.confirmed_reduced_chi2, 3)} per residual, 1 = the noise)` : '',
        c.measurements ? h('div.note', `levels / loads / vortices: score ${fmt(c.measurements.score)}; ${c.measurements.evidence?.summary || ''}`) : null,
        ev.summary ? h('div.note', ev.summary) : null,
        ev.observers && ev.observers.length ? h('div.note', `observers: ${ev.observers.join(', ')}`) : null,
        ev.harmonics && ev.harmonics.length ? h('div.note', `harmonics: ${ev.harmonics.join(', ')}`) : null,
        ev.suggested_params && Object.keys(ev.suggested_params).length ? h('div.note', 'suggested start: ' +
          Object.entries(ev.suggested_params).map(([k, v]) => `${k} = ${fmt(v)}`).join(', ')) : null,
        c.applicable === false ? h('div.note', 'not applicable to this rotor') :
          h('button', { type: 'button', class: 'add-effect', text: `Add ${c.effect} and re-identify`, on: { click: () => fix(mid, c) } })));
    }
    const u = d.unexplained || {};
    const mres = d.residual_text || d.measurements?.residual_text;
    candBox.replaceChildren(mres ? h('p#dx-measure-residual', `Measurements: the model's residual reads — ${mres}`) : '',
      cands.length ? list : h('p.note', 'No missing effect explains the residual.'),
      Number.isFinite(u.reduced_chi2) ? h('p.note#dx-unexplained', `Unexplained: χ² ${fmt(u.chi2)} over ${fmt(u.degrees_of_freedom)} degrees of freedom ` +
        `(${fmt(u.reduced_chi2, 3)} per residual; 1 = the noise, beyond it above ${fmt(u.threshold_chi2)}) — ${u.summary || ''}`) :
      h('p.note', `Unexplained: ${u.share !== undefined ? Math.round(u.share * 100) + ' %' : '—'}` +
        (u.noise_share !== undefined ? ` (measurement noise ${Math.round(u.noise_share * 100)} %)` : '') + (u.summary ? ` — ${u.summary}` : '')));
  }

  async function fix(mid, cand) {
    const effect = cand.effect;
    let model, catalogue = [];
    try { model = await cached(`/models/${mid}`); } catch (e) { candBox.appendChild(problemBox(e, `GET /models/${mid}`)); return; }
    try { catalogue = await loadEffects(); } catch { catalogue = []; }
    const body = fixRequest(model, cand, catalogue, numOrStr(dsSel.select.value));
    const swarm = {};
    if (partF.input.value) swarm.particles = +partF.input.value;
    if (iterF.input.value) swarm.iterations = +iterF.input.value;
    if (stallF.input.value) swarm.stall_generations = +stallF.input.value;
    if (Object.keys(swarm).length) body.swarm = swarm;
    status.textContent = `re-identifying with ${effect}…`;
    for (const b of candBox.querySelectorAll('button.add-effect')) b.disabled = true;
    try {
      const acc = await post('/identify', body);
      job.start(acc.job_id, {
        onEnd: async (j) => {
          for (const b of candBox.querySelectorAll('button.add-effect')) b.disabled = false;
          if (j && j.state === 'succeeded' && j.model_id) {
            uncache('/models'); await loadModels(true); await fillModels();
            set({ modelId: j.model_id });
            modelSel.select.value = String(j.model_id);
            run();
          }
        },
      });
    } catch (e) {
      for (const b of candBox.querySelectorAll('button.add-effect')) b.disabled = false;
      candBox.appendChild(problemBox(e, 'POST /identify'));
    }
  }

  async function history(mid, tok) {
    let hs;
    try { hs = await get(`/models/${mid}/history`, { signal: tok.signal }); } catch (e) {
      if (isAbort(e) || !tok.current()) return;
      histBox.replaceChildren(problemBox(e, 'GET /models/{id}/history')); return;
    }
    if (!tok.current()) return;
    // the lineage comes this model first, then its parent, …; shown oldest first
    let raw = (hs.versions || []).slice();
    if (raw.every((v) => Number.isFinite(v.version))) raw.sort((a, b) => a.version - b.version); else raw.reverse();
    const vs = raw.map((v, i) => ({ version: v.version ?? i + 1, id: v.id ?? v.model_id, effects: v.effects || {},
      error: v.error ?? v.report?.error ?? null, created: v.created_at, mode: v.mode, name: v.name }));
    const rows = vs.map((v, i) => {
      const prev = vs[i - 1];
      const added = prev ? Object.keys(v.effects).filter((k) => v.effects[k] && !prev.effects[k]) : [];
      return h('tr', h('td.num', String(v.version)), h('td', `${v.id}${v.name ? ' — ' + v.name : ''}`), h('td', added.length ? `+ ${added.join(', ')}` : (i ? '' : 'root')),
        h('td', effectTags(v.effects)), h('td.num', fmt(v.error)));
    });
    const chart = h('div.chart#dx-history-chart');
    const tb = table(['version', 'model', 'change', 'effects', 'error (Pa)'], rows, { caption: 'model history' });
    tb.id = 'dx-history-table';
    histBox.replaceChildren(tb, chart);
    if (vs.some((v) => Number.isFinite(v.error))) {
      lineChart(chart, { title: 'Error version by version', x: vs.map((v) => v.version), xLabel: 'version', yLabel: 'error (Pa)', height: 200, integerX: true,
        series: [{ label: 'fit error', values: vs.map((v) => (Number.isFinite(v.error) ? v.error : null)), points: true }] });
    } else chart.replaceChildren(h('p.note', 'No fit errors recorded for these versions (seeded models carry none).'));
  }

  async function fillModels() {
    const ms = await loadModels();
    modelSel.select.replaceChildren(...ms.map((m) => h('option', { value: String(m.id), text: `${m.id} — ${m.name}` })));
    if (state.modelId) modelSel.select.value = String(state.modelId);
  }
  async function fillDatasets() {
    datasets = await loadDatasets(true);
    dsSel.select.replaceChildren(h('option', { value: '', text: '— none —' }), ...datasets.map((d) =>
      h('option', { value: String(d.id), text: `${d.id} — ${d.name}${knownRotorName(d.rotor_id) ? ` (${knownRotorName(d.rotor_id)})` : ''}` })));
    // the rotor names, as they become known
    for (const d of datasets) datasetRotorName(d).then((n) => {
      const o = dsSel.select.querySelector(`option[value="${d.id}"]`);
      if (o && n) o.textContent = `${d.id} — ${d.name} (${n})`;
    });
  }
  async function init() {
    try { await fillModels(); } catch (e) { status.replaceChildren(problemBox(e, 'GET /models')); }
    try { await fillDatasets(); } catch (e) { status.replaceChildren(problemBox(e, 'GET /datasets')); }
    await pickDatasetFor(modelSel.select.value);
  }
  let started = false;
  return {
    show() {
      if (!started) { started = true; init(); return; }
      if (state.modelId && modelSel.select.value !== String(state.modelId)) { modelSel.select.value = String(state.modelId); pickDatasetFor(modelSel.select.value); }
    },
  };
}

// loading harmonics enter linearly: solved, never searched or started
const LINEAR = /^[TD]\d+[cs]?$/;

/** POST /identify body that adds `cand.effect` to `model` and re-fits it on the dataset: the
 * model's effects plus the new one; as start values the parent's fixed (non-searched)
 * parameters and the diagnosis' `evidence.suggested_params`; searched: the parent's searched
 * parameters plus the new effect's own (from GET /effects). */
export function fixRequest(model, cand, catalogue, datasetId) {
  const effect = cand.effect;
  const body = { dataset_id: datasetId, parent_model_id: model.id, mode: model.mode || 'per_condition',
    effects: { ...(model.effects || {}), [effect]: true }, name: `${model.name || 'model ' + model.id} + ${effect}` };
  const searched = Array.isArray(model.report?.searched) ? model.report.searched : null;
  const params = {};
  const pt = (model.points || [])[0];
  if (pt && pt.params && searched) {
    for (const [k, v] of Object.entries(pt.params)) if (!LINEAR.test(k) && !searched.includes(k) && Number.isFinite(v)) params[k] = v;
  }
  Object.assign(params, (cand.evidence && cand.evidence.suggested_params) || {});
  if (Object.keys(params).length) body.params = params;
  const def = (catalogue || []).find((e) => e.name === effect);
  const own = ((def && def.params) || []).map((p) => p.name).filter((n) => !LINEAR.test(n));
  if (searched) {
    const search = [...new Set([...searched, ...own])];
    if (search.length) body.search = search;
  }
  return body;
}
