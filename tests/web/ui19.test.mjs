// ui19.test.mjs — browser tests of the UI defects of issue 19, run by tests/web/test_ui.sh
// after ui.test.mjs:  node tests/web/ui19.test.mjs http://127.0.0.1:PORT
// Each test names the item of the issue it covers and failed on the tree before the fix:
// stale answers overwriting newer views, the diagnose view auto-running and pre-selecting the
// wrong dataset, hemisphere state kept across models, implausible levels without a warning,
// side-by-side panels of different metrics and scales, no data in or out, illegible labels,
// sums shown as if they were per-microphone values, fractional axes, rotor ids for names,
// time histories without time or point, spectra drawn as lines, and job figures from the swarm
// instead of the result. Expectations come from the fixtures' own numbers or from the server's
// answers, never from the UI's code. Screenshots go to tests/artifacts/ (ui19-*.png).
import { chromium } from '../../web/node_modules/playwright-core/index.mjs';
import assert from 'node:assert/strict';
import { mkdtempSync, rmSync, mkdirSync, readFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import * as fx from './fixtures.mjs';

const BASE = (process.argv[2] || 'http://127.0.0.1:8080').replace(/\/$/, '');
const ROOT = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const ART = join(ROOT, 'tests', 'artifacts');
mkdirSync(ART, { recursive: true });
const T0 = Date.now();
const results = [];
const ONLY = process.env.FRAME_UI_ONLY ? new RegExp(process.env.FRAME_UI_ONLY) : null;

async function step(name, fn) {
  if (ONLY && !ONLY.test(name)) return;
  const t = Date.now();
  try {
    await fn();
    results.push({ name, status: 'pass' }); console.log(`  ok    ${name} (${Date.now() - t} ms)`);
  } catch (e) {
    results.push({ name, status: 'fail', why: e.message });
    console.log(`  FAIL  ${name} (${Date.now() - t} ms)\n        ${String(e.stack || e).split('\n').slice(0, 6).join('\n        ')}`);
  }
}
async function api(method, path, body) {
  const r = await fetch(BASE + path, { method, headers: body ? { 'Content-Type': 'application/json' } : {}, body: body ? JSON.stringify(body) : undefined });
  let data = null;
  try { data = await r.json(); } catch { /* not JSON */ }
  return { status: r.status, data };
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
async function until(cond, what, ms = 5000) {
  const t = Date.now();
  while (!(await cond())) {
    if (Date.now() - t > ms) throw new Error(`timed out: ${what}`);
    await sleep(50);
  }
}
const fmt4 = (x) => String(+(+x).toPrecision(4));

const userDir = mkdtempSync(join(tmpdir(), 'frame-ui19-'));
const context = await chromium.launchPersistentContext(userDir, {
  executablePath: process.env.FRAME_CHROMIUM || '/usr/bin/chromium', headless: true, acceptDownloads: true,
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-quic', '--no-first-run', '--disable-component-update', '--disable-sync'],
  viewport: { width: 1280, height: 1000 },
});
context.setDefaultTimeout(20000);
async function openPage() {
  const page = await context.newPage();
  page.errors = [];
  page.urls = [];
  page.on('console', (m) => {
    if (m.type() === 'error' && !/^Failed to load resource: the server responded with a status of [45]\d\d/.test(m.text())) page.errors.push(`console: ${m.text()}`);
  });
  page.on('pageerror', (e) => page.errors.push(`pageerror: ${e.message}`));
  page.on('request', (r) => page.urls.push({ url: r.url(), method: r.method() }));
  return page;
}
const assertClean = (page, what) => assert.deepEqual(page.errors, [], `${what}: console or page errors`);
const shot = (page, name) => page.screenshot({ path: join(ART, `ui19-${name}.png`), fullPage: true });
async function downloaded(page, click) {
  const [dl] = await Promise.all([page.waitForEvent('download', { timeout: 20000 }), click()]);
  const p = await dl.path();
  return { name: dl.suggestedFilename(), bytes: readFileSync(p) };
}

console.log(`FRAME UI browser tests of issue 19 against ${BASE}`);
const models = (await api('GET', '/models?limit=200')).data?.models || [];
const OLS = models.find((m) => /OLS/.test(m.name));
const B206 = models.find((m) => /206/.test(m.name));
assert.ok(OLS && B206, 'the server seeds an OLS and a Bell 206B model');
const olsModel = (await api('GET', `/models/${OLS.id}`)).data;
const b206Model = (await api('GET', `/models/${B206.id}`)).data;
// two datasets of the OLS rotor: A first, then B (the newest)
const mkds = async (name) => {
  const r = await api('POST', '/datasets', { ...fx.datasetInput(), name });
  assert.equal(r.status, 201, `POST /datasets ${r.status} ${r.data?.detail}`);
  return String(r.data.id);
};
const dsA = await mkds('UI19 A: synthetic OLS');
const dsB = await mkds('UI19 B: synthetic OLS');

function comparison(mid, dsid, { error = 1.84, conditions = 3 } = {}) {
  const obs = (label, k) => {
    const t = [...Array(64).keys()].map((i) => i / 64 * 0.0285);
    const meas = t.map((_, i) => 3 * Math.sin(2 * Math.PI * 2 * i / 64) + (i % 32 === 10 ? 6 : 0));
    const mod = t.map((_, i) => 3 * Math.sin(2 * Math.PI * 2 * i / 64));
    return { label, azimuth_deg: 150, elevation_deg: 45, radius_m: 3.25, time_s: t, measured_pa: meas, modelled_pa: mod, residual_pa: meas.map((v, i) => v - mod[i]),
      error: 1.1 + k, pnorm_pa: 1.1 + k, noise_pa: 0.3, measured: { oaspl_db: 104 + k, bvispl_db: 99 + 2 * k, lfspl_db: 101, peak_to_peak_pa: 12, dba: 95 },
      modelled: { oaspl_db: 103, bvispl_db: 97 + k, lfspl_db: 101, peak_to_peak_pa: 9, dba: 94 } };
  };
  return { model_id: mid, dataset_id: +dsid, p: 2, error, noise_floor: 2.7, conditions: ['baseline', 'steeper', 'steepest'].slice(0, conditions).map((label, k) => ({ label,
    condition: { mu: 0.164, mach_hover: 0.62, ct: 0.0054, lambda: 0.0135 - 0.004 * k }, error: 1.2 + k, extrapolated: false, observers: [obs('mic4', k), obs('mic6', k)] })),
    summary: { text: `fixture comparison for dataset ${dsid}` }, failures: [] };
}
const diagnosis = (effect) => ({ candidates: [{ effect, explained_share: 0.6, expected_error_reduction: 0.4, evidence: { summary: `fixture for ${effect}` } }],
  unexplained: { share: 0.4 } });
const history1 = (mid) => ({ model_id: mid, versions: [{ model_id: mid, version: 1, effects: { thickness: true }, error: 2.4, created_at: '2026-01-01T00:00:00Z' }] });

// ---------------------------------------------------------------- item 1: diagnose
await step('issue 19.1: opening #/diagnose runs no comparison or diagnosis by itself', async () => {
  const page = await openPage();
  await page.goto(`${BASE}/#/diagnose`);
  await page.waitForSelector('#dx-model option', { state: 'attached' });
  await page.waitForLoadState('networkidle');
  await sleep(600);
  const ran = page.urls.filter((u) => /\/models\/\d+\/(compare|diagnose)/.test(u.url));
  assert.deepEqual(ran.map((u) => u.url), [], 'nothing expensive before the user asks');
  await shot(page, 'diagnose-opened');
  assertClean(page, 'diagnose opened');
  await page.close();
});

await step('issue 19.1: a late answer for the first pair never overwrites the view of the pair chosen after it', async () => {
  const page = await openPage();
  const mid = OLS.id;
  // dataset A answers late (1.5 s), dataset B at once
  await page.route(/\/models\/\d+\/compare\?/, async (r) => {
    const ds = new URL(r.request().url()).searchParams.get('dataset');
    if (ds === dsA) await sleep(1500);
    await r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(comparison(mid, ds, { error: ds === dsA ? 11.11 : 2.22 })) }).catch(() => {});
  });
  await page.route(/\/models\/\d+\/diagnose\?/, async (r) => {
    const ds = new URL(r.request().url()).searchParams.get('dataset');
    if (ds === dsA) await sleep(1500);
    await r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(diagnosis(ds === dsA ? 'tail_rotor' : 'compressibility')) }).catch(() => {});
  });
  await page.route(/\/models\/\d+\/history$/, (r) => r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(history1(mid)) }));
  await page.goto(`${BASE}/#/diagnose`);
  await page.waitForSelector(`#dx-dataset option[value="${dsB}"]`, { state: 'attached' });
  await page.selectOption('#dx-model', String(mid));
  await page.selectOption('#dx-dataset', dsA);
  await page.click('#dx-run');
  await sleep(200);
  await page.selectOption('#dx-dataset', dsB);
  await page.click('#dx-run');
  await page.waitForSelector('#dx-candidate-list li');
  await sleep(2200); // A's answers have arrived (or were aborted) by now
  assert.equal(await page.inputValue('#dx-dataset'), dsB);
  const err = await page.locator('#dx-error').innerText();
  assert.match(err, /2\.22 Pa/, `dataset B's figures: ${err}`);
  assert.doesNotMatch(err, /11\.11/, 'not dataset A\'s');
  assert.match(await page.locator('#dx-summary').innerText(), new RegExp(`dataset ${dsB}$`));
  const order = await page.locator('#dx-candidate-list li').evaluateAll((els) => els.map((e) => e.dataset.effect));
  assert.deepEqual(order, ['compressibility'], 'dataset B\'s diagnosis');
  await shot(page, 'diagnose-stale');
  assertClean(page, 'diagnose stale');
  await page.close();
});

