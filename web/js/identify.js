// identify.js — the Identify view: start a particle-swarm identification from a dataset with
// chosen effects (POST /identify), follow it live (SSE, polling as fallback): a progress bar,
// an aria-live status and the best error falling; cancel (DELETE /jobs/{id}); the job list.
import { h, selectField, numberField, table, fmt, nextId } from './dom.js';
import { post, get, problemBox, latest, isAbort } from './api.js';
import { state, set, loadDatasets, loadEffects, loadModels, uncache } from './state.js';
import { followJob } from './jobs.js';
import { lineChart } from './charts.js';

/** A live job display (progress bar, status, best-error chart, cancel); reused by Diagnose. */
export function jobPanel(prefix) {
  const bar = h('progress', { id: `${prefix}-progress`, max: '1', value: '0', 'aria-label': 'job progress' });
  const statusEl = h('p', { id: `${prefix}-status`, role: 'status', 'aria-live': 'polite' });
  const cancel = h('button', { type: 'button', id: `${prefix}-cancel`, text: 'Cancel job', disabled: true });
  const chart = h('div.chart', { id: `${prefix}-chart` });
  const errs = h('div.errors');
  const el = h('div.card.job', { hidden: true }, h('div.progress-row', bar, cancel), statusEl, errs, chart);
  let follower = null;
  const xs = [], ys = [];
  let lastDraw = 0, unit = 'Pa';
  function draw(force) {
    if (!xs.length) return;
    const now = Date.now();
    if (!force && now - lastDraw < 400) return;
    lastDraw = now;
    lineChart(chart, { title: 'Best error as the job runs (the last point: the result)', x: xs.slice(), xLabel: 'model evaluations', yLabel: `best error (${unit})`, height: 200, integerX: true,
      series: [{ label: 'best error', values: ys.slice(), points: xs.length < 60 }] });
  }
  return {
    el,
    start(jobId, { onEnd } = {}) {
      if (follower) follower.stop();
      xs.length = 0; ys.length = 0; chart.replaceChildren(); errs.replaceChildren();
      el.hidden = false; bar.value = 0; cancel.disabled = false;
      statusEl.textContent = `job ${jobId}: queued`;
      el.dataset.job = String(jobId);
      let seen = -1;
      follower = followJob(jobId, {
        onUpdate(job) {
          bar.value = Math.max(0, Math.min(1, job.progress || 0));
          statusEl.textContent = jobText(job, jobId);
          el.dataset.state = job.state;
          unit = jobFigures(job).unit;
          el.dataset.phase = jobPhase(job) || '';
          const f = jobFigures(job);
          if (Number.isFinite(f.error) && (f.evaluations ?? xs.length) !== seen) {
            seen = f.evaluations ?? xs.length;
            xs.push(f.evaluations ?? xs.length); ys.push(f.error);
            draw(false);
          }
        },
        async onEnd(job) {
          cancel.disabled = true;
          // the final figures are the result's: a stream's last event may carry only the
          // swarm's counters, so a finished job without its result is read once more
          if (job && job.state === 'succeeded' && !job.result) {
            try { const full = await get(`/jobs/${jobId}`); if (full && full.state === 'succeeded') job = full; } catch { /* keep the event's */ }
          }
          if (job) {
            statusEl.textContent = jobText(job, jobId);
            const f = jobFigures(job);
            if (f.final && Number.isFinite(f.error)) { xs.push(f.evaluations ?? xs.length); ys.push(f.error); }
          }
          draw(true);
          if (job) bar.value = job.state === 'succeeded' ? 1 : bar.value;
          onEnd && onEnd(job);
        },
        onProblem(e) { errs.replaceChildren(problemBox(e, `job ${jobId}`)); },
      });
      cancel.onclick = async () => {
        cancel.disabled = true;
        try { await follower.cancel(); } catch (e) { errs.replaceChildren(problemBox(e, `DELETE /jobs/${jobId}`)); cancel.disabled = false; }
      };
    },
  };
}

/** The phase a job reports (swarm, refinement, reports, …), where it reports one. */
export const jobPhase = (job) => job.phase ?? job.detail?.phase ?? null;

