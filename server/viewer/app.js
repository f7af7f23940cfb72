// The capgrasp viewer: the query view (a scan posted to POST /v1/grasp-plans: the scan points,
// each neighbour's mesh under its alignment, the hand at the pre-grasp and the grasp, contacts,
// the ranked list) and the release view (models, their 60 views, grasps per scale, neighbours
// and the cross-test matrix). Everything comes from the documented API (api.js).
import * as THREE from 'three';
import { ApiError, getBlobUrl, getBytes, getJson, parseGlb, postJson, postMultipart, setToken } from './api.js';
import { HandDrawer, View3D, geometryFrom, matrixFrom16, matrixFromPose } from './scene.js';

const $ = (id) => document.getElementById(id);
const INCLUDE = ['scan_points', 'hand', 'contacts'];

// What a test or a person measuring the page reads (window.capgrasp).
const state = {
  ready: false,
  answer: null,
  selected: -1,
  timings: {},
  errors: [],
};
window.capgrasp = state;

let hand = null; // HandDrawer
const meshes = new Map(); // model id -> Promise<BufferGeometry>

function showError(e) {
  const text = e instanceof ApiError || e instanceof Error ? e.message : String(e);
  state.errors.push(text);
  $('error').textContent = text;
  $('error').hidden = false;
}

function clearError() {
  $('error').hidden = true;
}

function fmt(x, digits = 3) {
  return x === null || x === undefined ? '' : Number(x).toFixed(digits);
}

function cell(row, text) {
  const td = document.createElement('td');
  td.textContent = text;
  row.appendChild(td);
  return td;
}

function modelMesh(id) {
  if (!meshes.has(id)) {
    meshes.set(id, getBytes(`/v1/models/${id}/mesh`).then((b) => geometryFrom(parseGlb(b)[0])));
  }
  return meshes.get(id);
}

async function loadHand() {
  const [json, links] = await Promise.all([getJson('/v1/hand'), getBytes('/v1/hand/links')]);
  hand = new HandDrawer(json, parseGlb(links));
}

// ---- query view ----

const queryView = { view: null, neighbourGroup: null, graspGroup: null };

function neighbourKey(n) {
  return `${n.model_id}@${n.scale}`;
}

async function drawAnswer(answer) {
  const v = queryView.view;
  v.clear();
  queryView.neighbourGroup = v.group();
  queryView.graspGroup = v.group();
  queryView.scanPoints = answer.scan && answer.scan.points_m ? v.addPoints(answer.scan.points_m) : null;
  // Every neighbour instance once, fetched in parallel.
  const seen = new Map();
  // The scan hull (model_id -1: grasps planned on the scan itself) has no stored mesh.
  for (const n of answer.neighbours) {
    if (n.model_id >= 0 && !seen.has(neighbourKey(n))) seen.set(neighbourKey(n), n);
  }
  const placed = await Promise.all(
    [...seen.values()].map(async (n) => ({ n, geometry: await modelMesh(n.model_id) })),
  );
  queryView.placed = placed;
  drawNeighbours();
  const box = v.contentBox([v.content]);
  const dir = answer.scan && answer.scan.center_direction
    ? new THREE.Vector3(...answer.scan.center_direction) : undefined;
  v.frame(box, dir);
}

function drawNeighbours() {
  const v = queryView.view;
  const group = queryView.neighbourGroup;
  group.clear();
  const g = state.answer && state.selected >= 0 ? state.answer.grasps[state.selected] : null;
  const all = $('show-all-neighbours').checked;
  for (const { n, geometry } of queryView.placed || []) {
    const source = g && g.source.model_id === n.model_id && g.source.scale === n.scale;
    if (!source && !all) continue;
    v.addMesh(geometry, matrixFromPose(n.alignment), {
      scale: n.scale,
      opacity: source ? 0.85 : 0.18,
      colour: source ? 0xb8b8b8 : 0x8899aa,
      parent: group,
    });
  }
  v.render();
}

function selectGrasp(i) {
  state.selected = i;
  const rows = $('grasp-list').tBodies[0].rows;
  for (let r = 0; r < rows.length; ++r) rows[r].classList.toggle('selected', r === i);
  const group = queryView.graspGroup;
  group.clear();
  const g = state.answer.grasps[i];
  if (g && g.hand && hand) {
    queryView.finalHand = hand.draw(queryView.view, g.hand.final, { parent: group });
    if ($('show-pre').checked) hand.draw(queryView.view, g.hand.pre, { opacity: 0.22, parent: group });
  }
  if (g && g.contacts) queryView.view.addContacts(g.contacts, new THREE.Matrix4(), group);
  drawNeighbours();
}

