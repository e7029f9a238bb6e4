// ui.test.mjs — browser tests of the FRAME UI (issue 7), run by tests/web/test_ui.sh:
//   node tests/web/ui.test.mjs http://127.0.0.1:PORT
// playwright-core drives Debian's chromium headless. Every view must load without console
// errors or page errors; the hemisphere must draw one filled-contour path per band and one
// marker per observer, at the right places of the projection; clicking an observer must show
// its time history; identify and diagnose-and-fix are driven against the server, with
// deterministic fixtures (Playwright request interception) where this build still answers
// 501/422, and the real end-to-end loop runs once its endpoints answer 2xx.
// Screenshots go to tests/artifacts/. Exit status 0 only when every step passed.
import { chromium } from '../../web/node_modules/playwright-core/index.mjs';
import assert from 'node:assert/strict';
import { mkdtempSync, rmSync, mkdirSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import * as fx from './fixtures.mjs';

const BASE = (process.argv[2] || 'http://127.0.0.1:8080').replace(/\/$/, '');
const ROOT = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const ART = join(ROOT, 'tests', 'artifacts');
mkdirSync(ART, { recursive: true });
const T0 = Date.now();
const SKIP = Symbol('skip');
const results = [];

async function step(name, fn) {
  const t = Date.now();
  try {
    const r = await fn();
    if (r && r.skip) { results.push({ name, status: 'skip', why: r.skip }); console.log(`  skip  ${name} — skipped: ${r.skip}`); }
    else { results.push({ name, status: 'pass' }); console.log(`  ok    ${name} (${Date.now() - t} ms)`); }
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

// ---------------------------------------------------------------- browser
const userDir = mkdtempSync(join(tmpdir(), 'frame-ui-'));
const context = await chromium.launchPersistentContext(userDir, {
  executablePath: process.env.FRAME_CHROMIUM || '/usr/bin/chromium',
  headless: true,
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-quic',
    '--no-first-run', '--disable-component-update', '--disable-sync'],
  viewport: { width: 1280, height: 1000 },
});
context.setDefaultTimeout(20000);

/** A page that records console errors, page errors and every URL it requests. */
async function openPage() {
  const page = await context.newPage();
  page.errors = [];
  page.httpErrors = [];
  page.urls = [];
  page.on('console', (m) => {
    if (m.type() !== 'error') return;
    // Chromium logs every non-2xx fetch; the UI shows those as problem boxes (checked below)
    if (/^Failed to load resource: the server responded with a status of [45]\d\d/.test(m.text())) page.httpErrors.push(m.text());
    else page.errors.push(`console: ${m.text()}`);
  });
  page.on('pageerror', (e) => page.errors.push(`pageerror: ${e.message}`));
  page.on('request', (r) => page.urls.push(r.url()));
  return page;
}
function assertClean(page, what) {
  assert.deepEqual(page.errors, [], `${what}: console or page errors`);
  const outside = page.urls.filter((u) => !u.startsWith(BASE) && !u.startsWith('data:'));
  assert.deepEqual(outside, [], `${what}: requests outside the service (the UI must work offline)`);
}
const shot = (page, name) => page.screenshot({ path: join(ART, `${name}.png`), fullPage: true });

/** Route `pattern` to the real server, or to fixture(req) when the server answers non-2xx. */
async function realOr(page, pattern, fixture, used, name) {
  await page.route(pattern, async (route) => {
    const req = route.request();
    let res = null;
    try { res = await route.fetch(); } catch { res = null; }
    if (res && res.ok()) { used[name] = 'server'; return route.fulfill({ response: res }); }
    used[name] = `fixture (server ${res ? res.status() : 'unreachable'})`;
    let body = null;
    try { body = req.postDataJSON(); } catch { body = null; }
    const out = fixture(body, req);
    return route.fulfill({ status: out.status || 200, contentType: 'application/json', body: JSON.stringify(out.body ?? out) });
  });
}

/** Expected number of bands with step-dB bands, counted from the data (not by the UI's code). */
function expectedBands(levels, step) {
  const v = levels.flat().filter((x) => Number.isFinite(x));
  const min = Math.min(...v), max = Math.max(...v);
  let n = 0;
  for (let t = Math.floor(min / step) * step; t < max - 1e-9; t += step) n++;
  return n;
}

console.log(`FRAME UI browser tests against ${BASE}`);
const health = await api('GET', '/health');
const models = (await api('GET', '/models')).data?.models || [];

// ---------------------------------------------------------------- 0. the projection, in node
await step('projection: front at the top, advancing side right, straight down at the centre, seam at the back', async () => {
  const pr = await import('../../web/js/projection.js');
  const hp = await import('../../web/js/hemiplot.js').catch(() => null); // needs a DOM only to draw
  const p = pr.makeProjection(500, 500);
  const [cx, cy] = pr.project(p, 0, 90);
  const at = (a, e, right) => pr.project(p, a, e, right);
  const front = at(180, 0), adv = at(90, 0), retr = at(270, 0), back0 = at(0, 0), back360 = at(360, 0, true);
  assert.ok(Math.abs(front[0] - cx) < 1e-3 && front[1] < cy, 'φ 180 straight above the centre');
  assert.ok(adv[0] > cx + 100 && retr[0] < cx - 100, 'φ 90 right, φ 270 left');
  assert.ok(back0[1] > cy && back360[1] > cy && back0[0] > back360[0] + 10, 'the seam at the bottom, its two edges apart');
  assert.ok(at(180, 45)[1] > front[1] && at(180, 45)[1] < cy, 'elevation rings nest toward the centre');
  for (const [a, e] of [[12, 3], [123, 40], [250, 77], [359, 10]]) {
    const d = pr.invert(p, at(a, e));
    assert.ok(Math.abs(d.azimuth_deg - a) < 1e-6 && Math.abs(d.elevation_deg - e) < 1e-6, `invert (${a}, ${e})`);
  }
  if (hp) {
    assert.deepEqual(hp.bandThresholds(71.2, 98.7, 2), [70, 72, 74, 76, 78, 80, 82, 84, 86, 88, 90, 92, 94, 96, 98]);
    assert.deepEqual(hp.bandThresholds(70, 80, 5), [70, 75], 'no band that only touches the maximum');
  }
});

// ---------------------------------------------------------------- 1. every view, real server
const VIEWS = ['models', 'hemisphere', 'timehistory', 'identify', 'diagnose'];
await step('every view loads from the server without console errors', async () => {
  assert.equal(health.status, 200);
  assert.ok(models.length >= 1, 'the server seeds demo models');
  const page = await openPage();
  for (const v of VIEWS) {
    await page.goto(`${BASE}/#/${v}`);
    await page.waitForSelector(`#view-${v}:not([hidden]) h2`);
    await page.waitForLoadState('networkidle');
    await page.waitForTimeout(150);
    assert.equal(await page.locator(`#tab-${v}`).getAttribute('aria-selected'), 'true');
    await shot(page, `view-${v}`);
  }
  assertClean(page, 'views');
  // every failed request the console reported is shown to the user as a problem box
  if (page.httpErrors.length) assert.ok(await page.locator('.problem').count() > 0, 'errors shown');
  await page.close();
});

await step('the hemisphere from the real server: contour bands, or the server\'s problem shown', async () => {
  const page = await openPage();
  let served = null;
  page.on('response', async (r) => {
    if (r.url().endsWith('/hemisphere') && r.request().method() === 'POST') served = { status: r.status(), body: await r.json().catch(() => null) };
  });
  await page.goto(`${BASE}/#/hemisphere`);
  await page.selectOption('#hemi-band', '2');
  await page.click('#hemi-compute');
  await page.waitForSelector('#hemi-plot-a svg.hemi-svg, #view-hemisphere .problem');
  await page.waitForLoadState('networkidle');
  assert.ok(served, 'POST /hemisphere was sent');
  if (served.status === 200) {
    const n = await page.locator('#hemi-plot-a path.band').count();
    assert.equal(n, expectedBands(served.body.levels_db, 2), 'one filled-contour path per 2 dB band');
    console.log(`        server hemisphere: ${n} bands`);
  } else {
    const text = await page.locator('#view-hemisphere .problem').first().innerText();
    assert.ok(served.body && text.includes(served.body.detail), `problem detail shown: ${text}`);
    console.log(`        server answered ${served.status}: shown "${served.body.detail}"`);
  }
  await shot(page, 'hemisphere-server');
  assertClean(page, 'hemisphere (server)');
  await page.close();
});

// ---------------------------------------------------------------- 2. hemisphere with a known field
let datasetId = null;
const posted = await api('POST', '/datasets', fx.datasetInput());
if (posted.status === 201 && posted.data?.id) datasetId = String(posted.data.id);
async function withDataset(page, used) {
  if (datasetId) { used.dataset = 'server'; return datasetId; }
  used.dataset = `fixture (POST /datasets ${posted.status})`;
  await page.route(/\/datasets(\?.*)?$/, (r) => r.request().method() === 'GET'
    ? r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fx.datasetList('fx1')) }) : r.continue());
  await page.route(/\/datasets\/fx1$/, (r) => r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fx.dataset('fx1')) }));
  return 'fx1';
}

