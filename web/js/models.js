// models.js — Models and datasets: lists with rotors and conditions, details, and a
// scatter matrix of the identified points in governing-parameter space (μ, M_H, C_T, λ) with
// the dataset conditions and the current condition, so coverage and extrapolation show.
import { h, s, table, fmt } from './dom.js';
import { problemBox } from './api.js';
import { state, set, cached, loadModels, loadDatasets, GOVERNING } from './state.js';
import { PALETTE } from './charts.js';

export function mountModels(root) {
  const errs = h('div.errors');
  const modelsBox = h('div#models-list');
  const modelDetail = h('div#model-detail');
  const datasetsBox = h('div#datasets-list');
  const datasetDetail = h('div#dataset-detail');
  const scatter = h('div.scatter#param-space');
  const refresh = h('button', { type: 'button', text: 'Refresh', on: { click: () => load(true) } });
  root.append(
    h('h2', 'Models and datasets'), errs,
    h('div.grid2',
      h('div.card', h('h3', 'Identified models'), modelsBox, modelDetail),
      h('div.card', h('h3', 'Measurement datasets'), datasetsBox, datasetDetail)),
    h('div.card', h('h3', 'Coverage in governing-parameter space'),
      h('p.note', 'Filled circles: identified points of the chosen model (grey: other models); hollow squares: conditions of the chosen dataset; ' +
        'cross: the current condition (Hemisphere view). Conditions outside the cloud of identified points are extrapolations.'),
      scatter),
    h('div.controls', refresh));

  async function load(force) {
    errs.replaceChildren();
    let models = [], datasets = [];
    try { models = await loadModels(force); } catch (e) { errs.appendChild(problemBox(e, 'GET /models')); }
    try { datasets = await loadDatasets(force); } catch (e) { errs.appendChild(problemBox(e, 'GET /datasets')); }
    if (!state.modelId && models.length) set({ modelId: models[models.length - 1].id });
    modelsBox.replaceChildren(models.length ? table(['id', 'name', 'mode', 'effects on', ''], models.map((m) => {
      const tr = h('tr', { class: String(m.id) === String(state.modelId) ? 'selected' : '' },
        h('td', String(m.id)), h('td', m.name || ''), h('td', m.mode || ''),
        h('td', effectTags(m.effects)),
        h('td', h('button', { type: 'button', text: 'Show', 'aria-label': `show model ${m.id}`, on: { click: () => { set({ modelId: m.id }); load(); } } })));
      return tr;
    }), { caption: 'models' }) : h('p.note', 'No models yet.'));
    datasetsBox.replaceChildren(datasets.length ? table(['id', 'name', 'source', 'rotor', 'conditions', 'observers', ''], datasets.map((d) =>
      h('tr', { class: String(d.id) === String(state.datasetId) ? 'selected' : '' },
        h('td', String(d.id)), h('td', d.name || ''), h('td', d.source || ''), h('td', d.rotor_name || (d.rotor_id ? `rotor ${d.rotor_id}` : '')),
        h('td.num', String(d.conditions ?? '')), h('td.num', String(d.observers ?? '')),
        h('td', h('button', { type: 'button', text: 'Show', 'aria-label': `show dataset ${d.id}`, on: { click: () => { set({ datasetId: d.id, conditionIndex: 0 }); load(); } } })))),
    { caption: 'datasets' }) : h('p.note', 'No datasets yet (POST /datasets, or POST /process for flight-test recordings).'));
    await details(models);
  }

  async function details(models) {
    let model = null, dataset = null, all = [];
    if (state.modelId) {
      try { model = await cached(`/models/${state.modelId}`); } catch (e) { modelDetail.replaceChildren(problemBox(e, `GET /models/${state.modelId}`)); }
    }
    if (model) {
      const r = model.rotor || {};
      modelDetail.replaceChildren(
        h('h3', `Model ${model.id}: ${model.name || ''}`),
        h('p', `Mode ${model.mode || '—'}; parent ${model.parent_model_id ?? '—'}; dataset ${model.dataset_id ?? '—'}`),
        h('p', 'Rotor: ', `${r.name || '—'} — ${r.blades ?? '?'} blades, R ${fmt(r.radius_m)} m, chord ${fmt(r.chord_m)} m, t/c ${fmt(r.thickness_ratio)}, twist ${fmt(r.twist_deg)}°`),
        table(['point', 'μ', 'M_H', 'C_T', 'λ', 'fit error (Pa)'], (model.points || []).map((p) => [p.label || String(p.id ?? ''),
          p.condition.mu, p.condition.mach_hover, p.condition.ct, p.condition.lambda, p.error ?? p.fit?.error]), { numeric: [1, 2, 3, 4, 5], caption: 'identified points' }),
        h('div.controls',
          h('button', { type: 'button', text: 'Hemisphere of this model', on: { click: () => { set({ modelId: model.id }); location.hash = '#/hemisphere'; } } }),
          h('button', { type: 'button', text: 'Diagnose this model', on: { click: () => { set({ modelId: model.id }); location.hash = '#/diagnose'; } } })));
    }
    if (state.datasetId) {
      try { dataset = await cached(`/datasets/${state.datasetId}`); } catch (e) { datasetDetail.replaceChildren(problemBox(e, `GET /datasets/${state.datasetId}`)); }
    } else datasetDetail.replaceChildren();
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
    drawScatter(all, model, dataset);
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
