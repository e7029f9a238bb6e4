// models.js — Models and datasets: lists with rotors and conditions, details (a model's
// identified parameter values with their units and bounds from GET /effects), data in (a
// dataset file → POST /datasets; flight-test recordings → POST /process, followed as a job)
// and out (a model's record as JSON), and a scatter matrix of the identified points in
// governing-parameter space (μ, M_H, C_T, λ) with the dataset conditions and the current
// condition, so coverage and extrapolation show.
import { h, s, table, fmt } from './dom.js';
import { problemBox, ApiError, latest, isAbort, download } from './api.js';
import { state, set, cached, loadModels, loadDatasets, loadEffects, GOVERNING, datasetRotorName, knownRotorName, uncache } from './state.js';
import { PALETTE } from './charts.js';
import { jobPanel } from './identify.js';

/** POST a file's bytes as JSON (or CSV for .csv) and return the answer; problems as ApiError. */
async function postFile(path, f) {
  const csv = /\.csv$/i.test(f.name) || f.type === 'text/csv';
  const text = await f.text();
  if (!csv) {
    try { JSON.parse(text); } catch (e) {
      throw new ApiError(0, { title: 'Not JSON', detail: `${f.name} is not a JSON document (${e.message}); nothing was sent` }, 'POST', path);
    }
  }
  let res;
  try {
    res = await fetch(path, { method: 'POST', body: text, headers: { 'Content-Type': csv ? 'text/csv' : 'application/json', Accept: 'application/json, application/problem+json' } });
  } catch (e) { throw new ApiError(0, { title: 'Network error', detail: `the service is unreachable (${e.message})` }, 'POST', path); }
  const data = await res.json().catch(() => null);
  if (!res.ok) throw new ApiError(res.status, data, 'POST', path);
  return data;
}

/** Rows (name, value, unit, bounds) of a model point's parameters, described by GET /effects. */
export function paramRows(params, catalogue) {
  const defs = new Map();
  for (const p of catalogue.core_params || []) defs.set(p.name, p);
  for (const e of catalogue.effects || []) for (const p of e.params || []) defs.set(p.name, { ...p, effect: e.name });
  return Object.entries(params || {}).map(([name, v]) => {
    const d = defs.get(name) || {};
    const out = Number.isFinite(v) && Number.isFinite(d.min) && Number.isFinite(d.max) && (v < d.min || v > d.max);
    return { name, value: v, unit: d.unit ?? '', min: d.min, max: d.max, def: d.default, description: d.description || '', out };
  });
}