await step('issue 19.1: "Diagnose this model" pre-selects the dataset the model was identified from', async () => {
  const page = await openPage();
  const mid = OLS.id;
  // the model's record names dataset A (older than B): the newest dataset is not the answer
  await page.route(new RegExp(`/models/${mid}$`), async (r) => {
    const res = await r.fetch();
    const m = await res.json();
    await r.fulfill({ response: res, body: JSON.stringify({ ...m, dataset_id: +dsA }) });
  });
  await page.goto(`${BASE}/#/models`);
  await page.locator(`#models-list button[aria-label="show model ${mid}"]`).click();
  await page.waitForSelector(`#model-detail h3:has-text("Model ${mid}:")`);
  await page.locator('#model-detail button:has-text("Diagnose this model")').click();
  await page.waitForSelector('#view-diagnose:not([hidden])');
  await until(async () => (await page.inputValue('#dx-dataset')) !== '', 'a dataset pre-selected');
  assert.equal(await page.inputValue('#dx-model'), String(mid));
  assert.equal(await page.inputValue('#dx-dataset'), dsA, 'the model\'s own dataset');
  await page.waitForLoadState('networkidle');
  assert.equal(page.urls.filter((u) => /\/(compare|diagnose)\?/.test(u.url)).length, 0, 'and nothing run before the click');
  await until(async () => /Model rotor: OLS/.test(await page.locator('#dx-rotor-note').innerText()), 'rotor note');
  assert.equal(await page.locator('#dx-rotor-note').getAttribute('data-same'), 'true');
  // a model of another rotor against this dataset: said before anything runs
  await page.selectOption('#dx-model', String(B206.id));
  await page.selectOption('#dx-dataset', dsA);
  await until(async () => (await page.locator('#dx-rotor-note').getAttribute('data-same')) === 'false', 'different rotors flagged');
  assert.match(await page.locator('#dx-rotor-note').innerText(), /different rotors/);
  await shot(page, 'diagnose-preselected');
  assertClean(page, 'diagnose pre-selection');
  await page.close();
});