function fillLists(answer) {
  const body = $('grasp-list').tBodies[0];
  body.replaceChildren();
  answer.grasps.forEach((g, i) => {
    const tr = document.createElement('tr');
    cell(tr, g.rank);
    cell(tr, `${g.crosstest.closed} / ${g.crosstest.tested}`);
    cell(tr, fmt(g.crosstest.mean_epsilon));
    cell(tr, fmt(g.crosstest.own_epsilon));
    cell(tr, g.source.model);
    cell(tr, g.source.scale);
    if (g.scan_check && g.scan_check.collides) tr.classList.add('collides');
    tr.addEventListener('click', () => selectGrasp(i));
    body.appendChild(tr);
  });
  const nb = $('neighbour-list').tBodies[0];
  nb.replaceChildren();
  for (const n of answer.neighbours) {
    const tr = document.createElement('tr');
    cell(tr, n.model);
    cell(tr, n.class || '');
    cell(tr, n.scale);
    cell(tr, fmt(n.distance));
    cell(tr, fmt(n.residual_m * 1000, 2));
    cell(tr, fmt(n.inlier_share, 2));
    nb.appendChild(tr);
  }
}

async function showAnswer(answer, started) {
  state.answer = answer;
  state.selected = -1;
  fillLists(answer);
  const t = answer.times_ms || {};
  const outcome = answer.outcome === 'ok' ? '' : ` (${answer.outcome})`;
  $('query-status').textContent =
    `${answer.grasps.length} grasps${outcome}; server ${fmt(t.total, 0)} ms ` +
    `(align ${fmt(t.align, 0)}, query cap ${fmt(t.query_cap, 0)}); cross-tests ${answer.crosstest}`;
  await drawAnswer(answer);
  if (answer.grasps.length) {
    selectGrasp(0);
    // Framed on the scan and the best grasp's closed hand.
    const v = queryView.view;
    const box = v.contentBox([queryView.scanPoints || v.content, queryView.finalHand || v.content]);
    const dir = answer.scan && answer.scan.center_direction
      ? new THREE.Vector3(...answer.scan.center_direction) : undefined;
    v.frame(box, dir);
  }
  if (started !== undefined) {
    state.timings.query_to_picture_ms = performance.now() - started;
    $('query-status').textContent += `; query to picture ${fmt(state.timings.query_to_picture_ms, 0)} ms`;
  }
}

async function runDemo() {
  clearError();
  const id = $('demo-model').value;
  const started = performance.now();
  state.busy = true;
  $('query-status').textContent = 'scanning and planning...';
  try {
    const omega = $('demo-omega').value;
    const seed = $('demo-seed').value || '1';
    const scan = await getJson(`/v1/models/${id}/demo-scan?omega=${omega}&seed=${seed}`);
    const request = scan.request;
    request.crosstest = $('demo-crosstest').value;
    state.timings.scan_ms = performance.now() - started;
    const answer = await postJson('/v1/grasp-plans', request);
    state.timings.answer_ms = performance.now() - started;
    await showAnswer(answer, started);
    state.timings.picture_ms = performance.now() - started - state.timings.answer_ms;
  } catch (e) {
    showError(e);
  } finally {
    state.busy = false;
  }
}

async function runFiles() {
  clearError();
  const files = [...$('depth-files').files];
  const started = performance.now();
  try {
    const pngs = files.filter((f) => f.name.endsWith('.png'));
    if (!pngs.length) throw new Error('pick at least one 16-bit depth PNG and its .json sidecar');
    const sidecars = new Map();
    for (const f of files.filter((x) => x.name.endsWith('.json'))) sidecars.set(f.name, JSON.parse(await f.text()));
    const request = { k: 3, top_n: 10, include: INCLUDE, images: [] };
    const parts = [];
    pngs.forEach((png, i) => {
      const side = sidecars.get(png.name.replace(/\.png$/, '.json'));
      if (!side || side.format !== 'capgrasp-depth') {
        throw new Error(`${png.name}: no capgrasp-depth sidecar ${png.name.replace(/\.png$/, '.json')} picked`);
      }
      const k = side.intrinsics;
      request.images.push({
        part: `depth${i}`,
        camera_info: { width: k.width, height: k.height, K: [k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1] },
        camera_to_world: { matrix: side.camera_to_world.flat() },
      });
      parts.push([`depth${i}`, png]);
    });
    $('query-status').textContent = 'planning...';
    await showAnswer(await postMultipart('/v1/grasp-plans', request, parts), started);
  } catch (e) {
    showError(e);
  }
}