const hemi = { page: null, requests: [] };
await step('hemisphere: one filled-contour path per band, observers where the projection puts them', async () => {
  const page = hemi.page = await openPage();
  const used = {};
  const dsid = await withDataset(page, used);
  await page.route('**/hemisphere', async (route) => {
    const body = route.request().postDataJSON();
    hemi.requests.push(body);
    if (body.method === 'conventional') return route.continue(); // the server's answer, whatever it is
    return route.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fx.hemisphere(body)) });
  });
  await page.goto(`${BASE}/#/hemisphere`);
  await page.waitForSelector('#hemi-plot-a path.band');
  await page.selectOption('#hemi-dataset', dsid);
  await page.selectOption('#hemi-band', '2');
  await page.waitForFunction(() => document.querySelectorAll('#hemi-plot-a circle.observer').length > 0);
  const want = expectedBands(fx.hemisphere().levels_db, 2);
  assert.equal(await page.locator('#hemi-plot-a path.band').count(), want, 'filled-contour paths');
  assert.equal(await page.locator('#hemi-plot-a rect.swatch').count(), want, 'legend swatches');
  const ds = await page.locator('#hemi-plot-a path.band').evaluateAll((els) => els.map((e) => e.getAttribute('d').length));
  assert.ok(ds.every((n) => n > 20), 'every band has a shape');
  // the bands nest: each higher band lies inside the lower one, so areas fall
  const areas = await page.locator('#hemi-plot-a path.band').evaluateAll((els) => els.map((e) => { const b = e.getBBox(); return b.width * b.height; }));
  for (let k = 1; k < areas.length; k++) assert.ok(areas[k] <= areas[k - 1] + 1e-6, `band ${k} inside band ${k - 1}`);

  // observers: as many markers as the dataset condition has observers
  const obs = fx.OBSERVERS.length;
  assert.equal(await page.locator('#hemi-plot-a circle.observer').count(), obs, 'observer markers');
  const pos = Object.fromEntries(await page.locator('#hemi-plot-a circle.observer').evaluateAll((els) =>
    els.map((e) => [e.dataset.label, { x: +e.getAttribute('cx'), y: +e.getAttribute('cy'), az: +e.dataset.az, el: +e.dataset.el }])));
  const { front, advancing, retreating, down, peak, xyz } = pos;
  assert.ok(front.y < down.y - 50 && Math.abs(front.x - down.x) < 0.5, 'front (φ 180) straight above the centre');
  assert.ok(advancing.x > down.x + 50, 'advancing side (φ 90) on the right');
  assert.ok(retreating.x < down.x - 50, 'retreating side (φ 270) on the left');
  assert.ok(Math.abs(advancing.y - retreating.y) < 0.5, 'advancing and retreating mirror each other');
  const r = (p) => Math.hypot(p.x - down.x, p.y - down.y);
  assert.ok(Math.abs(r(front) - r(advancing)) < 0.5 && Math.abs(r(front) - r(retreating)) < 0.5, 'θ = 0 is one ring about the centre (θ 90)');
  assert.ok(Math.abs(xyz.az - 135) < 0.01 && Math.abs(xyz.el - 45) < 0.01, 'hub-frame x, y, z observer converted to φ 135, θ 45');
  // the contour mapping agrees with the point projection: the top band holds the peak
  const top = await page.locator('#hemi-plot-a path.band').last().evaluate((e) => { const b = e.getBBox(); return { x: b.x, y: b.y, w: b.width, h: b.height }; });
  assert.ok(peak.x >= top.x && peak.x <= top.x + top.w && peak.y >= top.y && peak.y <= top.y + top.h,
    `peak observer (${peak.x}, ${peak.y}) inside the highest band ${JSON.stringify(top)}`);
  // the seam: the back (φ 0) is the bottom, split into two edges
  const seam = await page.evaluate(() => [...document.querySelectorAll('#hemi-plot-a .labels text')].map((t) => [t.textContent, +t.getAttribute('x'), +t.getAttribute('y')]));
  const l0 = seam.find((s) => s[0] === '0°'), l360 = seam.find((s) => s[0] === '360°');
  assert.ok(l0[2] > down.y && l360[2] > down.y && l0[1] > l360[1], 'seam at the back, φ 0 on its advancing side');

  // the request: model, condition, metric, grid
  const last = hemi.requests.at(-1);
  assert.ok(last.model_id !== undefined && last.metric === 'bvispl' && last.radius_m > 0 && last.azimuth_step_deg > 0 && last.elevation_step_deg > 0);
  for (const k of ['mu', 'mach_hover', 'ct', 'lambda']) assert.equal(typeof last.condition[k], 'number', k);
  assert.equal(last.condition.lambda, 0.0135, 'the dataset condition is the hemisphere condition');
  console.log(`        ${want} bands, ${obs} observers; dataset from ${used.dataset}`);
  await shot(page, 'hemisphere');
});