/** The figures to show for a job: once it succeeded, its result's (the final error and every
 * evaluation of every phase), not the last progress event's (the swarm's); the unit as the job
 * gives it, Pa by default (the API's p-norm errors are in Pa). */
export function jobFigures(job) {
  const r = job.result || {};
  const unit = job.error_unit ?? job.best_error_unit ?? job.detail?.error_unit ?? r.error_unit ?? 'Pa';
  if (job.state === 'succeeded' && Number.isFinite(r.error)) {
    return { final: true, error: r.error, evaluations: Number.isFinite(r.evaluations) ? r.evaluations : job.evaluations, unit };
  }
  return { final: false, error: job.best_error, evaluations: job.evaluations, unit };
}

export function jobText(job, jobId) {
  const f = jobFigures(job);
  const phase = jobPhase(job);
  const d = job.detail || {};
  const err = f.error === null || f.error === undefined ? '—' : `${fmt(f.error)} ${f.unit}`;
  const running = job.state === 'running';
  if (job.kind === 'process') {
    // processing has no optimiser figures: its phase, progress and the dataset it makes
    return `job ${jobId ?? job.id}: ${job.state}` + (phase ? ` — phase ${phase}` : '') + ` — ${Math.round((job.progress || 0) * 100)} %` +
      (running && Number.isFinite(d.eta_s) ? `, about ${fmt(d.eta_s, 2)} s to go` : '') +
      (job.dataset_id ? `; dataset ${job.dataset_id}` : '') + (job.error ? `; ${job.error}` : '');
  }
  return `job ${jobId ?? job.id}: ${job.state}` + (phase && !f.final ? ` — phase ${phase}` : '') +
    ` — ${Math.round((job.progress || 0) * 100)} %, ` +
    (f.final ? `final error ${err} (the result's), ${f.evaluations ?? 0} evaluations in all`
      : `iteration ${job.iteration ?? 0}, ${job.evaluations ?? 0} evaluations, best error ${err}`) +
    (running && d.condition ? ` (condition ${d.condition})` : (!running && d.condition && !f.final ? ` (condition ${d.condition})` : '')) +
    (running && Number.isFinite(d.eta_s) ? `, about ${fmt(d.eta_s, 2)} s to go` : '') +
    (job.model_id ? `; model ${job.model_id}` : '') + (job.dataset_id && job.kind === 'process' ? `; dataset ${job.dataset_id}` : '') +
    (job.error ? `; ${job.error}` : '');
}

