// The viewer in a real browser: Debian's chromium, headless, driven by puppeteer-core (pinned in
// server/viewer/package.json). Against a running capgrasp-serve:
//   node viewer_test.mjs --url http://127.0.0.1:PORT --modules server/viewer/node_modules
//                        [--token T] [--chromium PATH] [--model ID]
//                        [--depth-dir DIR --depth-expected MODEL,MODEL,...]
// loads the page, runs a demo-scan query from the query view, checks that the grasp list has
// as many rows as the same request posted directly answers, that the depth PNGs and sidecars
// of DIR picked in the file input list the grasps' source models they get posted directly, that the canvas
// is drawn (pixels
// other than the background), that clicking a row selects that grasp, that the release view
// shows a model's contact sheet and cross-test matrix, and that no console error, page error
// or failed request happened. Prints the page's timings; exit 0 when every check passed.
import { createRequire } from 'node:module';
import path from 'node:path';

const args = Object.fromEntries(
  process.argv.slice(2).reduce((pairs, a, i, all) => (a.startsWith('--') ? [...pairs, [a.slice(2), all[i + 1]]] : pairs), []),
);
// puppeteer-core from the viewer's own install (make deps: npm ci in server/viewer).
const puppeteer = createRequire(path.resolve(args.modules, 'resolve-from-here.js'))('puppeteer-core');
const url = args.url;
const token = args.token || '';
const failures = [];
const check = (ok, what) => {
  console.log(`${ok ? 'ok' : 'FAILED'}: ${what}`);
  if (!ok) failures.push(what);
};

async function api(path, body) {
  const headers = token ? { Authorization: `Bearer ${token}` } : {};
  if (body) headers['Content-Type'] = 'application/json';
  const res = await fetch(url + path, { method: body ? 'POST' : 'GET', headers, body: body ? JSON.stringify(body) : undefined });
  if (!res.ok) throw new Error(`${path}: ${res.status} ${await res.text()}`);
  return res.json();
}

// Share of canvas pixels that differ from the background colour (0xf4f5f7).
function drawnShare(selector) {
  const c = document.querySelector(selector);
  const copy = document.createElement('canvas');
  copy.width = c.width;
  copy.height = c.height;
  const g = copy.getContext('2d');
  g.drawImage(c, 0, 0);
  const px = g.getImageData(0, 0, c.width, c.height).data;
  let drawn = 0;
  for (let i = 0; i < px.length; i += 4) {
    if (Math.abs(px[i] - 0xf4) + Math.abs(px[i + 1] - 0xf5) + Math.abs(px[i + 2] - 0xf7) > 24) drawn++;
  }
  return drawn / (px.length / 4);
}