export function mountModels(root) {
  const errs = h('div.errors');
  const modelsBox = h('div#models-list');
  const modelDetail = h('div#model-detail');
  const datasetsBox = h('div#datasets-list');
  const datasetDetail = h('div#dataset-detail');
  const scatter = h('div.scatter#param-space');
  const refresh = h('button', { type: 'button', text: 'Refresh', on: { click: () => load(true) } });
  // data in: a dataset file, or flight-test recordings to process
  const dsFile = h('input', { type: 'file', id: 'ds-file', name: 'ds-file', accept: '.json,.csv,application/json,text/csv' });
  const dsUpload = h('button.primary', { type: 'button', id: 'ds-upload', text: 'Upload dataset' });
  const dsStatus = h('p.note#ds-status', { role: 'status', 'aria-live': 'polite' });
  const dsErr = h('div.errors#ds-errors');
  const prFile = h('input', { type: 'file', id: 'pr-file', name: 'pr-file', accept: '.json,application/json' });
  const prStart = h('button', { type: 'button', id: 'pr-start', text: 'Process recordings' });
  const prStatus = h('p.note#pr-status', { role: 'status', 'aria-live': 'polite' });
  const prErr = h('div.errors#pr-errors');
  const prJob = jobPanel('pr-job');
  root.append(
    h('h2', 'Models and datasets'), errs,
    h('div.grid2',
      h('div.card', h('h3', 'Identified models'), modelsBox, modelDetail),
      h('div.card', h('h3', 'Measurement datasets'), datasetsBox, datasetDetail)),
    h('div.card#data-in', h('h3', 'Data in'),
      h('p.note', 'A dataset file: JSON as POST /datasets takes it (a DatasetInput, see examples/dataset.json) or CSV with its # header block. ' +
        'Flight-test recordings: a JSON body of POST /process (tracking, attitude, microphones; see examples/flyover.json), processed as a job into a dataset.'),
      h('div.controls', h('div.field', h('label', { for: 'ds-file' }, 'Dataset file (.json or .csv)'), dsFile), dsUpload),
      dsStatus, dsErr,
      h('div.controls', h('div.field', h('label', { for: 'pr-file' }, 'Recordings to process (.json)'), prFile), prStart),
      prStatus, prErr, prJob.el),
    h('div.card', h('h3', 'Coverage in governing-parameter space'),
      h('p.note', 'Filled circles: identified points of the chosen model (grey: other models); hollow squares: conditions of the chosen dataset; ' +
        'cross: the current condition (Hemisphere view). Conditions outside the cloud of identified points are extrapolations.'),
      scatter),
    h('div.controls', refresh));

  dsUpload.addEventListener('click', async () => {
    const f = dsFile.files && dsFile.files[0];
    dsErr.replaceChildren();
    if (!f) { dsStatus.textContent = 'Choose a dataset file first.'; dsFile.focus(); return; }
    dsStatus.textContent = `uploading ${f.name}…`;
    dsUpload.disabled = true;
    try {
      const made = await postFile('/datasets', f);
      dsStatus.textContent = `stored ${f.name} as dataset ${made.id}: ${made.conditions ?? '?'} condition(s), ${made.observers ?? '?'} observer record(s)`;
      uncache('/datasets');
      set({ datasetId: made.id, conditionIndex: 0 });
      await load(true);
    } catch (e) {
      dsStatus.textContent = '';
      dsErr.replaceChildren(problemBox(e, `POST /datasets (${f.name})`));
    } finally { dsUpload.disabled = false; }
  });
  prStart.addEventListener('click', async () => {
    const f = prFile.files && prFile.files[0];
    prErr.replaceChildren();
    if (!f) { prStatus.textContent = 'Choose a recordings file first.'; prFile.focus(); return; }
    prStatus.textContent = `sending ${f.name}…`;
    prStart.disabled = true;
    try {
      const acc = await postFile('/process', f);
      prStatus.textContent = `${f.name}: processing as job ${acc.job_id}`;
      prJob.start(acc.job_id, {
        onEnd: async (j) => {
          if (j && j.state === 'succeeded' && j.dataset_id) {
            prStatus.textContent = `${f.name}: job ${j.id ?? acc.job_id} made dataset ${j.dataset_id}` +
              ((j.result?.warnings || []).length ? ` — ${j.result.warnings.join('; ')}` : '') + (j.result?.assumed_level_tpp ? ' (tip-path plane assumed level)' : '');
            uncache('/datasets');
            set({ datasetId: j.dataset_id, conditionIndex: 0 });
            await load(true);
          } else if (j) prStatus.textContent = `${f.name}: job ${j.id ?? acc.job_id} ${j.state}${j.error ? ': ' + j.error : ''}`;
        },
      });
    } catch (e) {
      prStatus.textContent = '';
      prErr.replaceChildren(problemBox(e, `POST /process (${f.name})`));
    } finally { prStart.disabled = false; }
  });

  const req = latest();
  async function load(force) {
    const tok = req.next();
    errs.replaceChildren();
    let models = [], datasets = [];
    try { models = await loadModels(force); } catch (e) { errs.appendChild(problemBox(e, 'GET /models')); }
    try { datasets = await loadDatasets(force); } catch (e) { errs.appendChild(problemBox(e, 'GET /datasets')); }
    if (!tok.current()) return;
    if (!state.modelId && models.length) set({ modelId: models[models.length - 1].id });
    modelsBox.replaceChildren(models.length ? table(['id', 'name', 'mode', 'effects on', ''], models.map((m) => {
      const tr = h('tr', { class: String(m.id) === String(state.modelId) ? 'selected' : '' },
        h('td', String(m.id)), h('td', m.name || ''), h('td', m.mode || ''),
        h('td', effectTags(m.effects)),
        h('td', h('button', { type: 'button', text: 'Show', 'aria-label': `show model ${m.id}`, on: { click: () => { set({ modelId: m.id }); load(); } } })));
      return tr;
    }), { caption: 'models' }) : h('p.note', 'No models yet.'));
    datasetsBox.replaceChildren(datasets.length ? table(['id', 'name', 'source', 'rotor', 'conditions', 'observers', ''], datasets.map((d) => {
      // the rotor by its name: the summary's, one already known, else read from the dataset
      const rotorCell = h('td.rotor', d.rotor_name || knownRotorName(d.rotor_id) || '…');
      if (!d.rotor_name && !knownRotorName(d.rotor_id)) datasetRotorName(d).then((n) => { rotorCell.textContent = n || '—'; });
      return h('tr', { class: String(d.id) === String(state.datasetId) ? 'selected' : '', dataset: { id: String(d.id) } },
        h('td', String(d.id)), h('td', d.name || ''), h('td', d.source || ''), rotorCell,
        h('td.num', String(d.conditions ?? '')), h('td.num', String(d.observers ?? '')),
        h('td', h('button', { type: 'button', text: 'Show', 'aria-label': `show dataset ${d.id}`, on: { click: () => { set({ datasetId: d.id, conditionIndex: 0 }); load(); } } })));
    }),
    { caption: 'datasets' }) : h('p.note', 'No datasets yet: upload one below (POST /datasets), or process flight-test recordings (POST /process).'));
    await details(models, tok);
  }

  async function details(models, tok) {
    let model = null, dataset = null, all = [], catalogue = null;
    const mid = state.modelId, did = state.datasetId;
    if (mid) {
      try { model = await cached(`/models/${mid}`); } catch (e) { if (tok.current()) modelDetail.replaceChildren(problemBox(e, `GET /models/${mid}`)); }
      try { const effects = await loadEffects(); catalogue = { effects, core_params: state.effectsCore || [] }; } catch { catalogue = null; }
    }
    if (!tok.current()) return;
    if (model) {
      const r = model.rotor || {};
      const dlErr = h('div.errors');
      const dl = h('button', { type: 'button', id: 'model-download', text: 'Download model (JSON)', on: { click: async () => {
        dlErr.replaceChildren();
        try { await download('GET', `/models/${model.id}`, undefined, `frame-model-${model.id}.json`); } catch (e) { dlErr.replaceChildren(problemBox(e, `GET /models/${model.id}`)); }
      } } });
      modelDetail.replaceChildren(
        h('h3', `Model ${model.id}: ${model.name || ''}`),
        h('p', `Mode ${model.mode || '—'}; parent ${model.parent_model_id ?? '—'}; dataset ${model.dataset_id ?? '—'}`),
        h('p', 'Rotor: ', `${r.name || '—'} — ${r.blades ?? '?'} blades, R ${fmt(r.radius_m)} m, chord ${fmt(r.chord_m)} m, t/c ${fmt(r.thickness_ratio)}, twist ${fmt(r.twist_deg)}°`),
        table(['point', 'μ', 'M_H', 'C_T', 'λ', 'fit error (Pa)'], (model.points || []).map((p) => [p.label || String(p.id ?? ''),
          p.condition.mu, p.condition.mach_hover, p.condition.ct, p.condition.lambda, p.error ?? p.fit?.error]), { numeric: [1, 2, 3, 4, 5], caption: 'identified points' }),
        paramsView(model, catalogue),
        h('div.controls',
          h('button', { type: 'button', text: 'Hemisphere of this model', on: { click: () => { set({ modelId: model.id }); location.hash = '#/hemisphere'; } } }),
          h('button', { type: 'button', text: 'Diagnose this model', on: { click: () => { set({ modelId: model.id }); location.hash = '#/diagnose'; } } }),
          dl), dlErr);
    }
    if (did) {
      try { dataset = await cached(`/datasets/${did}`); } catch (e) { if (tok.current()) datasetDetail.replaceChildren(problemBox(e, `GET /datasets/${did}`)); }
    } else datasetDetail.replaceChildren();
    if (!tok.current()) return;
    if (dataset) {
      const r = dataset.rotor || {};
      datasetDetail.replaceChildren(
        h('h3', `Dataset ${dataset.id}: ${dataset.name}`),
        h('p', `Rotor: ${r.name || '—'} — ${r.blades ?? '?'} blades, R ${fmt(r.radius_m)} m`),
        table(['condition', 'μ', 'M_H', 'C_T', 'λ', 'phase', 'observers'], dataset.conditions.map((c) => [c.label || '',
          c.condition?.mu, c.condition?.mach_hover, c.condition?.ct, c.condition?.lambda, c.phase_reference || 'once_per_rev', (c.observers || []).length]),
        { numeric: [1, 2, 3, 4, 6], caption: 'dataset conditions' }),
        h('div.controls', h('button', { type: 'button', text: 'Show its observers on the hemisphere', on: { click: () => { location.hash = '#/hemisphere'; } } })));
    }
    for (const m of models) {
      try { all.push(await cached(`/models/${m.id}`)); } catch { /* listed, not readable */ }
    }
    if (!tok.current()) return;
    drawScatter(all, model, dataset);
  }

  /** The identified parameter values of a point (chosen by a selector): name, value, unit and
   * the identification bounds of GET /effects; values outside their bounds are flagged. */
  function paramsView(model, catalogue) {
    const pts = (model.points || []).filter((p) => p.params);
    if (!pts.length) return h('p.note', 'No parameter values stored for this model.');
    const wrap = h('div#model-params');
    const sid = 'model-params-point';
    const sel = h('select', { id: sid }, ...pts.map((p, k) => h('option', { value: String(k), text: p.label || `point ${p.id ?? k + 1}` })));
    const body = h('div');
    const searched = new Set(model.report?.searched || []);
    const draw = () => {
      const p = pts[+sel.value];
      const rows = paramRows(p.params, catalogue || {});
      body.replaceChildren(table(['parameter', 'value', 'unit', 'bounds (min – max)', 'default', ''], rows.map((r) => h('tr', { dataset: { param: r.name }, class: r.out ? 'out-of-bounds' : '' },
        h('td', h('code', r.name)), h('td.num', fmt(r.value)), h('td', r.unit === '' ? '—' : r.unit),
        h('td.num', Number.isFinite(r.min) ? `${fmt(r.min)} – ${fmt(r.max)}` : 'not in /effects'), h('td.num', fmt(r.def)),
        h('td', { title: r.description }, r.out ? 'outside its bounds' : searched.has(r.name) ? 'identified' : ''))),
      { numeric: [1, 4], caption: 'identified parameter values' }));
    };
    sel.addEventListener('change', draw);
    draw();
    wrap.append(h('h3', 'Identified parameter values'),
      h('div.controls', h('div.field', h('label', { for: sid }, 'Point'), sel)),
      h('p.note', 'Dependent parameters of the point; units and bounds as GET /effects gives them (— : dimensionless); "identified": searched by the swarm.'), body);
    return wrap;
  }

  function drawScatter(all, model, dataset) {
    const P = [];
    for (const m of all) for (const p of m.points || []) P.push({ c: p.condition, own: model && m.id === model.id, label: `${m.id}: ${p.label || ''}` });
    const D = dataset ? dataset.conditions.filter((c) => c.condition).map((c) => ({ c: c.condition, label: c.label })) : [];
    const cur = state.condition;
    const axes = GOVERNING;
    const ext = axes.map((g) => {
      const v = [...P.map((p) => p.c[g.key]), ...D.map((d) => d.c[g.key]), cur[g.key]].filter(Number.isFinite);
      let lo = Math.min(...v), hi = Math.max(...v);
      if (!(hi > lo)) { lo -= Math.abs(lo) * 0.1 + 1e-3; hi += Math.abs(hi) * 0.1 + 1e-3; }
      const pad = (hi - lo) * 0.08;
      return [lo - pad, hi + pad];
    });
    const cell = 150, gap = 26, n = axes.length - 1;
    const W = n * (cell + gap) + 70, H = n * (cell + gap) + 30;
    const svg = s('svg', { viewBox: `0 0 ${W} ${H}`, width: W, height: H, role: 'img',
      'aria-label': `scatter matrix of ${P.length} identified points and ${D.length} dataset conditions over μ, M_H, C_T and λ` });
    for (let i = 1; i < axes.length; i++) for (let j = 0; j < i; j++) {
      const x0 = 70 + j * (cell + gap), y0 = 6 + (i - 1) * (cell + gap);
      const sx = (v) => x0 + (v - ext[j][0]) / (ext[j][1] - ext[j][0]) * cell;
      const sy = (v) => y0 + cell - (v - ext[i][0]) / (ext[i][1] - ext[i][0]) * cell;
      const g = s('g', { class: 'pair' });
      g.appendChild(s('rect', { x: x0, y: y0, width: cell, height: cell, fill: '#fbfbfa', stroke: '#bbb' }));
      if (i === axes.length - 1) {
        g.appendChild(s('text', { x: x0 + cell / 2, y: y0 + cell + 14, 'text-anchor': 'middle', text: axes[j].short }));
        g.appendChild(s('text', { x: x0, y: y0 + cell + 14, 'text-anchor': 'start', text: fmt(ext[j][0], 3) }));
        g.appendChild(s('text', { x: x0 + cell, y: y0 + cell + 14, 'text-anchor': 'end', text: fmt(ext[j][1], 3) }));
      }
      if (j === 0) {
        g.appendChild(s('text', { x: x0 - 8, y: y0 + cell / 2, 'text-anchor': 'end', text: axes[i].short }));
        g.appendChild(s('text', { x: x0 - 3, y: y0 + cell, 'text-anchor': 'end', text: fmt(ext[i][0], 3) }));
        g.appendChild(s('text', { x: x0 - 3, y: y0 + 9, 'text-anchor': 'end', text: fmt(ext[i][1], 3) }));
      }
      for (const p of P) g.appendChild(s('circle', { cx: sx(p.c[axes[j].key]).toFixed(1), cy: sy(p.c[axes[i].key]).toFixed(1), r: p.own ? 4 : 3,
        fill: p.own ? PALETTE[1] : '#aaa', class: p.own ? 'pt own' : 'pt' }, s('title', { text: p.label })));
      for (const d of D) g.appendChild(s('rect', { x: (sx(d.c[axes[j].key]) - 4).toFixed(1), y: (sy(d.c[axes[i].key]) - 4).toFixed(1), width: 8, height: 8,
        fill: 'none', stroke: PALETTE[2], 'stroke-width': 1.6, class: 'ds' }, s('title', { text: d.label || '' })));
      const cx = sx(cur[axes[j].key]), cy = sy(cur[axes[i].key]);
      if (Number.isFinite(cx) && Number.isFinite(cy)) g.appendChild(s('path', { d: `M${cx - 5},${cy - 5}L${cx + 5},${cy + 5}M${cx - 5},${cy + 5}L${cx + 5},${cy - 5}`,
        stroke: '#000', 'stroke-width': 2, class: 'current' }, s('title', { text: 'current condition' })));
      svg.appendChild(g);
    }
    scatter.replaceChildren(svg);
  }

  return { show() { load(false); } };
}

export function effectTags(effects) {
  return h('span', Object.entries(effects || {}).map(([k, on]) => h(on ? 'span.tag' : 'span.tag.off', { title: on ? `${k}: on` : `${k}: off` }, k)));
}