async function openAnswer() {
  clearError();
  try {
    const f = $('answer-file').files[0];
    if (f) await showAnswer(JSON.parse(await f.text()));
  } catch (e) {
    showError(e);
  }
}

// ---- release view ----

const releaseView = { view: null, model: null, grasps: [], scale: null, loadedList: false };

async function loadModelList() {
  const search = $('model-search').value.trim();
  const cls = $('model-class').value;
  const q = new URLSearchParams({ limit: '1000' });
  if (search) q.set('search', search);
  if (cls) q.set('class', cls);
  const list = await getJson(`/v1/models?${q}`);
  $('model-count').textContent = `${list.total} models`;
  const ul = $('model-list');
  ul.replaceChildren();
  for (const m of list.models) {
    const li = document.createElement('li');
    li.dataset.id = m.model_id;
    li.textContent = m.name;
    const c = document.createElement('span');
    c.className = 'cls';
    c.textContent = m.class || '';
    li.appendChild(c);
    li.addEventListener('click', () => showModel(m.model_id).catch(showError));
    ul.appendChild(li);
  }
  if (!releaseView.model && list.models.length) {
    const asked = Number(new URLSearchParams(location.search).get('model'));
    await showModel(list.models.some((m) => m.model_id === asked) ? asked : list.models[0].model_id);
  }
}

function drawStoredGrasp(i) {
  const v = releaseView.view;
  const rows = $('stored-grasps').tBodies[0].rows;
  for (let r = 0; r < rows.length; ++r) rows[r].classList.toggle('selected', r === i);
  v.clear();
  const inst = releaseView.model.instances.find((x) => x.scale === releaseView.scale);
  v.addMesh(releaseView.geometry, new THREE.Matrix4(), { scale: inst.scale, opacity: 0.9 });
  const g = releaseView.grasps.filter((x) => x.scale === releaseView.scale)[i];
  const box = v.contentBox();
  if (g && hand) {
    hand.draw(v, g.hand.final);
    v.addContacts(g.contact_points);
  }
  v.frame(box.isEmpty() ? v.contentBox() : box);
}

function showScale(scale) {
  releaseView.scale = scale;
  for (const b of $('scale-tabs').children) b.classList.toggle('active', Number(b.dataset.scale) === scale);
  const body = $('stored-grasps').tBodies[0];
  body.replaceChildren();
  releaseView.grasps.filter((g) => g.scale === scale).forEach((g, i) => {
    const tr = document.createElement('tr');
    cell(tr, g.grasp_id);
    cell(tr, fmt(g.epsilon));
    cell(tr, fmt(g.volume, 4));
    cell(tr, g.contacts);
    tr.addEventListener('click', () => drawStoredGrasp(i));
    body.appendChild(tr);
  });
  drawStoredGrasp(0);
}

async function showModel(id) {
  for (const li of $('model-list').children) li.classList.toggle('selected', Number(li.dataset.id) === id);
  const [model, grasps, neighbours, geometry] = await Promise.all([
    getJson(`/v1/models/${id}`),
    getJson(`/v1/models/${id}/grasps?include=hand,contacts`),
    getJson(`/v1/models/${id}/neighbours`),
    modelMesh(id),
  ]);
  releaseView.model = model;
  releaseView.grasps = grasps.grasps;
  releaseView.geometry = geometry;
  $('model-title').textContent =
    `${model.name}${model.class ? ` (${model.class})` : ''}: ${model.num_triangles} triangles, ` +
    `radius ${fmt(model.sphere_radius_m * 100, 1)} cm, ${grasps.grasps.length} grasps`;
  const tabs = $('scale-tabs');
  tabs.replaceChildren();
  for (const inst of model.instances) {
    const b = document.createElement('button');
    b.dataset.scale = inst.scale;
    const count = grasps.grasps.filter((g) => g.scale === inst.scale).length;
    b.textContent = `scale ${inst.scale} (${count})`;
    b.addEventListener('click', () => showScale(inst.scale));
    tabs.appendChild(b);
  }
  showScale(model.instances[0].scale);
  fillMatrix(neighbours);
  const sheet = $('contact-sheet');
  if (sheet.src.startsWith('blob:')) URL.revokeObjectURL(sheet.src);
  try {
    sheet.src = await getBlobUrl(`/v1/models/${id}/contact-sheet`);
  } catch (e) {
    sheet.removeAttribute('src');
    sheet.alt = e.message;
  }
}

