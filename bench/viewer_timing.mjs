// The web viewer's speed in Debian's chromium (headless, software WebGL), driven by the pinned
// puppeteer-core, against a running capgrasp-serve (bench/viewer_timing.sh starts one):
//   node bench/viewer_timing.mjs --url URL --modules server/viewer/node_modules
//        [--loads N] [--models ID,ID,...] [--token T] [--screenshots DIR]
// First paint: N fresh page loads, each with its first contentful paint (Chrome's paint
// timing) and "viewer ready" (release, model list and hand read, the canvas drawn: the first
// meaningful paint). Query to picture: one demo query per model from the query view, from the
// click to the best grasp drawn, split into the server's scan rendering, the plan (the
// server's times_ms.total) and the rest (transfer, meshes, drawing). Prints JSON. With
// --screenshots, writes viewer-query.png (the first model's query) and viewer-release.png.
import { createRequire } from 'node:module';
import path from 'node:path';

const args = Object.fromEntries(
  process.argv.slice(2).reduce((pairs, a, i, all) => (a.startsWith('--') ? [...pairs, [a.slice(2), all[i + 1]]] : pairs), []),
);
const puppeteer = createRequire(path.resolve(args.modules, 'resolve-from-here.js'))('puppeteer-core');
const loads = Number(args.loads || 5);
const median = (v) => {
  const s = [...v].sort((a, b) => a - b);
  return s.length ? s[Math.floor((s.length - 1) / 2)] : null;
};

const browser = await puppeteer.launch({
  executablePath: args.chromium || '/usr/bin/chromium',
  headless: true,
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--window-size=1600,1000'],
});
const newPage = async () => {
  const page = await browser.newPage();
  await page.setViewport({ width: 1600, height: 1000 });
  if (args.token) await page.evaluateOnNewDocument((t) => sessionStorage.setItem('capgrasp-token', t), args.token);
  return page;
};
const result = { url: args.url, loads: [], queries: [] };
for (let i = 0; i < loads; ++i) {
  const page = await newPage();
  await page.goto(args.url);
  await page.waitForFunction('window.capgrasp && window.capgrasp.ready', { timeout: 60000 });
  result.loads.push(await page.evaluate(() => ({
    first_contentful_paint_ms: performance.getEntriesByName('first-contentful-paint')[0]?.startTime,
    viewer_ready_ms: window.capgrasp.timings.ready_ms,
  })));
  await page.close();
}
const models = (args.models || '1').split(',');
for (const [i, model] of models.entries()) {
  const page = await newPage();
  await page.goto(`${args.url}/?model=${model}`);
  await page.waitForFunction('window.capgrasp && window.capgrasp.ready', { timeout: 60000 });
  await page.click('#demo-run');
  await page.waitForFunction('window.capgrasp.answer && window.capgrasp.selected >= 0 || window.capgrasp.errors.length', { timeout: 120000 });
  const q = await page.evaluate(() => ({
    errors: window.capgrasp.errors,
    grasps: window.capgrasp.answer.grasps.length,
    neighbours: window.capgrasp.answer.neighbours.map((n) => n.class),
    query_to_picture_ms: window.capgrasp.timings.query_to_picture_ms,
    demo_scan_ms: window.capgrasp.timings.scan_ms,
    plan_server_ms: window.capgrasp.answer.times_ms.total,
    picture_ms: window.capgrasp.timings.picture_ms,
  }));
  result.queries.push({ model: Number(model), ...q });
  if (args.screenshots && i === 0) {
    await new Promise((r) => setTimeout(r, 500));
    await page.screenshot({ path: path.join(args.screenshots, 'viewer-query.png') });
  }
  await page.close();
}
if (args.screenshots) {
  const page = await newPage();
  await page.setViewport({ width: 1600, height: 1400 });
  await page.goto(`${args.url}/?model=${models[0]}#release`);
  await page.waitForFunction(
    () => document.querySelector('#contact-sheet').naturalWidth > 0 && document.querySelectorAll('#matrix tr').length > 1,
    { timeout: 60000 },
  );
  await new Promise((r) => setTimeout(r, 500));
  await page.screenshot({ path: path.join(args.screenshots, 'viewer-release.png') });
  await page.close();
}
await browser.close();
result.median = {
  first_contentful_paint_ms: median(result.loads.map((l) => l.first_contentful_paint_ms)),
  viewer_ready_ms: median(result.loads.map((l) => l.viewer_ready_ms)),
  query_to_picture_ms: median(result.queries.map((q) => q.query_to_picture_ms)),
  demo_scan_ms: median(result.queries.map((q) => q.demo_scan_ms)),
  plan_server_ms: median(result.queries.map((q) => q.plan_server_ms)),
  picture_ms: median(result.queries.map((q) => q.picture_ms)),
};
console.log(JSON.stringify(result, null, 1));
