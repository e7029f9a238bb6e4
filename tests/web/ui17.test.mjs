// ui17.test.mjs — browser test of the footprint view (issue 17, "The UI"), run by
// tests/web/test_ui.sh after ui19.test.mjs:  node tests/web/ui17.test.mjs http://127.0.0.1:PORT
// Against the real frame-server and its seeded Bell 206B3 model: two procedures flown over a
// grid and four receivers through POST /footprint (a job: the request is large). What is
// asserted is what the user sees, checked against the server's own answer fetched by the test
// (the same request body the page sent, replayed): filled contours drawn in the maps, one per
// level the server's contour features name; the legend's metric, unit and areas (the server's
// area_m2 in km²); the track; the LA(t) chart of a clicked receiver whose curve peaks at the
// server's LAmax for that receiver (read back through the chart's scale); the difference panel
// and the receivers table showing B − A from the server's delta_receivers; switching to LAmax
// changes the legend. Screenshots go to tests/artifacts/ (ui17-*.png).
import { chromium } from '../../web/node_modules/playwright-core/index.mjs';
import assert from 'node:assert/strict';
import { mkdtempSync, rmSync, mkdirSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';

const BASE = (process.argv[2] || 'http://127.0.0.1:8080').replace(/\/$/, '');
const ROOT = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const ART = join(ROOT, 'tests', 'artifacts');
mkdirSync(ART, { recursive: true });
const results = [];
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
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
/** The footprint answer of a request body: directly, or the job's result once it ends. */
async function footprint(body) {
  const r = await api('POST', '/footprint', body);
  if (r.status === 200) return r.data;
  assert.equal(r.status, 202, `POST /footprint: ${JSON.stringify(r.data).slice(0, 300)}`);
  for (let k = 0; k < 600; k++) {
    const j = (await api('GET', `/jobs/${r.data.job_id}`)).data;
    if (j.state === 'succeeded') return j.result;
    if (['failed', 'cancelled'].includes(j.state)) throw new Error(`footprint job ${j.state}: ${JSON.stringify(j).slice(0, 300)}`);
    await sleep(200);
  }
  throw new Error('footprint job did not end');
}
const km2 = (a) => String(+(a / 1e6).toPrecision(3));

const userDir = mkdtempSync(join(tmpdir(), 'frame-ui17-'));
const context = await chromium.launchPersistentContext(userDir, {
  executablePath: process.env.FRAME_CHROMIUM || '/usr/bin/chromium', headless: true,
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-quic', '--no-first-run', '--disable-component-update', '--disable-sync'],
  viewport: { width: 1500, height: 1100 },
});
context.setDefaultTimeout(20000);
const page = await context.newPage();
const errors = [];
page.on('console', (m) => { if (m.type() === 'error' && !/^Failed to load resource/.test(m.text())) errors.push(`console: ${m.text()}`); });
page.on('pageerror', (e) => errors.push(`pageerror: ${e.message}`));
const sent = [];
page.on('request', (r) => { if (r.method() === 'POST' && /\/footprint$/.test(r.url())) sent.push(r.postDataJSON()); });

console.log(`FRAME UI browser test of the footprint view (issue 17) against ${BASE}`);
const models = (await api('GET', '/models')).data.models;
const B206 = models.find((m) => /206/.test(m.name));
assert.ok(B206, 'the server seeds a Bell 206B3 model');
let doc = null, body = null;

await step('the Footprint tab computes two procedures: filled contours per level, track, receivers, legend with the server\'s areas', async () => {
  await page.goto(`${BASE}/#/footprint`);
  await page.waitForSelector('#fp-compute');
  await page.waitForFunction(() => document.querySelector('#fp-model').options.length > 0);
  assert.equal(await page.locator('#tab-footprint').getAttribute('aria-selected'), 'true');
  await page.selectOption('#fp-model', String(B206.id));
  await page.click('#fp-compute');
  await page.waitForSelector('#fp-svg-a .fp-band', { timeout: 240000 });
  assert.equal(sent.length, 1, 'one POST /footprint');
  body = sent[0];
  assert.equal(body.model_id, B206.id);
  assert.equal(body.alternatives.length, 1, 'procedure B goes as the alternative');
  doc = await footprint(body); // the same request, replayed by the test
  const feats = doc.contours.features.filter((f) => f.properties.area_m2 > 0);
  assert.ok(feats.length >= 2, `the answer has at least two non-empty SEL levels (${feats.length})`);
  const bands = await page.locator('#fp-svg-a .fp-band').evaluateAll((ps) => ps.map((p) => ({ level: +p.dataset.level, d: p.getAttribute('d').length })));
  assert.deepEqual(bands.map((b) => b.level), feats.map((f) => f.properties.level_db), 'one filled band per non-empty server level');
  assert.ok(bands.every((b) => b.d > 20), 'every band has a drawn outline');
  assert.equal(await page.locator('#fp-svg-a .fp-band[data-source="server"]').count(), bands.length, 'the bands are the server\'s polygons');
  // the band's drawn area in user units against the server's area in m²: the map's metres per unit
  const g = doc.grid;
  const groundArea = (g.x_m.at(-1) - g.x_m[0]) * (g.y_m.at(-1) - g.y_m[0]);
  // a band that covers part of the grid only (a whole-grid band would check nothing)
  const part = feats.find((f) => f.properties.area_m2 < 0.8 * groundArea && f.properties.area_m2 > 0.1 * groundArea);
  assert.ok(part, 'a level covering 10..80 % of the grid');
  const svgArea = await page.evaluate((lev) => {
    const svg = document.querySelector('#fp-svg-a'), p = svg.querySelector(`.fp-band[data-level="${lev}"]`);
    const ground = svg.querySelector('.fp-ground');
    // rasterise: count points inside the first band's path on a fine lattice of the ground rect
    const W = +ground.getAttribute('width'), H = +ground.getAttribute('height'), x0 = +ground.getAttribute('x'), y0 = +ground.getAttribute('y');
    let inside = 0, n = 0;
    const pt = svg.createSVGPoint();
    for (let y = y0 + 0.5; y < y0 + H; y += 1) for (let x = x0 + 0.5; x < x0 + W; x += 1) { pt.x = x; pt.y = y; n++; if (p.isPointInFill(pt)) inside++; }
    return { frac: inside / n };
  }, String(part.properties.level_db));
  const drawnA = svgArea.frac * groundArea;
  // the map spans the grid points' rectangle, as the server's area does; 2 % for the one-unit raster
  assert.ok(Math.abs(drawnA - part.properties.area_m2) < 0.02 * groundArea,
    `drawn area of the ${part.properties.level_db} dB(A) band ${Math.round(drawnA)} m² vs the server's ${Math.round(part.properties.area_m2)} m²`);
  console.log(`        band ${part.properties.level_db} dB(A): drawn ${Math.round(drawnA)} m², server ${Math.round(part.properties.area_m2)} m²`);
  const legend = await page.locator('#fp-legend-a').innerText();
  assert.match(legend, /SEL, dB\(A\)/, 'legend names the metric and the unit');
  for (const f of feats) {
    assert.ok(legend.includes(`≥ ${+f.properties.level_db.toPrecision(4)} dB(A)`), `legend has the level ${f.properties.level_db}`);
    assert.ok(legend.includes(`${km2(f.properties.area_m2)} km²`), `legend has the area ${km2(f.properties.area_m2)} km² of ${f.properties.level_db} dB(A): ${legend}`);
  }
  const featsB = doc.alternatives[0].contours.features.filter((f) => f.properties.area_m2 > 0);
  const bandsB = await page.locator('#fp-svg-b .fp-band').evaluateAll((ps) => ps.map((p) => +p.dataset.level));
  assert.deepEqual(bandsB, featsB.map((f) => f.properties.level_db), 'B\'s map: one band per level B reaches');
  assert.equal(await page.locator('#fp-svg-a .fp-track').count(), 1, 'procedure A\'s ground track');
  assert.equal(await page.locator('#fp-svg-diff .fp-track').count(), 2, 'both tracks on the difference map');
  assert.equal(await page.locator('#fp-svg-a .fp-receiver').count(), body.receivers.length, 'every receiver on the map');
  assert.ok(await page.locator('#fp-profile canvas').count() > 0, 'altitude profile drawn');
  await page.screenshot({ path: join(ART, 'ui17-footprint.png'), fullPage: true });
});

await step('clicking a receiver draws its LA(t) for A and B; the curve of A peaks at the server\'s LAmax there', async () => {
  assert.ok(doc, 'the first step ran');
  const k = 1;
  const label = doc.receivers[k].label;
  await page.locator(`#fp-svg-a .fp-receiver[data-label="${label}"]`).click();
  await page.waitForFunction((l) => document.querySelector('#fp-lat')?.dataset.receiver === l, label);
  assert.match(await page.locator('#fp-lat-head').innerText(), new RegExp(`receiver ${label}\\b`));
  const peak = await page.evaluate(() => {
    const u = document.querySelector('#fp-lat').uplot;
    return { a: Math.max(...u.data[1].filter((v) => v !== null)), b: Math.max(...u.data[2].filter((v) => v !== null)), series: u.series.length - 1 };
  });
  assert.equal(peak.series, 2, 'A and B');
  console.log(`        ${label}: LA(t) peaks A ${peak.a.toFixed(2)} / B ${peak.b.toFixed(2)} dB(A); LAmax A ${doc.receivers[k].lamax_dba.toFixed(2)} / B ${doc.alternatives[0].receivers[k].lamax_dba.toFixed(2)}`);
  // LAmax is the maximum of the fast-weighted LA(t) history, so the drawn peak sits at or below it by the weighting's smoothing only
  assert.ok(Math.abs(peak.a - doc.receivers[k].lamax_dba) < 1.0, `A's LA(t) peak ${peak.a} vs LAmax ${doc.receivers[k].lamax_dba}`);
  const B = doc.alternatives[0].receivers[k];
  assert.ok(Math.abs(peak.b - B.lamax_dba) < 1.0, `B's LA(t) peak ${peak.b} vs LAmax ${B.lamax_dba}`);
  assert.equal(await page.locator(`#fp-svg-b .fp-receiver.chosen`).getAttribute('data-label'), label, 'the clicked receiver is marked on every map');
  await page.screenshot({ path: join(ART, 'ui17-receiver.png'), fullPage: true });
});

await step('the difference panel: B − A on the grid, in the receivers table and in contour areas, from the server\'s deltas', async () => {
  assert.ok(doc, 'the first step ran');
  const alt = doc.alternatives[0];
  const dmax = Math.max(...alt.grid.delta_sel_dba.flat().filter(Number.isFinite).map(Math.abs));
  assert.ok(dmax > 1, `the procedures differ somewhere by more than 1 dB (${dmax})`);
  assert.ok(await page.locator('#fp-svg-diff .fp-band').count() >= 2, 'difference bands drawn');
  assert.match(await page.locator('#fp-legend-diff').innerText(), /ΔSEL \(B − A\), dB/);
  assert.match(await page.locator('#fp-head-diff').innerText(), /Difference B − A/);
  const rows = await page.locator('#fp-diff-table tbody tr').evaluateAll((trs) => trs.map((tr) => [...tr.cells].map((c) => c.textContent)));
  assert.equal(rows.length, doc.receivers.length);
  rows.forEach((r, q) => {
    const d = alt.delta_receivers[q].sel_dba;
    const shown = +r[5].replace('−', '-').replace('+', '').replace('±', '');
    assert.ok(Math.abs(shown - d) <= 0.05 + 1e-9, `ΔSEL at ${r[0]}: shown ${r[5]}, server ${d}`);
    assert.ok(Math.abs(+r[4] - r[3] - d) <= 0.1 + 1e-9, `the row's B − A is its ΔSEL to the 0.1 dB shown (${r})`);
    assert.ok(Math.abs(+r[3] - doc.receivers[q].sel_dba) <= 0.05 + 1e-9, `SEL A at ${r[0]}: ${r[3]}`);
  });
  const areas = await page.locator('#fp-area-table tbody tr').evaluateAll((trs) => trs.map((tr) => [...tr.cells].map((c) => c.textContent)));
  const reached = doc.contours.features.map((f, q) => q).filter((q) => doc.contours.features[q].properties.area_m2 > 0 || alt.contour_areas[q].area_m2 > 0);
  assert.equal(areas.length, reached.length, 'one row per level reached under A or B');
  assert.ok(reached.length >= 3, `levels reached: ${reached.length}`);
  areas.forEach((r, q) => {
    const ca = alt.contour_areas[reached[q]];
    assert.equal(r[0], `${+doc.contours.features[reached[q]].properties.level_db.toPrecision(4)} dB(A)`);
    assert.ok(Math.abs(+r[2] - ca.area_m2 / 1e6) <= 5e-4 * Math.max(1, ca.area_m2 / 1e6), `B's area at ${r[0]}: ${r[2]} vs ${ca.area_m2}`);
  });
});

await step('switching the contours to LAmax redraws the legend in LAmax', async () => {
  assert.ok(doc, 'the first step ran');
  await page.selectOption('#fp-metric', 'lamax_dba');
  await page.waitForFunction(() => /LAmax, dB\(A\)/.test(document.querySelector('#fp-legend-a')?.textContent || ''));
  assert.match(await page.locator('#fp-head-a').innerText(), /LAmax/);
  assert.ok(await page.locator('#fp-svg-a .fp-band').count() >= 1);
  await page.screenshot({ path: join(ART, 'ui17-lamax.png'), fullPage: true });
  assert.deepEqual(errors, [], 'no console or page errors');
});

await context.close();
rmSync(userDir, { recursive: true, force: true });
const failed = results.filter((r) => r.status !== 'pass');
console.log(`${results.length - failed.length}/${results.length} footprint UI checks passed`);
process.exit(failed.length ? 1 : 0);