await step('issue 19.1: in the models and time-history views too, a late answer never overwrites a newer one', async () => {
  const page = await openPage();
  // models: the OLS model's record answers late; the 206B's is asked for after it
  await page.route(new RegExp(`/models/${OLS.id}$`), async (r) => { await sleep(1500); await r.continue().catch(() => {}); });
  await page.goto(`${BASE}/#/models`);
  await page.waitForSelector(`#models-list button[aria-label="show model ${OLS.id}"]`);
  await page.locator(`#models-list button[aria-label="show model ${OLS.id}"]`).click();
  await sleep(150);
  await page.locator(`#models-list button[aria-label="show model ${B206.id}"]`).click();
  await page.waitForSelector(`#model-detail h3:has-text("Model ${B206.id}:")`);
  await sleep(2000);
  assert.match(await page.locator('#model-detail h3').first().innerText(), new RegExp(`^Model ${B206.id}:`), 'the model asked for last');
  // time histories: φ 10° answers late, φ 200° asked for after it
  const answers = {};
  await page.route('**/timehistory', async (r) => {
    const az = r.request().postDataJSON().observers[0].azimuth_deg;
    if (az === 10) await sleep(1500);
    const res = await r.fetch().catch(() => null);
    if (!res) return;
    answers[az] = await res.json();
    await r.fulfill({ response: res }).catch(() => {});
  });
  await page.goto(`${BASE}/#/timehistory`);
  await page.waitForSelector(`#th-model option[value="${B206.id}"]`, { state: 'attached' });
  await page.fill('#th-samples', '128');
  await page.fill('#th-az', '10');
  await page.click('#th-compute');
  await sleep(150);
  await page.fill('#th-az', '200');
  await page.click('#th-compute');
  await page.waitForSelector('#th-pressure .uplot');
  await sleep(2000);
  assert.ok(answers[200], 'φ 200° answered');
  assert.match(await page.locator('#th-used').innerText(), /observer φ 200°/, 'the observer asked for last');
  const drawn = await page.evaluate(() => { const u = document.querySelector('#th-pressure').uplot; return u.series.map((x, i) => [x.label, u.data[i]]); });
  const modelled = drawn.find(([l]) => l === 'modelled')[1];
  assert.deepEqual(modelled, answers[200].observers[0].pressure_pa, 'φ 200°\'s pressure drawn');
  await shot(page, 'timehistory-stale');
  assertClean(page, 'stale in models and time histories');
  await page.close();
});

// ---------------------------------------------------------------- item 2: hemisphere
async function hemiPage(shift = () => 0) {
  const page = await openPage();
  page.hemi = [];
  await page.route('**/hemisphere', async (route) => {
    const body = route.request().postDataJSON();
    page.hemi.push(body);
    const out = fx.hemisphere(body);
    const d = shift(body);
    out.levels_db = out.levels_db.map((row) => row.map((v) => +(v + d).toFixed(3)));
    out.metric = body.metric;
    return route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(out) });
  });
  return page;
}

await step('issue 19.2: switching model drops the last model\'s radius and microphones', async () => {
  const page = await hemiPage();
  await page.goto(`${BASE}/#/hemisphere`);
  await page.waitForSelector('#hemi-plot-a path.band');
  await page.selectOption('#hemi-model', String(OLS.id));
  await page.selectOption('#hemi-dataset', dsA);
  await page.waitForFunction(() => document.querySelectorAll('#hemi-plot-a circle.observer').length > 0);
  await until(() => page.hemi.some((b) => b.model_id === OLS.id && b.radius_m === 3.25), 'OLS at its microphones\' 3.25 m');
  const n = page.hemi.length;
  await page.selectOption('#hemi-model', String(B206.id));
  await until(() => page.hemi.length > n && page.hemi.at(-1).model_id === B206.id, 'a request for the 206B');
  await page.waitForLoadState('networkidle');
  const last = page.hemi.at(-1);
  const R = b206Model.rotor.radius_m;
  console.log(`        206B after OLS: radius ${last.radius_m} m = ${(last.radius_m / R).toFixed(2)} R`);
  assert.ok(last.radius_m >= 1.05 * R, `the 206B's sphere outside its rotor (${last.radius_m} m, R ${R} m), not the OLS's 3.25 m`);
  assert.equal(await page.locator('#hemi-plot-a circle.observer').count(), 0, 'the OLS dataset\'s microphones are gone');
  assert.match(await page.locator('#hemi-dsnote').innerText(), /not on model/);
  await shot(page, 'hemisphere-switched');
  assertClean(page, 'hemisphere model switch');
  await page.close();
});

