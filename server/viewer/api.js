// The viewer's client of the documented API (GET /v1/openapi.json): every request goes through
// here, with the bearer token when the server asks for one (kept for this tab only).

const TOKEN_KEY = 'capgrasp-token';

export class ApiError extends Error {
  constructor(status, problem) {
    super(problem && problem.detail ? `${status}: ${problem.detail}` : `HTTP ${status}`);
    this.status = status;
    this.problem = problem;
  }
}

export function setToken(token) {
  if (token) sessionStorage.setItem(TOKEN_KEY, token);
  else sessionStorage.removeItem(TOKEN_KEY);
}

function headers(extra = {}) {
  const h = { ...extra };
  const token = sessionStorage.getItem(TOKEN_KEY);
  if (token) h.Authorization = `Bearer ${token}`;
  return h;
}

async function request(path, options = {}) {
  const res = await fetch(path, { ...options, headers: headers(options.headers) });
  if (!res.ok) {
    let problem = null;
    try {
      problem = await res.json();
    } catch (e) {
      problem = null;
    }
    if (res.status === 401) document.dispatchEvent(new CustomEvent('capgrasp-unauthorised'));
    throw new ApiError(res.status, problem);
  }
  return res;
}

export async function getJson(path) {
  return (await request(path)).json();
}

export async function getBytes(path) {
  return (await request(path)).arrayBuffer();
}

export async function getBlobUrl(path) {
  return URL.createObjectURL(await (await request(path)).blob());
}

export async function postJson(path, body) {
  const res = await request(path, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify(body),
  });
  return res.json();
}

// multipart/form-data: a `request` part and one part per file, named by the request's images.
export async function postMultipart(path, requestJson, files) {
  const form = new FormData();
  form.append('request', new Blob([JSON.stringify(requestJson)], { type: 'application/json' }));
  for (const [name, file] of files) form.append(name, file, file.name || name);
  const res = await request(path, { method: 'POST', body: form });
  return res.json();
}

// A GLB of the server's (serve/gltf.h): node i -> {name, positions, indices} or positions null.
export function parseGlb(buffer) {
  const dv = new DataView(buffer);
  if (dv.getUint32(0, true) !== 0x46546c67) throw new Error('not a GLB');
  const jsonLength = dv.getUint32(12, true);
  const json = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 20, jsonLength)));
  const binStart = 20 + jsonLength + 8;
  return json.nodes.map((node) => {
    if (node.mesh === undefined) return { name: node.name, positions: null, indices: null };
    const prim = json.meshes[node.mesh].primitives[0];
    const view = (accessor) => {
      const a = json.accessors[accessor];
      const v = json.bufferViews[a.bufferView];
      const count = a.type === 'VEC3' ? a.count * 3 : a.count;
      const Type = a.componentType === 5126 ? Float32Array : Uint32Array;
      return new Type(buffer, binStart + v.byteOffset, count);
    };
    return { name: node.name, positions: view(prim.attributes.POSITION), indices: view(prim.indices) };
  });
}