const browser = await puppeteer.launch({
  executablePath: args.chromium || '/usr/bin/chromium',
  headless: true,
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--disable-gpu-sandbox'],
});
try {
  const page = await browser.newPage();
  await page.setViewport({ width: 1400, height: 900 });
  const problems = [];
  page.on('console', (m) => {
    if (m.type() === 'error') problems.push(`console: ${m.text()}`);
  });
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('requestfailed', (r) => problems.push(`request failed: ${r.url()} ${r.failure()?.errorText}`));
  page.on('response', (r) => {
    if (r.status() >= 400) problems.push(`HTTP ${r.status()}: ${r.url()}`);
  });
  if (token) await page.evaluateOnNewDocument((t) => sessionStorage.setItem('capgrasp-token', t), token);

  const models = await api('/v1/models?limit=1000');
  const model = args.model || models.models[0].model_id;
  const t0 = Date.now();
  await page.goto(`${url}/?model=${model}`);
  await page.waitForFunction('window.capgrasp && (window.capgrasp.ready || window.capgrasp.errors.length)', { timeout: 30000 });
  const ready = await page.evaluate(() => window.capgrasp.ready);
  check(ready, `page ready (${Date.now() - t0} ms after navigation)`);
  const fcp = await page.evaluate(() => performance.getEntriesByName('first-contentful-paint')[0]?.startTime);
  console.log(`first contentful paint ${Math.round(fcp)} ms, viewer ready ${Math.round(await page.evaluate(() => window.capgrasp.timings.ready_ms))} ms`);

  // The expected answer: the same demo scan posted directly (the pipeline is deterministic).
  const scan = await api(`/v1/models/${model}/demo-scan?omega=pi&seed=1`);
  const expected = await api('/v1/grasp-plans', { ...scan.request, crosstest: 'stored' });
  check(expected.grasps.length > 0, `the direct post answers ${expected.grasps.length} grasps`);

  await page.click('#demo-run');
  await page.waitForFunction('window.capgrasp.answer && window.capgrasp.selected >= 0 || window.capgrasp.errors.length', { timeout: 60000 });
  const rows = await page.$$eval('#grasp-list tbody tr', (r) => r.length);
  check(rows === expected.grasps.length, `grasp list has ${rows} rows, the direct answer ${expected.grasps.length}`);
  const sources = await page.$$eval('#grasp-list tbody tr td:nth-child(5)', (c) => c.map((x) => x.textContent));
  check(
    JSON.stringify(sources) === JSON.stringify(expected.grasps.map((g) => g.source.model)),
    'each row names the source model the direct answer has at that rank',
  );
  const timings = await page.evaluate(() => window.capgrasp.timings);
  console.log(`query to picture ${Math.round(timings.query_to_picture_ms)} ms`);
  const share = await page.evaluate(drawnShare, '#query-canvas');
  check(share > 0.02, `query canvas drawn: ${(100 * share).toFixed(1)}% of pixels not background`);
  if (rows > 1) {
    await page.click('#grasp-list tbody tr:nth-child(2)');
    const selected = await page.evaluate(() => [window.capgrasp.selected, document.querySelector('#grasp-list tbody tr:nth-child(2)').classList.contains('selected')]);
    check(selected[0] === 1 && selected[1], 'clicking the second row shows that grasp');
  }

  if (args['depth-dir']) {
    // The file picker: depth PNGs and their capgrasp-depth sidecars, posted as multipart.
    const fs = await import('node:fs');
    const files = fs.readdirSync(args['depth-dir']).sort().map((f) => path.join(args['depth-dir'], f));
    const input = await page.$('#depth-files');
    await input.uploadFile(...files);
    await page.evaluate(() => {
      window.capgrasp.answer = null;
      window.capgrasp.selected = -1;
    });
    await page.click('#depth-run');
    await page.waitForFunction('window.capgrasp.answer && window.capgrasp.selected >= 0 || window.capgrasp.errors.length', { timeout: 60000 });
    const picked = await page.$$eval('#grasp-list tbody tr td:nth-child(5)', (c) => c.map((x) => x.textContent));
    const frames = await page.evaluate(() => window.capgrasp.answer?.scan.images_used);
    check(
      picked.join(',') === args['depth-expected'] && frames === files.length / 2,
      `picked depth files (${files.length / 2} frames, ${frames} used): ${picked.length} rows with the source models posted directly gets`,
    );
  }

  await page.click('#tab-release');
  await page.waitForFunction(
    () => document.querySelector('#contact-sheet').naturalWidth > 0 && document.querySelectorAll('#matrix tr').length > 1,
    { timeout: 30000 },
  );
  const listed = await page.$$eval('#model-list li', (l) => l.length);
  check(listed === models.total, `release view lists ${listed} models of ${models.total}`);
  const matrixRows = await page.$$eval('#matrix tr', (r) => r.length);
  const neighbours = await api(`/v1/models/${model}/neighbours`);
  check(matrixRows === neighbours.matrix.models.length + 1, `cross-test matrix has ${matrixRows - 1} model rows`);
  const modelShare = await page.evaluate(drawnShare, '#model-canvas');
  check(modelShare > 0.02, `model canvas drawn: ${(100 * modelShare).toFixed(1)}% of pixels not background`);

  check(problems.length === 0, `no console errors or failed requests${problems.length ? ': ' + problems.join('; ') : ''}`);
} catch (e) {
  check(false, `the run: ${e.message}`);
} finally {
  await browser.close();
}
console.log(failures.length ? `${failures.length} checks failed` : 'every check passed');
process.exit(failures.length ? 1 : 0);
