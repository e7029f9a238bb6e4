// measured.js — measured hemispheres (issue 9) inside the Hemisphere view: the imported list
// (GET /hemispheres), an import control (file → POST /hemispheres, application/x-netcdf for an
// AAM/RNM .nc sphere, text/plain for a NORAH2 .hem), and a side-by-side view of a measured
// hemisphere (GET /hemispheres/{id}?grid=frame on the model's grid) against the model at the
// same condition, with their difference (modelled − measured, diverging scale, missing cells
// blank). The ticked hemispheres feed panel B's conventional interpolation.
import { h, fmt, table } from './dom.js';
import { get, post, problemBox, ApiError, download } from './api.js';
import { drawHemisphere } from './hemiplot.js';

/** modelled − measured on the measured grid, matched by angle; null where either is missing. */
export function difference(model, meas) {
  const key = (a, e) => `${(+a).toFixed(4)}|${(+e).toFixed(4)}`;
  const at = new Map();
  model.elevation_deg.forEach((e, i) => model.azimuth_deg.forEach((a, j) => at.set(key(a, e), model.levels_db[i]?.[j])));
  const levels = meas.elevation_deg.map((e, i) => meas.azimuth_deg.map((a, j) => {
    const m = meas.levels_db[i]?.[j], p = at.get(key(a, e));
    return m === null || m === undefined || p === null || p === undefined || !Number.isFinite(+m) || !Number.isFinite(+p) ? null : +(p - m).toFixed(4);
  }));
  const flat = levels.flat().filter((v) => v !== null);
  const rms = flat.length ? Math.sqrt(flat.reduce((s, v) => s + v * v, 0) / flat.length) : NaN;
  const mean = flat.length ? flat.reduce((s, v) => s + v, 0) / flat.length : NaN;
  return { azimuth_deg: meas.azimuth_deg, elevation_deg: meas.elevation_deg, levels_db: levels, metric: 'difference', radius_m: meas.radius_m,
    stats: { cells: flat.length, missing: levels.flat().length - flat.length, rms, mean, max: flat.length ? Math.max(...flat.map(Math.abs)) : NaN } };
}

const condText = (c) => (c ? `μ ${fmt(c.mu)}, M_H ${fmt(c.mach_hover)}, C_T ${fmt(c.ct)}, λ ${fmt(c.lambda)}` : '—');