await step('issue 19.2: a sphere inside one rotor radius and levels of 150 dB or more are warned of', async () => {
  const page = await hemiPage(() => 80); // the fixture's 71–99 dB become 151–179 dB
  await page.goto(`${BASE}/#/hemisphere`);
  await page.waitForSelector('#hemi-plot-a path.band');
  await page.selectOption('#hemi-model', String(OLS.id));
  await page.waitForSelector('#hemi-warn-a:not([hidden])');
  assert.match(await page.locator('#hemi-warn-a').innerText(), /implausible/);
  await page.fill('#hemi-radius', '0.5');
  await page.press('#hemi-radius', 'Tab');
  await until(() => page.hemi.at(-1).radius_m === 0.5, 'radius 0.5 m sent');
  await until(async () => /inside about one rotor radius/.test(await page.locator('#hemi-warn-a').innerText()), 'near-field warning');
  assert.match(await page.locator('#hemi-warn-a').innerText(), /0\.52 R/, '0.5 m of the OLS (R 0.957 m)');
  await shot(page, 'hemisphere-warning');
  assertClean(page, 'hemisphere warnings');
  await page.close();
});

await step('issue 19.2: side by side, both panels show one metric on one colour scale, and say so', async () => {
  // panel B (conventional, or physics at another condition) 6 dB louder than A
  const page = await hemiPage((b) => (b.method === 'conventional' || b.condition?.lambda === 0.02 ? 6 : 0));
  await page.goto(`${BASE}/#/hemisphere`);
  await page.waitForSelector('#hemi-plot-a path.band');
  await page.selectOption('#hemi-model', String(OLS.id));
  await page.selectOption('#hemi-band', '2');
  await page.check('#hemi-compare');
  await page.selectOption('#hemi-methodB', 'conventional');
  await until(() => page.hemi.some((b) => b.method === 'conventional'), 'conventional request');
  await page.waitForLoadState('networkidle');
  await page.waitForSelector('#hemi-plot-b path.band');
  const conv = page.hemi.filter((b) => b.method === 'conventional').at(-1);
  const phys = page.hemi.filter((b) => b.method !== 'conventional').at(-1);
  assert.equal(phys.metric, conv.metric, `panel A (${phys.metric}) and panel B (${conv.metric}) map one metric`);
  const sw = (k) => page.locator(`#hemi-plot-${k} rect.swatch`).evaluateAll((els) => els.map((e) => e.dataset.threshold).join(','));
  assert.equal(await sw('a'), await sw('b'), 'one colour scale');
  const legend = (k) => page.locator(`#hemi-plot-${k} .legend text`).evaluateAll((els) => els.map((e) => e.textContent));
  for (const k of ['a', 'b']) {
    const t = (await legend(k)).join(' ');
    assert.match(t, /OASPL/, `panel ${k} legend names the metric: ${t}`);
    assert.match(t, /dB re 20 µPa/, `panel ${k} legend gives the reference`);
  }
  assert.match(await page.locator('#hemi-share').innerText(), /Panels A and B: OASPL .*one colour scale/);
  await shot(page, 'hemisphere-side-by-side-conventional');
  // physics against physics at another λ: one scale too
  await page.selectOption('#hemi-methodB', 'physics');
  const lamB = page.locator('#view-hemisphere .card:has(#hemi-methodB) fieldset.condition input[type=number]').nth(3);
  await lamB.fill('0.02');
  await lamB.press('Tab');
  await until(() => page.hemi.some((b) => b.method !== 'conventional' && b.condition.lambda === 0.02), 'panel B at λ 0.02');
  await page.waitForLoadState('networkidle');
  await sleep(300);
  assert.equal(await sw('a'), await sw('b'), 'one colour scale (physics B)');
  const thr = (await sw('a')).split(',').map(Number);
  // the shared 2 dB bands span both panels: A's fixture tops out at 98.7 dB, B's at 104.7 dB
  assert.ok(Math.max(...thr) > 99, `the scale reaches panel B's levels (${Math.max(...thr)} dB)`);
  await shot(page, 'hemisphere-side-by-side');
  assertClean(page, 'side by side');
  await page.close();
});

// ---------------------------------------------------------------- item 3: data in and out
await step('issue 19.3: a dataset file is uploaded (POST /datasets); a bad one shows the server\'s problem', async () => {
  const page = await openPage();
  await page.goto(`${BASE}/#/models`);
  await page.waitForSelector('#ds-file');
  const good = { ...fx.datasetInput(), name: 'UI19 uploaded' };
  await page.setInputFiles('#ds-file', { name: 'upload.json', mimeType: 'application/json', buffer: Buffer.from(JSON.stringify(good)) });
  const answer = page.waitForResponse((r) => r.url().endsWith('/datasets') && r.request().method() === 'POST');
  await page.click('#ds-upload');
  const res = await answer;
  assert.equal(res.status(), 201);
  const id = String((await res.json()).id);
  await until(async () => (await page.locator('#ds-status').innerText()).includes(`dataset ${id}`), 'stored status');
  await page.waitForSelector(`#datasets-list tr[data-id="${id}"]`);
  assert.match(await page.locator(`#datasets-list tr[data-id="${id}"]`).innerText(), /UI19 uploaded/);
  const bad = { ...good, name: 'UI19 bad', rotor: { ...good.rotor, radius_m: -1 } };
  await page.setInputFiles('#ds-file', { name: 'bad.json', mimeType: 'application/json', buffer: Buffer.from(JSON.stringify(bad)) });
  const badAnswer = page.waitForResponse((r) => r.url().endsWith('/datasets') && r.request().method() === 'POST');
  await page.click('#ds-upload');
  const br = await badAnswer;
  const problem = await br.json();
  assert.ok(br.status() >= 400 && problem.detail, 'the server refuses it');
  await page.waitForSelector('#ds-errors .problem');
  const shown = await page.locator('#ds-errors .problem').innerText();
  assert.ok(shown.includes(problem.detail), `the server's detail shown: ${shown}`);
  assert.match(shown, new RegExp(String(br.status())));
  console.log(`        bad upload: ${shown.replace(/\s+/g, ' ')}`);
  await shot(page, 'models-upload');
  assertClean(page, 'dataset upload');
  await page.close();
});