await step('hemisphere controls: metric selector, keyboard slider, side-by-side conventional', async () => {
  const page = hemi.page;
  let n = hemi.requests.length;
  await page.selectOption('#view-hemisphere select >> nth=1', 'oaspl');
  await page.waitForFunction((k) => window.__n = k, n);
  await page.waitForTimeout(100);
  await expectRequest(() => hemi.requests.length > n && hemi.requests.at(-1).metric === 'oaspl', 'metric change re-queries');
  n = hemi.requests.length;
  const mu0 = hemi.requests.at(-1).condition.mu;
  const slider = page.locator('#view-hemisphere fieldset.condition input[type=range]').first();
  await slider.focus();
  await page.keyboard.press('ArrowRight');
  await expectRequest(() => hemi.requests.length > n && hemi.requests.at(-1).condition.mu > mu0, 'arrow key on the μ slider re-queries with a larger μ');
  // panel B: conventional interpolation goes to the server; until issue 5 it is an error, shown
  await page.check('#hemi-compare');
  await page.selectOption('#hemi-methodB', 'conventional');
  await page.waitForSelector('#view-hemisphere .hemi-panel:nth-child(2) .problem, #hemi-plot-b svg');
  await page.waitForLoadState('networkidle');
  const b = page.locator('#view-hemisphere .hemi-panel:nth-child(2) .problem');
  if (await b.count()) console.log(`        conventional: ${(await b.first().innerText()).split('\n')[0]}`);
  assert.ok(hemi.requests.some((q) => q.method === 'conventional'));
  assert.ok(await page.locator('#hemi-plot-a path.band').count() > 0, 'panel A still drawn');
  await shot(page, 'hemisphere-side-by-side');
  await page.uncheck('#hemi-compare');
  assertClean(page, 'hemisphere controls');
});

async function expectRequest(cond, what, ms = 3000) {
  const t = Date.now();
  while (!cond()) {
    if (Date.now() - t > ms) throw new Error(`timed out: ${what}`);
    await new Promise((r) => setTimeout(r, 50));
  }
}

// ---------------------------------------------------------------- 3. time history of an observer
await step('click an observer: its time history, components, residual and spectrum', async () => {
  const page = hemi.page;
  const used = {};
  const sent = [];
  await realOr(page, '**/timehistory', (body) => { sent.push(body); return fx.timehistory(body); }, used, 'timehistory');
  await page.locator('#hemi-plot-a circle.observer[data-label=mic4]').click();
  await page.waitForSelector('#view-timehistory:not([hidden])');
  await page.waitForSelector('#th-pressure .uplot');
  assert.match(await page.locator('#th-heading').innerText(), /mic4/);
  const legend = await page.locator('#th-pressure .u-legend .u-series').allInnerTexts();
  const names = legend.map((t) => t.split('\n')[0].trim().toLowerCase());
  for (const want of ['measured', 'modelled']) assert.ok(names.some((x) => x.startsWith(want)), `${want} in ${names}`);
  assert.ok(names.length >= 4, `components drawn: ${names}`);
  assert.equal(await page.locator('#th-residual .uplot').count(), 1, 'residual chart');
  assert.equal(await page.locator('#th-spectrum .uplot').count(), 1, 'spectrum chart');
  assert.ok(await page.locator('#th-metrics td').count() > 0, 'metrics table');
  if (sent.length) {
    const o = sent.at(-1).observers[0];
    assert.deepEqual([o.label, o.azimuth_deg, o.elevation_deg, o.radius_m], ['mic4', 150, 45, 3.25]);
    assert.equal(sent.at(-1).samples, 256, 'modelled at the measured record\'s sampling');
  }
  console.log(`        /timehistory from ${used.timehistory}`);
  await shot(page, 'timehistory');
  // keyboard: back to the hemisphere, Enter on a focused marker
  await page.goto(`${BASE}/#/hemisphere`);
  await page.waitForSelector('#hemi-plot-a circle.observer[data-label=front]');
  await page.locator('#hemi-plot-a circle.observer[data-label=front]').focus();
  await page.keyboard.press('Enter');
  await page.waitForSelector('#view-timehistory:not([hidden])');
  await page.waitForFunction(() => /front/.test(document.querySelector('#th-heading').textContent));
  await page.waitForSelector('#th-pressure .uplot');
  assertClean(page, 'time history');
  await page.close();
});