function fillMatrix(data) {
  const table = $('matrix');
  table.replaceChildren();
  const names = new Map([[data.model_id, releaseView.model.name]]);
  for (const n of data.neighbours) names.set(n.model_id, n.model);
  const head = document.createElement('tr');
  head.appendChild(document.createElement('th'));
  for (const id of data.matrix.models) {
    const th = document.createElement('th');
    th.textContent = names.get(id);
    head.appendChild(th);
  }
  for (const label of ['distance', 'class']) {
    const th = document.createElement('th');
    th.textContent = label;
    head.appendChild(th);
  }
  table.appendChild(head);
  data.matrix.models.forEach((id, r) => {
    const tr = document.createElement('tr');
    const th = document.createElement('th');
    th.className = 'row';
    th.textContent = names.get(id);
    tr.appendChild(th);
    data.matrix.models.forEach((_, c) => {
      const tested = data.matrix.tested[r][c];
      const closed = data.matrix.closed[r][c];
      const td = cell(tr, tested ? `${closed} / ${tested}` : '-');
      if (tested) td.style.background = `hsl(${Math.round(120 * (closed / tested))}, 60%, 82%)`;
      else td.className = 'none';
    });
    const n = data.neighbours[r - 1];
    cell(tr, n ? fmt(n.distance) : '');
    cell(tr, n ? n.class || '' : releaseView.model.class || '');
    table.appendChild(tr);
  });
  if (!data.neighbours.length) {
    const tr = document.createElement('tr');
    cell(tr, 'no stored neighbours (the release has no neighbours stage)');
    table.appendChild(tr);
  }
}

// ---- start ----

function showTab(name) {
  $('tab-query').classList.toggle('active', name === 'query');
  $('tab-release').classList.toggle('active', name === 'release');
  $('query-view').hidden = name !== 'query';
  $('release-view').hidden = name !== 'release';
  if (name === 'release') {
    if (!releaseView.view) releaseView.view = new View3D($('model-canvas'));
    if (!releaseView.loadedList) {
      releaseView.loadedList = true;
      loadModelList().catch(showError);
    }
  }
  history.replaceState(null, '', `#${name}`);
}

async function start() {
  queryView.view = new View3D($('query-canvas'));
  const release = await getJson('/v1/release');
  $('release-info').textContent =
    `release ${release.release_id.slice(0, 12)}: ${release.models} models, ${release.grasps} grasps, ` +
    `hand ${release.hand}, ${release.stored_crosstests} stored cross-tests`;
  const [models] = await Promise.all([getJson('/v1/models?limit=1000'), loadHand()]);
  const select = $('demo-model');
  const classes = new Set();
  for (const m of models.models) {
    const o = document.createElement('option');
    o.value = m.model_id;
    o.textContent = `${m.name}${m.class ? ` (${m.class})` : ''}`;
    select.appendChild(o);
    if (m.class) classes.add(m.class);
  }
  for (const c of [...classes].sort()) {
    const o = document.createElement('option');
    o.value = c;
    o.textContent = c;
    $('model-class').appendChild(o);
  }
  const params = new URLSearchParams(location.search);
  if (params.get('model')) select.value = params.get('model');
  queryView.view.render();
  state.ready = true;
  state.timings.ready_ms = performance.now();
  if (location.hash === '#release') showTab('release');
  if (params.get('run') === '1') await runDemo();
}

$('tab-query').addEventListener('click', () => showTab('query'));
$('tab-release').addEventListener('click', () => showTab('release'));
$('demo-run').addEventListener('click', runDemo);
$('depth-run').addEventListener('click', runFiles);
$('answer-file').addEventListener('change', openAnswer);
$('show-pre').addEventListener('change', () => state.selected >= 0 && selectGrasp(state.selected));
$('show-all-neighbours').addEventListener('change', drawNeighbours);
let searchTimer = 0;
$('model-search').addEventListener('input', () => {
  clearTimeout(searchTimer);
  searchTimer = setTimeout(() => loadModelList().catch(showError), 200);
});
$('model-class').addEventListener('change', () => loadModelList().catch(showError));
document.addEventListener('capgrasp-unauthorised', () => {
  $('token-form').hidden = false;
});
$('token-form').addEventListener('submit', (e) => {
  e.preventDefault();
  setToken($('token').value.trim());
  location.reload();
});
start().catch(showError);