await step('issue 19.3: flight-test recordings start a processing job (POST /process) that ends in a dataset', async () => {
  const page = await openPage();
  const spec = JSON.parse(readFileSync(join(ROOT, 'api', 'openapi.json'), 'utf8'));
  const example = spec.paths['/process'].post.requestBody.content['application/json'].examples.example.value;
  const sent = [];
  await page.route('**/process', (r) => { sent.push(r.request().postDataJSON()); return r.fulfill({ status: 202, contentType: 'application/json', body: JSON.stringify({ job_id: 9101, location: '/jobs/9101' }) }); });
  const ev = [
    { event: 'progress', data: { id: 9101, kind: 'process', state: 'running', progress: 0.5, iteration: 1, evaluations: 0, created_at: '2026-01-01T00:00:00Z', attempts: 1 } },
    { event: 'end', data: { id: 9101, kind: 'process', state: 'succeeded', progress: 1, iteration: 2, evaluations: 0, dataset_id: +dsA, result: { assumed_level_tpp: false, warnings: ['fixture warning'] }, created_at: '2026-01-01T00:00:00Z', attempts: 1 } }];
  await page.route('**/jobs/9101/events', (r) => r.fulfill({ status: 200, contentType: 'text/event-stream',
    body: ev.map((e, k) => `id: ${k + 1}\nevent: ${e.event}\ndata: ${JSON.stringify(e.data)}\n\n`).join('') }));
  await page.goto(`${BASE}/#/models`);
  await page.waitForSelector('#pr-file');
  await page.setInputFiles('#pr-file', { name: 'flyover.json', mimeType: 'application/json', buffer: Buffer.from(JSON.stringify(example)) });
  await page.click('#pr-start');
  await until(async () => (await page.locator('#pr-status').innerText()).includes(`made dataset ${dsA}`), 'the job\'s dataset named', 10000);
  assert.deepEqual(sent[0], example, 'the file is the request body');
  assert.match(await page.locator('#pr-status').innerText(), /fixture warning/);
  await shot(page, 'models-process');
  // the real server's refusal of a body that is not a processing request: its detail shown
  await page.unroute('**/process');
  await page.setInputFiles('#pr-file', { name: 'empty.json', mimeType: 'application/json', buffer: Buffer.from('{}') });
  const answer = page.waitForResponse((r) => r.url().endsWith('/process') && r.request().method() === 'POST');
  await page.click('#pr-start');
  const res = await answer;
  const problem = await res.json();
  assert.ok(res.status() >= 400, `refused (${res.status()})`);
  await page.waitForSelector('#pr-errors .problem');
  assert.ok((await page.locator('#pr-errors .problem').innerText()).includes(problem.detail), 'the server\'s detail shown');
  assertClean(page, 'process');
  await page.close();
});

await step('issue 19.3: the hemisphere downloads in the service\'s formats, as drawn', async () => {
  const page = await openPage();
  const answers = [];
  page.on('request', (r) => { if (r.url().endsWith('/hemisphere') && r.method() === 'POST') answers.push(r.postDataJSON()); });
  await page.goto(`${BASE}/#/hemisphere`);
  await page.selectOption('#hemi-model', String(OLS.id));
  await page.waitForSelector('#hemi-download-a button[data-format=csv]');
  await page.waitForLoadState('networkidle');
  const shown = answers.filter((b) => !b.format).at(-1);
  const json = (await api('POST', '/hemisphere', shown)).data;
  const csv = await downloaded(page, () => page.click('#hemi-download-a button[data-format=csv]'));
  const req = answers.at(-1);
  assert.equal(req.format, 'csv');
  for (const k of ['model_id', 'metric', 'radius_m', 'azimuth_step_deg', 'elevation_step_deg', 'samples']) assert.equal(req[k], shown[k], `${k} as drawn`);
  assert.deepEqual(req.condition, shown.condition, 'the condition as drawn');
  assert.match(csv.name, /\.csv$/);
  const rows = csv.bytes.toString('utf8').split('\n').filter((l) => l && !l.startsWith('#'));
  const header = rows[0].split(',');
  assert.equal(header[0], 'elevation_deg');
  assert.deepEqual(header.slice(1).map(Number), json.azimuth_deg, 'one column per azimuth');
  assert.equal(rows.length - 1, json.elevation_deg.length, 'one row per elevation');
  assert.ok(Math.abs(+rows[1].split(',')[1] - json.levels_db[0][0]) < 1e-3, 'the levels');
  const hem = await downloaded(page, () => page.click('#hemi-download-a button[data-format="norah2-hem"]'));
  assert.match(hem.name, /\.hem$/);
  assert.ok(hem.bytes.length > 200, `a NORAH2 table (${hem.bytes.length} bytes)`);
  const nc = await downloaded(page, () => page.click('#hemi-download-a button[data-format="aam-netcdf"]'));
  assert.equal(nc.bytes.subarray(0, 3).toString('latin1'), 'CDF', 'a netCDF file');
  console.log(`        downloads: ${csv.name} (${csv.bytes.length} B), ${hem.name} (${hem.bytes.length} B), ${nc.name} (${nc.bytes.length} B)`);
  await shot(page, 'hemisphere-downloads');
  assertClean(page, 'hemisphere downloads');
  await page.close();
});

