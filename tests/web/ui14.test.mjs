// ui14.test.mjs — browser test of issue 14's compare and diagnose views on measurements beyond
// time histories, run by tests/web/test_ui.sh:  node tests/web/ui14.test.mjs http://127.0.0.1:PORT
// The HART II baseline (tests/data/hart2/bl-dataset.json: 221 microphones with BVISPL / LFSPL /
// OASPL on a plane 2.215 m below the hub, C_n M² at 0.87 R, PIV vortex centres) is stored through
// POST /datasets, a model of its rotor identified by a very short job (the drawing is tested, not
// the fit), then the diagnose view is asked for the pair. Expectations come from the dataset file:
// one map point per microphone in each of the three maps, a legend naming the metric and its unit,
// the section-load chart with two curves (measured and model), the vortex chart with one measured
// and one model point per centre. The diagnose request is sent with confirm=0 (the ranking is
// drawn; the re-fit is test_diagnose_levels's). A third check moves the microphones onto a sphere in
// the compare answer (a route answering for the server): the map is then drawn on azimuth and
// elevation. Screenshots: tests/artifacts/ui14-*.png.
import { chromium } from '../../web/node_modules/playwright-core/index.mjs';
import assert from 'node:assert/strict';
import { mkdtempSync, rmSync, mkdirSync, readFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';

const BASE = (process.argv[2] || 'http://127.0.0.1:8080').replace(/\/$/, '');
const ROOT = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const ART = join(ROOT, 'tests', 'artifacts');
mkdirSync(ART, { recursive: true });
const T0 = Date.now();
const results = [];

async function step(name, fn) {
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

const hart = JSON.parse(readFileSync(join(ROOT, 'tests', 'data', 'hart2', 'bl-dataset.json'), 'utf8'));
const cond = hart.conditions[0];
const NMIC = cond.observers.length, NVX = cond.vortices.length;

const userDir = mkdtempSync(join(tmpdir(), 'frame-ui14-'));
const context = await chromium.launchPersistentContext(userDir, {
  executablePath: process.env.FRAME_CHROMIUM || '/usr/bin/chromium', headless: true,
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-quic', '--no-first-run', '--disable-component-update', '--disable-sync'],
  viewport: { width: 1280, height: 1000 },
});
context.setDefaultTimeout(20000);
console.log(`FRAME UI browser tests of issue 14 against ${BASE}`);

let dsId = null, modelId = null;
await step('issue 14: the HART II baseline is stored and a model of its rotor identified', async () => {
  const d = await api('POST', '/datasets', hart);
  assert.equal(d.status, 201, JSON.stringify(d.data));
  dsId = d.data.id;
  const j = await api('POST', '/identify', { dataset_id: dsId, seed: 1, search: ['gamma0'], name: 'HART II BL (ui14)',
    swarm: { particles: 4, iterations: 1, refine: false } });
  assert.ok(j.status === 202 || j.status === 201, JSON.stringify(j.data));
  const jid = j.data.job_id ?? j.data.id;
  const t = Date.now();
  for (;;) {
    const s = await api('GET', `/jobs/${jid}`);
    if (s.data?.state === 'succeeded') { modelId = s.data.model_id; break; }
    if (['failed', 'cancelled'].includes(s.data?.state)) throw new Error(`job ${s.data.state}: ${JSON.stringify(s.data.error)}`);
    if (Date.now() - t > 200000) throw new Error('identification did not finish');
    await sleep(500);
  }
  assert.ok(modelId, 'the job names its model');
});

await step('issue 14: compare draws the level maps, the section-load curves and the vortex positions; diagnose ranks the candidates', async () => {
  assert.ok(modelId && dsId, 'needs the model and the dataset');
  const page = await context.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  await page.route(/\/models\/\d+\/diagnose\?/, (r) => r.continue({ url: r.request().url() + '&confirm=0' }));
  await page.goto(`${BASE}/#/diagnose`);
  await page.waitForSelector(`#dx-model option[value="${modelId}"]`, { state: 'attached' });
  await page.selectOption('#dx-model', String(modelId));
  await page.waitForSelector(`#dx-dataset option[value="${dsId}"]`, { state: 'attached' });
  await page.selectOption('#dx-dataset', String(dsId));
  await page.click('#dx-run');
  await page.waitForSelector('#mx-map-measured', { timeout: 120000 });
  for (const id of ['mx-map-measured', 'mx-map-model', 'mx-map-difference']) {
    const n = await page.locator(`#${id} circle.lv-pt`).count();
    assert.equal(n, NMIC, `${id}: one point per microphone`);
  }
  const legend = await page.locator('#mx-map-measured .lv-legend-title').textContent();
  assert.match(legend, /BVISPL/, 'the legend names the metric');
  assert.match(legend, /dB/, 'the legend names the unit');
  assert.match(await page.locator('#mx-map-difference .lv-legend-title').textContent(), /dB/);
  assert.match(await page.locator('#dx-measurements h4').first().textContent(), /plane 2\.2\d* m below the hub/);
  await page.waitForFunction(() => document.querySelector('#mx-loads')?.dataset.series === '2');
  const vm = await page.locator('#mx-vortices .vx-pt-measured').count(), vd = await page.locator('#mx-vortices .vx-pt-model').count();
  assert.equal(vm, NVX, 'a measured point per vortex centre');
  assert.equal(vd, NVX, 'a model point per vortex centre');
  await page.screenshot({ path: join(ART, 'ui14-compare.png'), fullPage: true });
  await page.locator('#dx-measurements').screenshot({ path: join(ART, 'ui14-maps.png') });
  await page.waitForSelector('#dx-candidate-list li.candidate', { timeout: 240000 });
  const first = await page.locator('#dx-candidate-list li.candidate').first().textContent();
  assert.match(first, /explains/);
  assert.match(await page.locator('#dx-measure-residual').textContent(), /BVISPL|bvispl/);
  await page.locator('#dx-candidates').screenshot({ path: join(ART, 'ui14-diagnose.png') });
  assert.deepEqual(errors, [], 'no page errors');
  await page.close();
});

await step('issue 14: levels off any plane (a sphere of microphones) are drawn on azimuth and elevation', async () => {
  assert.ok(modelId && dsId, 'needs the model and the dataset');
  const real = await api('GET', `/models/${modelId}/compare?dataset=${dsId}`);
  assert.equal(real.status, 200);
  // the same answer with the microphones moved onto a sphere of 3 m about the hub, as a measured hemisphere's cells
  const c = structuredClone(real.data);
  const lv = c.conditions[0].levels;
  lv.plane = { on_plane: false };
  lv.observers.forEach((o, i) => {
    const az = (i % 17) * 2 * Math.PI / 17, el = (10 + 5 * Math.floor(i / 17)) * Math.PI / 180;
    Object.assign(o, { x_m: -3 * Math.cos(el) * Math.cos(az), y_m: 3 * Math.cos(el) * Math.sin(az), z_m: -3 * Math.sin(el) });
  });
  const page = await context.newPage();
  await page.route(/\/models\/\d+\/compare\?/, (r) => r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(c) }));
  await page.route(/\/models\/\d+\/diagnose\?/, (r) => r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify({ candidates: [], unexplained: {} }) }));
  await page.goto(`${BASE}/#/diagnose`);
  await page.waitForSelector(`#dx-model option[value="${modelId}"]`, { state: 'attached' });
  await page.selectOption('#dx-model', String(modelId));
  await page.waitForSelector(`#dx-dataset option[value="${dsId}"]`, { state: 'attached' });
  await page.selectOption('#dx-dataset', String(dsId));
  await page.click('#dx-run');
  await page.waitForSelector('#mx-map-measured');
  assert.match(await page.locator('#dx-measurements h4').first().textContent(), /azimuth and elevation/);
  assert.equal(await page.locator('#mx-map-measured circle.lv-pt').count(), NMIC);
  assert.match(await page.locator('#mx-map-measured').textContent(), /azimuth/);
  await page.locator('#dx-measurements .mx-levels').screenshot({ path: join(ART, 'ui14-sphere.png') });
  await page.close();
});

await context.close();
rmSync(userDir, { recursive: true, force: true });
const count = (s) => results.filter((r) => r.status === s).length;
console.log(`UI (issue 14): ${count('pass')} passed, ${count('fail')} failed (${((Date.now() - T0) / 1000).toFixed(1)} s); screenshots tests/artifacts/ui14-*.png`);
process.exit(count('fail') ? 1 : 0);