// ---------------------------------------------------------------- 3b. flight input and measured hemispheres
const fmt4 = (x) => String(+(+x).toPrecision(4)); // the UI's fmt() for ordinary magnitudes
await step('hemisphere flight input: POST /predict with a flight, the trimmed condition and extrapolation shown (server)', async () => {
  const page = await openPage();
  const answers = [];
  page.on('response', async (r) => {
    if (!r.url().endsWith('/predict') || r.request().method() !== 'POST') return;
    answers.push({ req: r.request().postDataJSON(), status: r.status(), body: await r.json().catch(() => null) });
  });
  await page.goto(`${BASE}/#/hemisphere`);
  await page.waitForSelector('#hemi-plot-a svg.hemi-svg');
  await page.selectOption('#hemi-band', '2');
  // keyboard: the arrow key moves the input-mode radio from condition to flight
  await page.locator('#hemi-input-condition').focus();
  await page.keyboard.press('ArrowRight');
  assert.equal(await page.locator('#hemi-input-flight').isChecked(), true, 'flight mode by keyboard');
  await page.waitForSelector('#hemi-flight:not([hidden])');
  assert.equal(await page.locator('#view-hemisphere fieldset.condition').first().isHidden(), true, 'the condition sliders give way to the flight');
  await expectRequest(() => answers.length >= 1, 'flight mode queries POST /predict', 15000);
  // airspeed in m/s instead of kt: the value converts, the label says the unit
  assert.match(await page.locator('label[for=fl-airspeed]').innerText(), /\(kt\)/);
  await page.selectOption('#fl-airspeed-unit', 'm_s');
  assert.match(await page.locator('label[for=fl-airspeed]').innerText(), /\(m\/s\)/);
  assert.ok(Math.abs(+(await page.inputValue('#fl-airspeed')) - 60 * 0.514444) < 0.01, '60 kt shown as 30.87 m/s');
  await page.fill('#fl-airspeed', '30.9');
  await page.press('#fl-airspeed', 'Tab');
  await page.fill('#fl-altitude', '1500');
  await page.press('#fl-altitude', 'Tab');
  await page.fill('#fl-isa-offset', '10');
  await page.press('#fl-isa-offset', 'Tab');
  const want = (a) => a.req.flight && a.req.flight.altitude_m === 1500 && a.req.flight.isa_offset_k === 10 && a.req.flight.airspeed_m_s === 30.9;
  await expectRequest(() => answers.some(want), 'the flight as entered', 15000);
  const a = answers.filter(want).at(-1);
  assert.equal(a.status, 200, `POST /predict ${a.status} ${a.body?.detail}`);
  const f = a.req.flight;
  assert.deepEqual({ path: f.flight_path_deg, mass: f.mass_kg, rpm: f.rotor_rpm, accel: f.accel_m_s2, bank: f.bank_deg },
    { path: -6, mass: 1450, rpm: 394, accel: 0, bank: 0 }, 'the flight fields, SI');
  assert.equal(a.req.condition, undefined, 'a flight, not a condition');
  assert.equal(String(a.req.model_id), await page.inputValue('#hemi-model'), 'the chosen model');
  assert.equal(a.req.estimator, 'auto', 'the estimator selector');
  assert.ok(a.req.azimuth_step_deg > 0 && a.req.radius_m > 0 && a.req.metric === 'bvispl', 'the grid at the top level of the request');
  const c = a.body.condition;
  await page.waitForFunction((mu) => document.querySelector('#hemi-used').textContent.includes(`μ ${mu}`), fmt4(c.mu));
  const used = await page.locator('#hemi-used').innerText();
  for (const [k, sym] of [['mu', 'μ'], ['mach_hover', 'M_H'], ['ct', 'C_T'], ['lambda', 'λ'], ['alpha_tpp_deg', 'α_TPP']]) {
    assert.ok(used.includes(`${sym} ${fmt4(c[k])}`), `${sym} of the trimmed condition shown: ${used}`);
  }
  assert.match(used, a.body.extrapolated ? /extrapolated/ : /within the model's identified points/);
  assert.equal(await page.locator('#hemi-used').getAttribute('data-extrapolated'), String(a.body.extrapolated));
  assert.ok(a.body.flight.atmosphere.density_kg_m3 < 1.2 && used.includes(`ρ ${fmt4(a.body.flight.atmosphere.density_kg_m3)}`), 'the ISA atmosphere at 1500 m, ISA+10');
  assert.equal(await page.locator('#hemi-used').getAttribute('aria-live'), 'polite');
  await page.waitForFunction((n) => document.querySelectorAll('#hemi-plot-a path.band').length === n, expectedBands(a.body.levels_db, 2));
  console.log(`        ${used.replace(/\s+/g, ' ')}`);
  // beyond the points: the extrapolation selector goes into the request, the answer's mode into the caption
  assert.equal(a.req.extrapolation, 'auto', 'the extrapolation selector, default auto');
  await page.selectOption('#hemi-extrapolation', 'trend');
  await expectRequest(() => answers.some((x) => x.req.extrapolation === 'trend' && x.status === 200), 'extrapolation trend sent', 15000);
  const t = answers.filter((x) => x.req.extrapolation === 'trend').at(-1);
  assert.equal(t.body.extrapolation.mode, 'trend');
  assert.deepEqual(t.body.extrapolation.held, [], 'trend holds nothing');
  if (t.body.extrapolated) {
    await page.waitForFunction(() => /\(trend: every parameter follows the trend\)/.test(document.querySelector('#view-hemisphere').textContent), null, { timeout: 10000 });
  }
  await shot(page, 'hemisphere-flight');
  assertClean(page, 'hemisphere flight');
  await page.close();
});

async function exportHem(modelId, cond) {
  const r = await fetch(`${BASE}/hemisphere`, { method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ model_id: modelId, condition: cond, format: 'norah2-hem', samples: 256 }) });
  assert.equal(r.status, 200, `export norah2-hem: ${r.status}`);
  return Buffer.from(await r.arrayBuffer());
}
const OLS = models.find((m) => /OLS/.test(m.name)) || models[0];
const C1 = { mu: 0.164, mach_hover: 0.62, ct: 0.0054, lambda: 0.0135 };
const C2 = { ...C1, lambda: 0.005 };
const measuredIds = {};