await step('issue 19.3/19.4: a time history in ms or azimuth, with its identified point, downloads as CSV and JSON', async () => {
  const page = await openPage();
  let thResp = null;
  page.on('response', async (r) => { if (r.url().endsWith('/timehistory') && r.status() === 200) thResp = await r.json().catch(() => null); });
  await page.goto(`${BASE}/#/models`);
  await page.locator(`#models-list button[aria-label="show model ${OLS.id}"]`).click();
  await page.goto(`${BASE}/#/timehistory`);
  await page.waitForSelector(`#th-model option[value="${OLS.id}"]`, { state: 'attached' });
  await page.selectOption('#th-model', String(OLS.id));
  await page.fill('#th-r', '3.25');
  await page.fill('#th-samples', '256');
  await page.click('#th-compute');
  await page.waitForSelector('#th-pressure .uplot');
  await until(() => thResp && thResp.observers[0].pressure_pa.length === 256, 'the answer');
  await until(async () => (await page.locator('#th-used').innerText()).length > 0, 'which point');
  const T = thResp.period_s;
  const pt = olsModel.points.find((p) => String(p.id) === String(thResp.point_id));
  assert.ok(pt, `the answer names point ${thResp.point_id} of the model`);
  const used = await page.locator('#th-used').innerText();
  assert.ok(used.includes(pt.label) && used.includes(`id ${pt.id}`), `the identified point used is named: ${used}`);
  const axis = () => page.evaluate(() => { const u = document.querySelector('#th-pressure').uplot; return { label: u.axes[0].label, max: Math.max(...u.data[0]) }; });
  let a = await axis();
  assert.equal(a.label, 't (ms)');
  assert.ok(a.max < T * 1000 && a.max > 0.9 * T * 1000, `time in ms over one period (${a.max} of ${T * 1000} ms)`);
  await page.selectOption('#th-axis', 'psi');
  a = await axis();
  assert.match(a.label, /ψ \(°\)/);
  assert.ok(a.max < 360 && a.max > 350, `blade 1 azimuth over one revolution (${a.max}°)`);
  const csv = await downloaded(page, () => page.click('#th-download-csv'));
  const lines = csv.bytes.toString('utf8').trim().split('\n');
  const meta = lines.filter((l) => l.startsWith('#')).join('\n');
  assert.match(meta, new RegExp(`point_id: ${pt.id}`), 'the point in the CSV header');
  const rows = lines.filter((l) => !l.startsWith('#'));
  const head = rows[0].split(',');
  assert.deepEqual(head.slice(0, 3), ['t_ms', 'psi_deg', 'pressure_pa']);
  assert.equal(rows.length - 1, 256, 'one row per sample');
  const col = (name) => rows.slice(1).map((r) => +r.split(',')[head.indexOf(name)]);
  col('pressure_pa').forEach((v, k) => assert.ok(Math.abs(v - thResp.observers[0].pressure_pa[k]) < 1e-9, `sample ${k}`));
  assert.ok(Math.abs(col('t_ms')[1] - T * 1000 / 256) < 1e-6, 'time step T/N in ms');
  const js = await downloaded(page, () => page.click('#th-download-json'));
  assert.deepEqual(JSON.parse(js.bytes.toString('utf8')).observers[0].pressure_pa, thResp.observers[0].pressure_pa, 'the JSON is the answer');
  await shot(page, 'timehistory');
  assertClean(page, 'time history');
  await page.close();
});

await step('issue 19.3: a model shows its identified parameter values with units and bounds, and downloads as JSON', async () => {
  const page = await openPage();
  const cat = (await api('GET', '/effects')).data;
  const defs = new Map([...cat.core_params, ...cat.effects.flatMap((e) => e.params)].map((p) => [p.name, p]));
  await page.goto(`${BASE}/#/models`);
  await page.locator(`#models-list button[aria-label="show model ${OLS.id}"]`).click();
  await page.waitForSelector('#model-params tbody tr');
  const params = olsModel.points[0].params;
  assert.equal(await page.locator('#model-params tbody tr').count(), Object.keys(params).length, 'one row per parameter');
  for (const name of ['gamma0', 'A', 'Cv', 'tail_rotor.phase_deg']) {
    const cells = await page.locator(`#model-params tr[data-param="${name}"] td`).allInnerTexts();
    const d = defs.get(name);
    assert.ok(Math.abs(+cells[1] - params[name]) <= 5e-4 * Math.abs(params[name]) + 1e-12, `${name} = ${params[name]} shown as ${cells[1]}`);
    assert.equal(cells[2], d.unit === '' ? '—' : d.unit, `${name} unit`);
    const [lo, hi] = cells[3].split(' – ').map(Number);
    assert.ok(Math.abs(lo - d.min) <= 5e-4 * Math.abs(d.min) + 1e-12 && Math.abs(hi - d.max) <= 5e-4 * Math.abs(d.max), `${name} bounds ${cells[3]} vs ${d.min}–${d.max}`);
  }
  const m = await downloaded(page, () => page.click('#model-download'));
  const got = JSON.parse(m.bytes.toString('utf8'));
  assert.equal(got.id, OLS.id);
  assert.deepEqual(got.points[0].params, params, 'the model record');
  await shot(page, 'models-params');
  assertClean(page, 'model parameters');
  await page.close();
});