export function mountMeasured(root, ctx) {
  const listBox = h('div#mh-list');
  const status = h('p.note#mh-status', { role: 'status', 'aria-live': 'polite' });
  const errs = h('div.errors#mh-errors');
  const file = h('input', { type: 'file', id: 'mh-file', name: 'mh-file', accept: '.nc,.cdf,.hem,.txt,application/x-netcdf,text/plain' });
  const name = h('input', { type: 'text', id: 'mh-name', name: 'mh-name', placeholder: 'the file\'s title' });
  const tag = h('input', { type: 'checkbox', id: 'mh-tag' });
  const importBtn = h('button.primary', { type: 'button', id: 'mh-import', text: 'Import' });
  const panels = {};
  const mk = (key, title) => {
    const caption = h('h3', title);
    const plot = h('div.hemi', { id: `mh-plot-${key}` });
    const info = h('p.note');
    const wrap = h('div.hemi-panel.third.card', caption, plot, info);
    panels[key] = { caption, plot, info, wrap };
    return wrap;
  };
  const cmpStatus = h('p.note#mh-compare-status', { role: 'status', 'aria-live': 'polite' });
  const cmpErr = h('div.errors');
  const cmpWrap = h('div.hemi-wrap#mh-compare', mk('measured', 'Measured'), mk('model', 'Model'), mk('diff', 'Modelled − measured'));
  cmpWrap.hidden = true;

  root.append(h('section.card#measured', { 'aria-labelledby': 'mh-heading' },
    h('h2#mh-heading', 'Measured hemispheres'),
    h('p.note', 'Imported AAM/RNM netCDF spheres (.nc) and NORAH2 / Doc 32 tables (.hem), as OASPL (band sum) on the grid above; ' +
      'compare one with the model at its condition, or tick two or more for panel B\'s conventional interpolation.'),
    h('div.controls',
      h('div.field', h('label', { for: 'mh-file' }, 'Hemisphere file (.nc or .hem)'), file),
      h('div.field', h('label', { for: 'mh-name' }, 'Name (optional)'), name),
      h('label.inline', { for: 'mh-tag' }, tag, 'measured at condition A (else: the file\'s own, if it has one)'),
      importBtn),
    status, errs, listBox, cmpStatus, cmpErr, cmpWrap));

  let items = [];
  const selected = new Set();

  async function refresh() {
    let r;
    try { r = await get('/hemispheres?limit=200'); } catch (e) { errs.replaceChildren(problemBox(e, 'GET /hemispheres')); return; }
    errs.replaceChildren();
    items = r.hemispheres || [];
    for (const id of [...selected]) if (!items.some((x) => String(x.id) === id)) selected.delete(id);
    if (!items.length) { listBox.replaceChildren(h('p.note', 'No measured hemispheres imported yet.')); return; }
    const rows = items.map((x) => {
      const id = String(x.id);
      const cb = h('input', { type: 'checkbox', id: `mh-use-${id}`, 'aria-label': `use hemisphere ${id} (${x.name}) for conventional interpolation`, checked: selected.has(id) });
      cb.addEventListener('change', () => { if (cb.checked) selected.add(id); else selected.delete(id); ctx.onSelection && ctx.onSelection(); });
      const btn = h('button', { type: 'button', class: 'mh-compare', 'aria-label': `compare hemisphere ${id} with the model`, text: 'Compare with the model',
        on: { click: () => compare(x) } });
      const dl = h('button', { type: 'button', class: 'mh-download', 'aria-label': `download hemisphere ${id} (${x.name}) as JSON`, text: 'Download JSON',
        on: { click: async () => {
          errs.replaceChildren();
          try { await download('GET', `/hemispheres/${id}`, undefined, `frame-measured-hemisphere-${id}.json`); } catch (e) { errs.replaceChildren(problemBox(e, `GET /hemispheres/${id}`)); }
        } } });
      return h('tr', { dataset: { id } }, h('td', cb), h('td.num', id), h('td', x.name || ''), h('td', x.format || ''), h('td.num', fmt(x.radius_m)),
        h('td.num', fmt(x.bands ?? x.frequencies)), h('td', condText(x.condition)), h('td', btn, ' ', dl));
    });
    const t = table(['use', 'id', 'name', 'format', 'radius (m)', 'bands', 'condition', ''], rows, { caption: 'imported hemispheres', numeric: [1, 4, 5] });
    listBox.replaceChildren(t);
  }

  importBtn.addEventListener('click', async () => {
    const f = file.files && file.files[0];
    if (!f) { status.textContent = 'Choose a .nc or .hem file first.'; file.focus(); return; }
    const nc = /\.(nc|cdf)$/i.test(f.name) || f.type === 'application/x-netcdf';
    const q = new URLSearchParams();
    if (name.value.trim()) q.set('name', name.value.trim());
    if (tag.checked) { const c = ctx.condition(); for (const k of ['mu', 'mach_hover', 'ct', 'lambda']) q.set(k, String(c[k])); }
    status.textContent = `importing ${f.name}…`;
    errs.replaceChildren();
    importBtn.disabled = true;
    try {
      const body = await f.arrayBuffer();
      const res = await fetch(`/hemispheres${q.toString() ? '?' + q : ''}`, { method: 'POST', body,
        headers: { 'Content-Type': nc ? 'application/x-netcdf' : 'text/plain', Accept: 'application/json, application/problem+json' } });
      const data = await res.json().catch(() => null);
      if (!res.ok) throw new ApiError(res.status, data, 'POST', '/hemispheres');
      status.textContent = `imported ${f.name} as hemisphere ${data.id}` + (data.missing_cells ? ` (${data.missing_cells} missing cells)` : '');
      await refresh();
    } catch (e) {
      status.textContent = '';
      errs.replaceChildren(problemBox(e, 'POST /hemispheres'));
    } finally { importBtn.disabled = false; }
  });

  let seq = 0;
  async function compare(x) {
    const my = ++seq;
    cmpWrap.hidden = false;
    cmpErr.replaceChildren();
    const g = ctx.grid();
    const cond = x.condition ? { mu: x.condition.mu, mach_hover: x.condition.mach_hover, ct: x.condition.ct, lambda: x.condition.lambda } : ctx.condition();
    const q = new URLSearchParams({ grid: 'frame', radius_m: String(x.radius_m), azimuth_step_deg: String(g.azimuth_step_deg), elevation_step_deg: String(g.elevation_step_deg) });
    cmpStatus.textContent = `hemisphere ${x.id} against model ${ctx.modelId()}…`;
    for (const p of Object.values(panels)) p.plot.classList.add('busy');
    const [meas, model] = await Promise.all([
      get(`/hemispheres/${x.id}?${q}`).catch((e) => ({ error: e, what: `GET /hemispheres/${x.id}` })),
      post('/hemisphere', { model_id: ctx.modelId(), condition: cond, metric: 'oaspl', radius_m: x.radius_m, azimuth_step_deg: g.azimuth_step_deg,
        elevation_step_deg: g.elevation_step_deg, samples: g.samples }).catch((e) => ({ error: e, what: 'POST /hemisphere' })),
    ]);
    if (my !== seq) return;
    for (const p of Object.values(panels)) p.plot.classList.remove('busy');
    for (const r of [meas, model]) if (r.error) cmpErr.appendChild(problemBox(r.error, r.what));
    if (meas.error || model.error) { cmpStatus.textContent = ''; return; }
    // one colour scale for both levels, so equal colours mean equal dB
    const all = [meas, model].flatMap((r) => r.levels_db.flat()).filter((v) => v !== null && Number.isFinite(+v));
    const range = [Math.min(...all), Math.max(...all)];
    const step = g.step || 0;
    const lg = (r) => ['OASPL', 'dB re 20 µPa', `r = ${fmt(r)} m`];
    drawHemisphere(panels.measured.plot, meas, { step, range, title: `measured OASPL, hemisphere ${x.id}`, legend: lg(meas.radius_m) });
    drawHemisphere(panels.model.plot, model, { step, range, title: `model ${ctx.modelId()} OASPL at the same condition`, legend: lg(model.radius_m) });
    const d = difference(model, meas);
    drawHemisphere(panels.diff.plot, d, { step: 0, diverging: true, title: 'modelled − measured OASPL', legend: ['Δ OASPL, dB', 'model − meas.', `r = ${fmt(meas.radius_m)} m`] });
    panels.measured.caption.textContent = `Measured: ${x.name || 'hemisphere ' + x.id}`;
    panels.model.caption.textContent = `Model ${ctx.modelId()} at ${condText(cond)}`;
    panels.measured.info.textContent = `${meas.elevation_deg.length} × ${meas.azimuth_deg.length} directions at r = ${fmt(meas.radius_m)} m` +
      (d.stats.missing ? `; ${d.stats.missing} without a value (blank)` : '');
    panels.model.info.textContent = `POST /hemisphere, OASPL at r = ${fmt(model.radius_m)} m` + (x.condition ? '' : ' — the file has no condition: condition A used');
    panels.diff.info.textContent = `mean ${fmt(d.stats.mean, 3)} dB, rms ${fmt(d.stats.rms, 3)} dB, largest |Δ| ${fmt(d.stats.max, 3)} dB over ${d.stats.cells} directions; ` +
      'orange: the model is louder, purple: quieter; dashed: 0 dB.';
    panels.diff.plot.dataset.rms = String(d.stats.rms);
    panels.diff.plot.dataset.missing = String(d.stats.missing);
    cmpStatus.textContent = `hemisphere ${x.id} compared with model ${ctx.modelId()}: rms difference ${fmt(d.stats.rms, 3)} dB`;
  }

  return {
    refresh,
    compare,
    /** Ids ticked for conventional interpolation, as numbers where they are. */
    selected: () => [...selected].map((id) => (/^\d+$/.test(id) ? +id : id)),
  };
}