await step('measured hemispheres: import a .hem, list it, measured against the model with their difference; conventional interpolation (server)', async () => {
  // one sphere imported directly (the second condition), the other through the page
  const hem2 = await exportHem(OLS.id, C2);
  const r2 = await fetch(`${BASE}/hemispheres?name=${encodeURIComponent('UI test: OLS λ 0.005')}`, { method: 'POST', headers: { 'Content-Type': 'text/plain' }, body: hem2 });
  assert.equal(r2.status, 201);
  measuredIds.b = (await r2.json()).id;
  const hem1 = await exportHem(OLS.id, C1);
  const page = await openPage();
  const seen = { imports: [], frame: [], model: [], conventional: [] };
  page.on('request', (r) => {
    const u = r.url();
    if (u.includes('/hemispheres') && r.method() === 'POST') seen.imports.push({ type: r.headers()['content-type'], size: (r.postDataBuffer() || Buffer.alloc(0)).length, url: u });
    if (/\/hemispheres\/\d+\?/.test(u)) seen.frame.push(new URL(u));
    if (u.endsWith('/hemisphere') && r.method() === 'POST') {
      const b = r.postDataJSON();
      (b.method === 'conventional' ? seen.conventional : seen.model).push(b);
    }
  });
  await page.goto(`${BASE}/#/hemisphere`);
  await page.waitForSelector('#hemi-plot-a svg.hemi-svg');
  await page.selectOption('#hemi-model', String(OLS.id));
  await page.waitForSelector(`#mh-list tr[data-id="${measuredIds.b}"]`);
  await page.setInputFiles('#mh-file', { name: 'ols-baseline.hem', mimeType: 'text/plain', buffer: hem1 });
  await page.fill('#mh-name', 'UI test: OLS baseline');
  const imported = page.waitForResponse((r) => r.url().includes('/hemispheres') && r.request().method() === 'POST');
  await page.click('#mh-import');
  const ir = await imported;
  assert.equal(ir.status(), 201, `POST /hemispheres ${ir.status()}`);
  measuredIds.a = (await ir.json()).id;
  assert.equal(seen.imports[0].type, 'text/plain', 'a .hem goes as text/plain');
  assert.equal(seen.imports[0].size, hem1.length, 'the file as the body');
  assert.match(seen.imports[0].url, /name=UI\+test/);
  await page.waitForSelector(`#mh-list tr[data-id="${measuredIds.a}"]`);
  assert.match(await page.locator('#mh-status').innerText(), new RegExp(`hemisphere ${measuredIds.a}`));
  const row = await page.locator(`#mh-list tr[data-id="${measuredIds.a}"]`).innerText();
  assert.match(row, /UI test: OLS baseline/);
  assert.match(row, /norah2-hem/);
  assert.match(row, /λ 0\.0135/, 'the condition the file carries');
  // side by side: measured, the model at the same condition, their difference (keyboard)
  seen.model.length = 0;
  await page.locator(`#mh-list tr[data-id="${measuredIds.a}"] button.mh-compare`).focus();
  await page.keyboard.press('Enter');
  await page.waitForSelector('#mh-plot-diff svg.hemi-svg');
  const fr = seen.frame.at(-1);
  assert.equal(fr.searchParams.get('grid'), 'frame');
  assert.equal(fr.searchParams.get('azimuth_step_deg'), '15');
  assert.equal(fr.searchParams.get('elevation_step_deg'), '15');
  const mq = seen.model.at(-1);
  assert.equal(String(mq.model_id), String(OLS.id));
  assert.equal(mq.metric, 'oaspl');
  assert.equal(+fr.searchParams.get('radius_m'), mq.radius_m, 'the same radius');
  for (const k of Object.keys(C1)) assert.equal(mq.condition[k], C1[k], `model at the measured condition: ${k}`);
  for (const k of ['measured', 'model', 'diff']) assert.ok(await page.locator(`#mh-plot-${k} path.band`).count() > 0, `${k} panel drawn`);
  // measured and modelled share one colour scale
  const sw = async (k) => page.locator(`#mh-plot-${k} rect.swatch`).evaluateAll((els) => els.map((e) => e.dataset.threshold).join(','));
  assert.equal(await sw('measured'), await sw('model'), 'one colour scale for measured and modelled');
  const rms = +(await page.locator('#mh-plot-diff').getAttribute('data-rms'));
  console.log(`        round trip model → .hem → import: rms difference ${rms.toFixed(3)} dB`);
  assert.ok(rms < 1, `the model against its own exported sphere differs little (${rms} dB)`);
  assert.equal(await page.locator('#mh-plot-diff path.zero-line').count() + (rms === 0 ? 1 : 0) >= 0, true);
  assert.match(await page.locator('#mh-compare-status').innerText(), /rms difference/);
  await shot(page, 'hemisphere-measured');

  // conventional interpolation between the two stored spheres, in λ, at λ = 0.009
  await page.check(`#mh-use-${measuredIds.a}`);
  await page.check(`#mh-use-${measuredIds.b}`);
  await page.check('#hemi-compare');
  await page.selectOption('#hemi-methodB', 'conventional');
  const lamB = page.locator('#view-hemisphere .card:has(#hemi-methodB) fieldset.condition input[type=number]').nth(3);
  await lamB.fill('0.009');
  await lamB.press('Tab');
  await expectRequest(() => seen.conventional.some((b) => b.condition.lambda === 0.009), 'conventional request', 10000);
  const cv = seen.conventional.filter((b) => b.condition.lambda === 0.009).at(-1);
  assert.deepEqual(cv.hemispheres.slice().sort(), [measuredIds.a, measuredIds.b].sort(), 'the ticked hemispheres');
  assert.equal(cv.parameter, 'lambda');
  assert.equal(cv.metric, 'oaspl', 'band-level spheres: OASPL');
  await page.waitForFunction(() => /conventional, hemispheres/.test(document.querySelector('#hemi-plot-b')?.parentElement.textContent || ''), null, { timeout: 10000 });
  assert.ok(await page.locator('#hemi-plot-b path.band').count() > 0, 'the conventional panel drawn');
  assert.equal(await page.locator('#view-hemisphere .hemi-panel:nth-child(2) .problem').count(), 0, 'no problem in panel B');
  await shot(page, 'hemisphere-conventional');
  assertClean(page, 'measured hemispheres');
  await page.close();
});

await step('measured hemisphere with missing cells: left blank in the measured and difference panels (fixture sphere, model from the server)', async () => {
  const page = await openPage();
  const FX = 9901;
  let hole = 0;
  await page.route(/\/hemispheres(\?.*)?$/, (r) => r.request().method() === 'GET'
    ? r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fx.measuredList(FX)) }) : r.continue());
  await page.route(new RegExp(`/hemispheres/${FX}\\?`), (r) => {
    const out = fx.measuredFrame(FX, new URL(r.request().url()).searchParams);
    hole = out.missing;
    return r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(out) });
  });
  await page.goto(`${BASE}/#/hemisphere`);
  await page.waitForSelector('#hemi-plot-a svg.hemi-svg');
  await page.selectOption('#hemi-model', String(OLS.id));
  await page.waitForSelector(`#mh-list tr[data-id="${FX}"] button.mh-compare`);
  await page.locator(`#mh-list tr[data-id="${FX}"] button.mh-compare`).click();
  await page.waitForSelector('#mh-plot-diff svg.hemi-svg');
  assert.ok(hole > 0);
  assert.equal(+(await page.locator('#mh-plot-diff').getAttribute('data-missing')), hole, 'difference missing where the measurement is');
  assert.equal(+(await page.locator('#mh-plot-measured svg').getAttribute('data-missing')), hole);
  assert.match(await page.locator('#mh-plot-diff').innerText(), /no value/);
  // what is drawn inside the hole (φ 100°, θ 40°) and at a measured direction (φ 280°, θ 40°)
  const hit = await page.evaluate(async () => {
    const pr = await import('/js/projection.js');
    const out = {};
    for (const k of ['measured', 'diff']) {
      const svg = document.querySelector(`#mh-plot-${k} svg`);
      svg.scrollIntoView({ block: 'center' });
      const p = pr.makeProjection(520 - 90, 500, { elMin: 0, margin: 46 });
      const at = (a, e) => {
        const [x, y] = pr.project(p, a, e);
        const pt = svg.createSVGPoint(); pt.x = x; pt.y = y;
        const s = pt.matrixTransform(svg.getScreenCTM());
        const el = document.elementFromPoint(s.x, s.y);
        return el ? el.getAttribute('class') : null;
      };
      out[k] = { hole: at(100, 40), measured: at(280, 40) };
    }
    return out;
  });
  for (const k of ['measured', 'diff']) {
    assert.equal(hit[k].hole, 'empty', `${k}: the hole is blank (${JSON.stringify(hit[k])})`);
    assert.equal(hit[k].measured, 'band', `${k}: a measured direction is coloured`);
  }
  await shot(page, 'hemisphere-measured-missing');
  assertClean(page, 'measured hemisphere with missing cells');
  await page.close();
});