export function mountIdentify(root) {
  const errs = h('div.errors');
  const dsSel = selectField('Dataset', [], { id: 'id-dataset' });
  const modeSel = selectField('Mode', [['per_condition', 'per condition (one point per condition)'], ['shared', 'shared (one parameter set for all conditions)']], { id: 'id-mode' });
  const parentSel = selectField('Refines model (parent)', [['', '— none —']], { id: 'id-parent' });
  const pF = numberField('p of the error norm', 2, { id: 'id-p', min: 1, max: 64 });
  const partF = numberField('Particles', 40, { id: 'id-particles', min: 4, max: 10000, step: 1 });
  const iterF = numberField('Generations', 60, { id: 'id-iterations', min: 1, max: 100000, step: 1 });
  const seedF = numberField('Seed', 42, { id: 'id-seed', min: 0, step: 1 });
  const effectsBox = h('fieldset#id-effects', h('legend', 'Physical effects in the model'));
  const startBtn = h('button.primary', { type: 'button', id: 'id-start', text: 'Start identification' });
  const job = jobPanel('id-job');
  const jobsBox = h('div#id-jobs');
  const jobsBtn = h('button', { type: 'button', text: 'Refresh jobs', on: { click: () => listJobs() } });
  root.append(h('h2', 'Identify a model'),
    h('p.note', 'Particle-swarm identification of the dependent parameters against a measurement dataset. Progress streams live from the server.'),
    h('div.card', h('div.controls', dsSel.el, modeSel.el, parentSel.el, pF.el, partF.el, iterF.el, seedF.el), effectsBox, h('div.controls', startBtn)),
    errs, job.el, h('h3', 'Jobs'), jobsBox, h('div.controls', jobsBtn));

  startBtn.addEventListener('click', async () => {
    errs.replaceChildren();
    const effects = {};
    for (const cb of effectsBox.querySelectorAll('input[type=checkbox]')) effects[cb.value] = cb.checked;
    const body = { dataset_id: numOrStr(dsSel.select.value), mode: modeSel.select.value, effects, p: +pF.input.value,
      swarm: { particles: +partF.input.value, iterations: +iterF.input.value }, seed: +seedF.input.value };
    if (parentSel.select.value) body.parent_model_id = numOrStr(parentSel.select.value);
    if (!dsSel.select.value) { errs.appendChild(problemBox(new Error('choose a dataset first'), 'Identify')); return; }
    startBtn.disabled = true;
    try {
      const acc = await post('/identify', body);
      job.start(acc.job_id, { onEnd: (j) => { listJobs(); if (j && j.model_id) { uncache('/models'); loadModels(true); set({ modelId: j.model_id }); } } });
      listJobs();
    } catch (e) {
      errs.appendChild(problemBox(e, 'POST /identify'));
    } finally { startBtn.disabled = false; }
  });

  const jobsReq = latest();
  async function listJobs() {
    const tok = jobsReq.next();
    try {
      const jobs = (await get('/jobs?limit=20', { signal: tok.signal })).jobs || [];
      if (!tok.current()) return;
      jobsBox.replaceChildren(jobs.length ? table(['job', 'kind', 'state', 'progress', 'error (final, else best so far)', 'model', ''], jobs.map((j) => { const f = jobFigures(j); return h('tr',
        h('td', String(j.id)), h('td', j.kind || ''), h('td', j.state + (jobPhase(j) && j.state === 'running' ? ` (${jobPhase(j)})` : '')), h('td.num', `${Math.round((j.progress || 0) * 100)} %`),
        h('td.num', Number.isFinite(f.error) ? `${fmt(f.error)} ${f.unit}${f.final ? '' : ' (best)'}` : '—'),
        h('td', j.model_id ? String(j.model_id) : ''),
        h('td', ['queued', 'running'].includes(j.state) ? h('button', { type: 'button', text: 'Follow', 'aria-label': `follow job ${j.id}`, on: { click: () => job.start(j.id) } }) : '')); }),
      { caption: 'jobs' }) : h('p.note', 'No jobs yet.'));
    } catch (e) { if (!isAbort(e) && tok.current()) jobsBox.replaceChildren(problemBox(e, 'GET /jobs')); }
  }

  async function init() {
    try {
      const ds = await loadDatasets(true);
      dsSel.select.replaceChildren(...(ds.length ? ds.map((d) => h('option', { value: String(d.id), text: `${d.id} — ${d.name}` })) : [h('option', { value: '', text: '— no datasets —' })]));
      if (state.datasetId) dsSel.select.value = String(state.datasetId);
    } catch (e) { errs.appendChild(problemBox(e, 'GET /datasets')); }
    try {
      const ms = await loadModels();
      parentSel.select.replaceChildren(h('option', { value: '', text: '— none —' }), ...ms.map((m) => h('option', { value: String(m.id), text: `${m.id} — ${m.name}` })));
    } catch { /* shown elsewhere */ }
    try {
      const effects = await loadEffects();
      effectsBox.replaceChildren(h('legend', 'Physical effects in the model'), ...effects.map((e) => {
        const id = nextId('eff'), did = nextId('effd');
        return h('div', h('label.inline', { for: id }, h('input', { type: 'checkbox', id, value: e.name, checked: !!e.default_on, 'aria-describedby': did }), ` ${e.name}`),
          h('span.note', { id: did }, ` — ${e.description}`));
      }));
    } catch (e) { errs.appendChild(problemBox(e, 'GET /effects')); }
    listJobs();
  }
  let started = false;
  return { show() { if (!started) { started = true; init(); } else listJobs(); } };
}

export const numOrStr = (v) => (/^\d+$/.test(String(v)) ? +v : v);