// ---------------------------------------------------------------- item 4: legibility
await step('issue 19.4: every map label inside the drawing; the legend names metric, reference and radius', async () => {
  const page = await hemiPage();
  await page.goto(`${BASE}/#/hemisphere`);
  await page.selectOption('#hemi-model', String(OLS.id));
  await page.selectOption('#hemi-dataset', dsA);
  await until(() => page.hemi.some((b) => b.radius_m === 3.25), 'at 3.25 m');
  await page.waitForLoadState('networkidle');
  await sleep(200);
  const boxes = await page.evaluate(() => {
    const svg = document.querySelector('#hemi-plot-a svg');
    const [x0, y0, w, hgt] = svg.getAttribute('viewBox').split(' ').map(Number);
    // each text's box in the drawing's coordinates (the legend sits in a translated group)
    const toSvg = svg.getScreenCTM().inverse();
    return { vb: [x0, y0, w, hgt], texts: [...svg.querySelectorAll('.labels text, .legend text')].map((t) => {
      const b = t.getBBox(), m = toSvg.multiply(t.getScreenCTM());
      const p = (x, y) => { const q = svg.createSVGPoint(); q.x = x; q.y = y; return q.matrixTransform(m); };
      const a = p(b.x, b.y), c = p(b.x + b.width, b.y + b.height);
      return { t: t.textContent, x: a.x, y: a.y, w: c.x - a.x, h: c.y - a.y };
    }) };
  });
  const [x0, y0, w, hgt] = boxes.vb;
  for (const b of boxes.texts) {
    assert.ok(b.x >= x0 && b.y >= y0 && b.x + b.w <= x0 + w && b.y + b.h <= y0 + hgt, `"${b.t}" inside the drawing: ${JSON.stringify(b)}`);
  }
  const retr = boxes.texts.find((b) => /retr/.test(b.t));
  assert.ok(retr, 'the retreating side is labelled');
  const legend = (await page.locator('#hemi-plot-a .legend text').evaluateAll((els) => els.map((e) => e.textContent))).join(' | ');
  assert.match(legend, /BVISPL/);
  assert.match(legend, /dB re 20 µPa/);
  assert.match(legend, /r = 3\.25 m/);
  await shot(page, 'hemisphere-labels');
  assertClean(page, 'labels');
  await page.close();
});

await step('issue 19.4: the comparison gives per-microphone RMS values and says what the sum is', async () => {
  const page = await openPage();
  const mid = OLS.id;
  const c = comparison(mid, dsA);
  await page.route(/\/models\/\d+\/compare\?/, (r) => r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(c) }));
  await page.route(/\/models\/\d+\/diagnose\?/, (r) => r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(diagnosis('tail_rotor')) }));
  await page.route(/\/models\/\d+\/history$/, (r) => r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(history1(mid)) }));
  await page.goto(`${BASE}/#/diagnose`);
  await page.waitForSelector(`#dx-dataset option[value="${dsA}"]`, { state: 'attached' });
  await page.selectOption('#dx-model', String(mid));
  await page.selectOption('#dx-dataset', dsA);
  await page.click('#dx-run');
  await page.waitForSelector('#dx-rms');
  // the fixture's residual: 6 Pa at 2 of 64 samples in every record → RMS √(2·36/64) Pa
  const rms = Math.sqrt(2 * 36 / 64);
  const text = await page.locator('#dx-rms').innerText();
  assert.ok(text.includes(`RMS ${fmt4(rms)} Pa`), `per-microphone RMS ${fmt4(rms)} Pa: ${text}`);
  assert.match(text, /per microphone/);
  assert.match(text, /6 microphone records/);
  assert.match(text, /noise per microphone: RMS 0\.3 Pa/);
  assert.match(await page.locator('#dx-error').innerText(), /1\.84 Pa.*sum over 3 conditions/);
  await shot(page, 'diagnose-rms');
  assertClean(page, 'per-microphone');
  await page.close();
});

await step('issue 19.4: trend and version charts with one point have whole-number axes', async () => {
  const page = await openPage();
  const mid = OLS.id;
  await page.route(/\/models\/\d+\/compare\?/, (r) => r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(comparison(mid, dsA, { conditions: 1 })) }));
  await page.route(/\/models\/\d+\/diagnose\?/, (r) => r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(diagnosis('tail_rotor')) }));
  await page.route(/\/models\/\d+\/history$/, (r) => r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(history1(mid)) }));
  await page.goto(`${BASE}/#/diagnose`);
  await page.waitForSelector(`#dx-dataset option[value="${dsA}"]`, { state: 'attached' });
  await page.selectOption('#dx-model', String(mid));
  await page.selectOption('#dx-dataset', dsA);
  await page.click('#dx-run');
  await page.waitForSelector('#dx-trend .uplot');
  await page.waitForSelector('#dx-history-chart .uplot');
  for (const id of ['dx-trend', 'dx-history-chart']) {
    const ticks = await page.evaluate((i) => { const u = document.getElementById(i).uplot; return { splits: u.axes[0]._splits, values: u.axes[0]._values }; }, id);
    const shownTicks = ticks.splits.filter((_, k) => ticks.values[k] !== '' && ticks.values[k] !== null);
    assert.ok(shownTicks.length >= 1, `${id}: ticks`);
    for (const v of shownTicks) assert.ok(Number.isInteger(v), `${id}: tick ${v} is a whole number (${JSON.stringify(ticks)})`);
  }
  await shot(page, 'diagnose-one-point');
  assertClean(page, 'one point');
  await page.close();
});

await step('issue 19.4: datasets are listed with their rotor\'s name, not its id', async () => {
  const page = await openPage();
  await page.goto(`${BASE}/#/models`);
  await page.waitForSelector(`#datasets-list tr[data-id="${dsA}"]`);
  await until(async () => !/…/.test(await page.locator(`#datasets-list tr[data-id="${dsA}"] td.rotor`).innerText()), 'name resolved');
  const cell = await page.locator(`#datasets-list tr[data-id="${dsA}"] td.rotor`).innerText();
  assert.equal(cell, fx.ROTOR.name);
  assert.doesNotMatch(await page.locator('#datasets-list').innerText(), /rotor \d+/);
  await shot(page, 'models-rotor-names');
  assertClean(page, 'rotor names');
  await page.close();
});