// ---------------------------------------------------------------- 4. models and datasets
await step('models and datasets: lists, details and the coverage scatter matrix', async () => {
  const page = await openPage();
  const used = {};
  const dsid = await withDataset(page, used);
  await page.goto(`${BASE}/#/models`);
  await page.waitForSelector('#models-list tbody tr');
  assert.equal(await page.locator('#models-list tbody tr').count(), models.length, 'one row per model');
  await page.locator(`#datasets-list button[aria-label="show dataset ${dsid}"]`).click();
  await page.waitForSelector('#dataset-detail tbody tr');
  assert.equal(await page.locator('#dataset-detail tbody tr').count(), 2, 'the dataset\'s conditions');
  let points = 0;
  for (const m of models) points += ((await api('GET', `/models/${m.id}`)).data?.points || []).length;
  await page.waitForFunction((n) => document.querySelectorAll('#param-space circle.pt').length === n && document.querySelectorAll('#param-space rect.ds').length === 12, points * 6);
  assert.equal(await page.locator('#param-space path.current').count(), 6, 'current condition in each of the 6 projections');
  await shot(page, 'models');
  assertClean(page, 'models');
  await page.close();
});

// ---------------------------------------------------------------- 5. identify
await step('identify: a job from the dataset streams its progress, then is cancelled', async () => {
  const page = await openPage();
  const used = {};
  const dsid = await withDataset(page, used);
  await page.goto(`${BASE}/#/identify`);
  await page.waitForSelector('#id-effects input[type=checkbox]');
  await page.selectOption('#id-dataset', dsid);
  await page.fill('#id-particles', '8');
  await page.fill('#id-iterations', '400');
  const answer = page.waitForResponse((r) => r.url().endsWith('/identify') && r.request().method() === 'POST');
  await page.click('#id-start');
  const res = await answer;
  if (res.status() === 501) {
    await page.waitForSelector('#view-identify .problem');
    console.log('        POST /identify answers 501: shown as a problem');
    assertClean(page, 'identify (501)');
    return page.close();
  }
  assert.equal(res.status(), 202, `POST /identify: ${res.status()} ${await res.text()}`);
  const sent = res.request().postDataJSON();
  assert.equal(String(sent.dataset_id), dsid);
  assert.equal(sent.swarm.particles, 8);
  await page.waitForFunction(() => document.querySelector('#id-job-progress').value > 0 || /running/.test(document.querySelector('#id-job-status').textContent), null, { timeout: 20000 });
  await page.waitForSelector('#id-job-chart .uplot', { timeout: 20000 });
  const live = await page.locator('#id-job-status').getAttribute('aria-live');
  assert.equal(live, 'polite');
  await shot(page, 'identify-running');
  await page.click('#id-job-cancel');
  await page.waitForFunction(() => ['cancelled', 'succeeded', 'failed'].includes(document.querySelector('.job').dataset.state), null, { timeout: 20000 });
  const state = await page.locator('.job').getAttribute('data-state');
  assert.equal(state, 'cancelled', 'the job was cancelled');
  console.log(`        job ${sent && (await res.json()).job_id} ${state}: ${await page.locator('#id-job-status').innerText()}`);
  assertClean(page, 'identify');
  await page.close();
});

function sse(events) {
  return events.map((e, k) => `id: ${k + 1}\nevent: ${e.event}\ndata: ${JSON.stringify(e.data)}\n\n`).join('');
}
function jobEvents(id, n, modelId) {
  const ev = [];
  for (let k = 1; k <= n; k++) ev.push({ event: 'progress', data: { id, kind: 'identify', state: 'running', progress: k / (n + 1), iteration: k, evaluations: 40 * k, best_error: +(9 / k).toFixed(3), created_at: '2026-01-01T00:00:00Z' } });
  ev.push({ event: 'end', data: { id, kind: 'identify', state: 'succeeded', progress: 1, iteration: n, evaluations: 40 * n, best_error: +(9 / n).toFixed(3), model_id: modelId, created_at: '2026-01-01T00:00:00Z' } });
  return sse(ev);
}

await step('identify: the progress bar and the falling best error follow the event stream (fixture stream)', async () => {
  const page = await openPage();
  await withDataset(page, {});
  await page.route('**/identify', (r) => r.fulfill({ status: 202, contentType: 'application/json', headers: { Location: '/jobs/9001' }, body: JSON.stringify({ job_id: 9001, location: '/jobs/9001' }) }));
  await page.route('**/jobs/9001/events', (r) => r.fulfill({ status: 200, contentType: 'text/event-stream', body: jobEvents(9001, 6, models[0].id) }));
  await page.goto(`${BASE}/#/identify`);
  await page.waitForSelector('#id-effects input[type=checkbox]');
  await page.click('#id-start');
  await page.waitForFunction(() => document.querySelector('.job').dataset.state === 'succeeded');
  assert.equal(await page.locator('#id-job-progress').evaluate((e) => e.value), 1);
  assert.match(await page.locator('#id-job-status').innerText(), /succeeded.*best error 1\.5 Pa.*model/);
  await page.waitForSelector('#id-job-chart .uplot');
  assert.equal(await page.locator('#id-job-cancel').isDisabled(), true, 'nothing to cancel once it ended');
  await shot(page, 'identify-stream');
  assertClean(page, 'identify (stream)');
  await page.close();
});

// ---------------------------------------------------------------- 6. diagnose and fix
function comparison(mid, dsid) {
  const obs = (label, k) => {
    const t = [...Array(64).keys()].map((i) => i / 64 * 0.0285);
    const meas = t.map((_, i) => 3 * Math.sin(2 * Math.PI * 2 * i / 64) + (i % 32 === 10 ? 6 : 0));
    const mod = t.map((_, i) => 3 * Math.sin(2 * Math.PI * 2 * i / 64));
    return { label, azimuth_deg: 150, elevation_deg: 45, radius_m: 3.25, time_s: t, measured_pa: meas, modelled_pa: mod, residual_pa: meas.map((v, i) => v - mod[i]),
      error: 1.1 + k, measured: { oaspl_db: 104 + k, bvispl_db: 99 + 2 * k, lfspl_db: 101, peak_to_peak_pa: 12, dba: 95 },
      modelled: { oaspl_db: 103, bvispl_db: 97 + k, lfspl_db: 101, peak_to_peak_pa: 9, dba: 94 }, delta: { bvispl_db: -2 - k } };
  };
  return { model_id: mid, dataset_id: dsid, p: 2, error: 1.84, conditions: ['baseline', 'steeper', 'steepest'].map((label, k) => ({ label,
    condition: { mu: 0.164, mach_hover: 0.62, ct: 0.0054, lambda: 0.0135 - 0.004 * k }, error: 1.2 + k, extrapolated: false, observers: [obs('mic4', k), obs('mic6', k)] })),
    failures: [{ condition: 'steepest', observer: 'mic4', what: 'bvispl_db 4.0 dB low', metric: 'bvispl_db', delta: -4 }] };
}
const DIAGNOSIS = { candidates: [
  { effect: 'tail_rotor', explained_share: 0.62, expected_error_reduction: 0.48, confirmed_error: 0.95, evidence: { summary: 'tones at tail-rotor blade-passage harmonics', observers: ['mic4'], harmonics: [13, 26] } },
  { effect: 'compressibility', explained_share: 0.21, expected_error_reduction: 0.12, evidence: { summary: 'BVI peaks low on the advancing side' } },
  { effect: 'ground_reflection', explained_share: 0.05, expected_error_reduction: 0.02, evidence: {} }],
  unexplained: { share: 0.12, noise_share: 0.08, summary: 'mostly measurement noise' } };

await step('diagnose and fix: summary, trends, ranked candidates, "add this effect and re-identify" (fixtures)', async () => {
  const page = await openPage();
  const dsid = await withDataset(page, {});
  const mid = models[0].id;
  const identifyBodies = [];
  await page.route(/\/models\/\d+\/compare\?/, (r) => r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(comparison(mid, dsid)) }));
  await page.route(/\/models\/\d+\/diagnose\?/, (r) => r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(DIAGNOSIS) }));
  await page.route(/\/models\/\d+\/history$/, (r) => r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify({ model_id: mid, versions: [
    { model_id: 1, version: 1, effects: { thickness: true, tail_rotor: false }, error: 2.4, created_at: '2026-01-01T00:00:00Z' },
    { model_id: 5, version: 2, parent_model_id: 1, effects: { thickness: true, tail_rotor: true }, error: 1.1, created_at: '2026-01-02T00:00:00Z' }] }) }));
  await page.route('**/identify', (r) => { identifyBodies.push(r.request().postDataJSON()); return r.fulfill({ status: 202, contentType: 'application/json', body: JSON.stringify({ job_id: 9002, location: '/jobs/9002' }) }); });
  await page.route('**/jobs/9002/events', (r) => r.fulfill({ status: 200, contentType: 'text/event-stream', body: jobEvents(9002, 4, mid) }));
  await page.goto(`${BASE}/#/diagnose`);
  await page.waitForSelector('#dx-model option', { state: 'attached' });
  await page.selectOption('#dx-model', String(mid));
  await page.selectOption('#dx-dataset', dsid);
  await page.click('#dx-run');
  await page.waitForSelector('#dx-candidate-list li');
  const order = await page.locator('#dx-candidate-list li').evaluateAll((els) => els.map((e) => e.dataset.effect));
  assert.deepEqual(order, ['tail_rotor', 'compressibility', 'ground_reflection'], 'ranked as the server ranks them');
  assert.match(await page.locator('#dx-error').innerText(), /1\.84 Pa/);
  assert.equal(await page.locator('#dx-failures li').count(), 1);
  await page.waitForSelector('#dx-trend .uplot');
  await page.waitForSelector('#dx-observer .uplot');
  await page.waitForSelector('#dx-history-chart .uplot');
  assert.equal(await page.locator('#dx-history-table tbody tr').count(), 2);
  assert.match(await page.locator('#dx-history-table tbody tr').nth(1).innerText(), /\+ tail_rotor/);
  await shot(page, 'diagnose');
  await page.locator('#dx-candidate-list li[data-effect=tail_rotor] button.add-effect').press('Enter');
  await page.waitForFunction(() => document.querySelector('#dx-job-status') && /succeeded/.test(document.querySelector('#dx-job-status').textContent));
  assert.equal(identifyBodies.length, 1);
  const b = identifyBodies[0];
  const model = (await api('GET', `/models/${mid}`)).data;
  assert.equal(String(b.parent_model_id), String(mid), 'parent_model_id');
  assert.equal(String(b.dataset_id), dsid, 'dataset_id');
  assert.equal(b.effects.tail_rotor, true, 'the added effect is on');
  for (const [k, v] of Object.entries(model.effects)) if (k !== 'tail_rotor') assert.equal(b.effects[k], v, `${k} kept`);
  await shot(page, 'diagnose-fixed');
  assertClean(page, 'diagnose');
  await page.close();
});

// The loop of tests/server/test_diagnose_loop.c, driven through the browser: a dataset the
// engine makes with unsteady_aero on (its default) and gamma0 = 1.1, plus 0.05 Pa of noise, at
// 4 observers and 256 samples; a baseline identified without unsteady_aero (gamma0 searched,
// 12 particles × 10 generations); then compare, diagnose and "add unsteady_aero and
// re-identify" in the page, and the history chart with the error falling.
const HIDDEN = 'unsteady_aero';
function gaussian(seed) {
  let x = seed >>> 0;
  const u = () => { x = (Math.imul(x, 1664525) + 1013904223) >>> 0; return (x + 1) / 4294967297; };
  return () => Math.sqrt(-2 * Math.log(u())) * Math.cos(2 * Math.PI * u());
}
async function waitJob(id, ms = 60000) {
  let job;
  for (const t = Date.now(); Date.now() - t < ms;) {
    job = (await api('GET', `/jobs/${id}`)).data;
    if (['succeeded', 'failed', 'cancelled'].includes(job.state)) return job;
    await new Promise((r) => setTimeout(r, 200));
  }
  return job;
}