await step('issue 19.4: the measured spectrum is drawn as one bar per harmonic, nothing between harmonics', async () => {
  const page = await hemiPage();
  await page.goto(`${BASE}/#/hemisphere`);
  await page.selectOption('#hemi-model', String(OLS.id));
  await page.selectOption('#hemi-dataset', dsA);
  await page.waitForSelector('#hemi-plot-a circle.observer[data-label=mic4]');
  await page.locator('#hemi-plot-a circle.observer[data-label=mic4]').click();
  await page.waitForSelector('#view-timehistory:not([hidden])');
  await page.waitForSelector('#th-spectrum .uplot');
  await page.waitForLoadState('networkidle');
  await sleep(300);
  const ink = await page.evaluate(() => {
    const u = document.querySelector('#th-spectrum').uplot;
    const cv = u.ctx.canvas, ctx = cv.getContext('2d');
    const img = ctx.getImageData(0, 0, cv.width, cv.height).data;
    const top = Math.ceil(u.bbox.top), bot = Math.floor(u.bbox.top + u.bbox.height);
    // grey-to-black pixels (the measured series is black; the modelled blue, the grid faint)
    const dark = (x) => { let n = 0; for (let y = top; y < bot; y++) { const i = (y * cv.width + x) * 4; if (img[i + 3] > 128 && img[i] < 140 && img[i + 1] < 140 && img[i + 2] < 140) n++; } return n; };
    const n = u.data[0].length;
    const between = [], on = [];
    for (let k = 1; k < n - 1; k++) {
      between.push(dark(Math.round(u.valToPos(u.data[0][k] + 0.5, 'x', true))));
      // the fixture's record repeats every half revolution: its energy is at even harmonics
      if (u.data[0][k] % 2 === 0) on.push(dark(Math.round(u.valToPos(u.data[0][k] + 0.15, 'x', true))));
    }
    return { n, series: u.series.map((s) => s.label), between, on };
  });
  await shot(page, 'timehistory-spectrum');
  assert.ok(ink.series.includes('measured'), `measured drawn: ${ink.series}`);
  const inked = ink.between.filter((v) => v > 0).length;
  console.log(`        ${ink.n} harmonics; columns between harmonics with measured ink: ${inked}; bars with ink: ${ink.on.filter((v) => v > 0).length}`);
  assert.equal(inked, 0, `no line joins the harmonics: ${JSON.stringify(ink.between)}`);
  assert.ok(ink.on.filter((v) => v > 0).length >= 0.8 * ink.on.length, `a bar at (most) even harmonics: ${JSON.stringify(ink.on)}`);
  await shot(page, 'timehistory-spectrum');
  assertClean(page, 'spectrum');
  await page.close();
});

// ---------------------------------------------------------------- item 5: job progress
await step('issue 19.5: a job shows its phase, evaluations and best error with the unit; once finished, its result\'s figures', async () => {
  const page = await openPage();
  await page.route('**/identify', (r) => r.fulfill({ status: 202, contentType: 'application/json', body: JSON.stringify({ job_id: 9201, location: '/jobs/9201' }) }));
  await page.route('**/jobs/9201/events', (r) => r.fulfill({ status: 503, contentType: 'application/problem+json', body: JSON.stringify({ title: 'no stream', status: 503 }) }));
  let polls = 0;
  const base = { id: 9201, kind: 'identify', attempts: 1, created_at: '2026-01-01T00:00:00Z' };
  await page.route('**/jobs/9201', (r) => {
    polls++;
    const job = polls <= 2
      ? { ...base, state: 'running', progress: 0.62, iteration: 30, evaluations: 72, best_error: 30.44, detail: { phase: 'refinement', condition: 'baseline', eta_s: 12 } }
      : { ...base, state: 'succeeded', progress: 1, iteration: 30, evaluations: 72, best_error: 30.44, model_id: OLS.id, result: { error: 7.22, evaluations: 4681 } };
    return r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(job) });
  });
  await page.goto(`${BASE}/#/identify`);
  await page.waitForSelector('#id-effects input[type=checkbox]');
  await page.selectOption('#id-dataset', dsA);
  await page.click('#id-start');
  await page.waitForFunction(() => /running/.test(document.querySelector('#id-job-status').textContent));
  const running = await page.locator('#id-job-status').innerText();
  assert.match(running, /phase refinement/, running);
  assert.match(running, /72 evaluations/);
  assert.match(running, /best error 30\.44 Pa/);
  await shot(page, 'identify-phase');
  await page.waitForFunction(() => document.querySelector('#view-identify .job').dataset.state === 'succeeded', null, { timeout: 15000 });
  const done = await page.locator('#id-job-status').innerText();
  console.log(`        ${running}\n        ${done}`);
  assert.match(done, /final error 7\.22 Pa/, done);
  assert.match(done, /4681 evaluations/);
  assert.doesNotMatch(done, /30\.44|\b72 evaluations/, 'not the swarm\'s figures');
  await shot(page, 'identify-result');
  assertClean(page, 'job figures');
  await page.close();
});

await context.close();
rmSync(userDir, { recursive: true, force: true });
const count = (s) => results.filter((r) => r.status === s).length;
console.log(`UI (issue 19): ${count('pass')} passed, ${count('fail')} failed (${((Date.now() - T0) / 1000).toFixed(1)} s); screenshots tests/artifacts/ui19-*.png`);
process.exit(count('fail') ? 1 : 0);