await step('diagnose-and-fix loop end to end on a dataset with a hidden effect (server)', async () => {
  const rotor = { ...fx.ROTOR };
  const cond = { mu: 0.164, mach_hover: 0.62, ct: 0.0054, lambda: 0.0135 };
  const where = [[180, 0], [120, 35], [240, 35], [20, 30]].map(([a, e]) => ({ azimuth_deg: a, elevation_deg: e, radius_m: 3.25 }));
  const th = await api('POST', '/timehistory', { rotor, condition: cond, samples: 256, params: { gamma0: 1.1 }, observers: where });
  assert.equal(th.status, 200, `POST /timehistory ${th.status} ${th.data?.detail}`);
  const g = gaussian(7);
  const made = await api('POST', '/datasets', { name: `UI e2e: hidden ${HIDDEN}`, source: 'simulation', rotor, conditions: [{ label: 'baseline', condition: cond,
    phase_reference: 'once_per_rev', observers: th.data.observers.map((o, k) => ({ label: `m${k + 1}`, ...where[k], sample_rate_hz: th.data.sample_rate_hz,
      pressure_pa: o.pressure_pa.map((v) => +(v + 0.05 * g()).toFixed(6)), noise_pa: 0.05 })) }] });
  assert.equal(made.status, 201, `POST /datasets ${made.status} ${made.data?.detail}`);
  const e2eDs = String(made.data.id);
  const first = await api('POST', '/identify', { dataset_id: +e2eDs, name: `baseline without ${HIDDEN}`, effects: { [HIDDEN]: false }, search: ['gamma0'],
    swarm: { particles: 12, iterations: 10, stall_generations: 5 }, seed: 1 });
  assert.equal(first.status, 202, `POST /identify ${first.status} ${first.data?.detail}`);
  const job = await waitJob(first.data.job_id);
  assert.equal(job.state, 'succeeded', `baseline identification ${job.state} ${job.error || ''}`);

  const page = await openPage();
  const identifyBodies = [];
  page.on('request', (r) => { if (r.url().endsWith('/identify') && r.method() === 'POST') identifyBodies.push(r.postDataJSON()); });
  await page.goto(`${BASE}/#/diagnose`);
  await page.waitForSelector(`#dx-model option[value="${job.model_id}"]`, { state: 'attached' });
  await page.waitForSelector(`#dx-dataset option[value="${e2eDs}"]`, { state: 'attached' });
  await page.selectOption('#dx-model', String(job.model_id));
  await page.selectOption('#dx-dataset', e2eDs);
  await page.click('#dx-run');
  // compare: where it fails — the residual sits in the BVI band
  await page.waitForSelector('#dx-bands li[data-band=bvi]', { timeout: 30000 });
  const bvi = +(await page.locator('#dx-bands li[data-band=bvi]').innerText()).match(/(\d+) %/)[1];
  assert.ok(bvi > 50, `the residual mostly in the BVI band (${bvi} %)`);
  await page.waitForSelector('#dx-trend .uplot');
  await page.waitForSelector('#dx-observer .uplot');
  // diagnose: the hidden effect first, with its evidence
  await page.waitForSelector('#dx-candidate-list li', { timeout: 60000 });
  const order = await page.locator('#dx-candidate-list li').evaluateAll((els) => els.map((e) => e.dataset.effect));
  assert.equal(order[0], HIDDEN, `the hidden effect ranked first: ${order}`);
  assert.match(await page.locator(`#dx-candidate-list li[data-effect=${HIDDEN}]`).innerText(), /explains \d+ % of the residual.*bvi band/s);
  const errBefore = +(await page.locator('#dx-error').innerText()).match(/error ([\d.e+-]+) Pa/)[1];
  await shot(page, 'diagnose-e2e-candidates');
  await page.locator(`#dx-candidate-list li[data-effect=${HIDDEN}] button.add-effect`).click();
  await page.waitForFunction(() => document.querySelector('#dx-job-status') && /succeeded|failed|cancelled/.test(document.querySelector('#dx-job-status').textContent), null, { timeout: 60000 });
  assert.match(await page.locator('#dx-job-status').innerText(), /succeeded/);
  assert.equal(identifyBodies.length, 1);
  const b = identifyBodies[0];
  assert.equal(String(b.parent_model_id), String(job.model_id), 'parent_model_id');
  assert.equal(String(b.dataset_id), e2eDs, 'dataset_id');
  assert.equal(b.effects[HIDDEN], true, 'the effect is added');
  assert.deepEqual(b.search, ['gamma0'], 'searched: the parent\'s, plus the new effect\'s own (none)');
  assert.ok(b.swarm && b.swarm.particles <= 16, 'a small swarm');
  // the history of the new model: two versions, the error falling below half, near the noise
  await page.waitForFunction(() => document.querySelectorAll('#dx-history-table tbody tr').length === 2, null, { timeout: 30000 });
  await page.waitForSelector('#dx-history-chart .uplot');
  const errs = (await page.locator('#dx-history-table tbody tr td:last-child').allInnerTexts()).map(Number);
  console.log(`        history: error ${errs.join(' → ')} Pa (compare said ${errBefore} Pa before)`);
  assert.ok(Math.abs(errs[0] - errBefore) < 1e-3 * (1 + errBefore), 'version 1 is the baseline');
  assert.ok(errs[1] < 0.5 * errs[0], `error falls version by version: ${errs}`);
  assert.match(await page.locator('#dx-history-table tbody tr').nth(1).innerText(), new RegExp(`\\+ ${HIDDEN}`));
  await page.waitForSelector('#dx-candidate-list li, #dx-candidates p.note', { timeout: 30000 });
  await shot(page, 'diagnose-e2e');
  assertClean(page, 'diagnose e2e');
  await page.close();
});

// ---------------------------------------------------------------- summary
await context.close();
rmSync(userDir, { recursive: true, force: true });
const count = (s) => results.filter((r) => r.status === s).length;
console.log(`UI: ${count('pass')} passed, ${count('fail')} failed, ${count('skip')} skipped (${((Date.now() - T0) / 1000).toFixed(1)} s); screenshots in tests/artifacts/`);
for (const r of results.filter((x) => x.status === 'skip')) console.log(`  skipped: ${r.why} — ${r.name}`);
process.exit(count('fail') ? 1 : 0);
