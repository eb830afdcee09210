// Models and textures in: uploaded assets fetched before a scene that names them is drawn, a
// file dropped on the frame (or picked) uploaded and placed — a model beside what is there with
// the camera framing it, an image as the diffuse map of the object under the pointer.
import { $, state } from '/state.js';
import { bytesToBase64 } from '/share.js';
import { sub, add, scale, cross, len, norm, tidy } from '/vec.js';

/** Set by `setupDrop`: the page's `load`. */
let loadScene = null;

// Uploaded assets (`asset:ID`) are fetched from the server before the scene is handed over.
const assetsFetching = new Set();
const assetsMissing = new Set();
export function fetchAssets(text, then) {
  if (!state.pg) return false;
  const ids = [...new Set([...text.matchAll(/"asset:([A-Za-z0-9_-]{8,64})"/g)].map((m) => m[1]))];
  const missing = ids.filter((id) => !state.pg.has_asset(id) && !assetsMissing.has(id));
  if (!missing.length) return false;
  const fresh = missing.filter((id) => !assetsFetching.has(id));
  fresh.forEach((id) => assetsFetching.add(id));
  Promise.all(fresh.map(async (id) => {
    try {
      const r = await fetch(`/api/assets/${id}`);
      if (r.ok) state.pg.add_asset(id, new Uint8Array(await r.arrayBuffer()));
    } finally {
      assetsFetching.delete(id);
    }
  })).then(() => {
    // An asset the server does not have is reported by the parser's path on the next load.
    for (const id of missing) if (!state.pg.has_asset(id)) assetsMissing.add(id);
    then();
  });
  return true;
}

/** What a file is, by its first bytes (as the decoders tell them apart), not its name. */
function sniff(bytes) {
  const at = (i, ...b) => b.every((v, k) => bytes[i + k] === v);
  if (at(0, 0x89, 0x50, 0x4e, 0x47)) return { mime: 'image/png', model: false };
  if (at(0, 0xff, 0xd8, 0xff)) return { mime: 'image/jpeg', model: false };
  if (at(0, 0x67, 0x6c, 0x54, 0x46)) return { mime: 'model/gltf-binary', model: true };
  let i = 0;
  while (i < bytes.length && [0x20, 0x09, 0x0a, 0x0d, 0xef, 0xbb, 0xbf].includes(bytes[i])) i++;
  if (bytes[i] === 0x7b) return { mime: 'model/gltf+json', model: true };
  return null;
}

/** Stores a PNG, JPEG, .glb or .gltf on the server (`asset:ID`), or, when the server refuses a
 * small one, inlines it as a data URI. Resolves to the source to put in the scene. */
export async function uploadAsset(file) {
  const bytes = new Uint8Array(await file.arrayBuffer());
  const kind = sniff(bytes);
  if (!kind) throw new Error(`${file.name || 'the file'} is not a PNG, a JPEG, a .glb or a .gltf`);
  try {
    const r = await fetch('/api/assets', { method: 'POST', headers: { 'content-type': kind.mime }, body: bytes });
    const body = await r.json();
    if (!r.ok) throw new Error(body.error ? `${body.error}${(body.details || []).map((d) => `; ${d.message}`).join('')}` : `HTTP ${r.status}`);
    state.pg.add_asset(body.id.replace(/^asset:/, ''), bytes);
    return body.id;
  } catch (e) {
    if (bytes.length > 1024 * 1024) throw e;
    return `data:${kind.mime};base64,${bytesToBase64(bytes)}`;
  }
}


/** The camera looking at `box` ([min, max]) from the current direction, the box's bounding
 * sphere filling the view. */
function framed(camera, [lo, hi], aspect) {
  const c = scale(add(lo, hi), 0.5);
  const r = Math.max(1e-3, len(sub(hi, lo)) / 2);
  const dir = norm(sub(camera.eye, camera.target));
  const half = (camera.fov_y_deg * Math.PI) / 360;
  const fit = Math.min(Math.tan(half), Math.tan(half) * aspect);
  const dist = (r / Math.sin(Math.atan(fit))) * 1.1;
  const eye = add(c, scale(dir, dist));
  return { ...camera, eye: tidy(eye), target: tidy(c), near: Math.max(1e-3, Math.min(camera.near, (dist - r) / 2)), far: Math.max(camera.far, (dist + r) * 2) };
}

/** The scene camera's view on the canvas as shown: its forward, right and up vectors, the
 * tangent of half its vertical field of view, and the canvas's CSS size. */
export function view() {
  const canvas = $('view');
  const cam = state.doc.camera;
  const f = norm(sub(cam.target, cam.eye));
  const r = norm(cross(f, cam.up));
  return { cam, f, r, u: cross(r, f), t: Math.tan((cam.fov_y_deg * Math.PI) / 360), w: canvas.clientWidth, h: canvas.clientHeight };
}

/** The object whose bounds a ray through the canvas point (CSS pixels) meets first. */
function objectAt(x, y) {
  const { cam, f, r, u, t, w, h } = view();
  const nx = ((x / w) * 2 - 1) * t * (w / h);
  const ny = (1 - (y / h) * 2) * t;
  const d = norm(add(f, add(scale(r, nx), scale(u, ny))));
  let best = null;
  JSON.parse(state.pg.bounds()).forEach((b, i) => {
    if (!b) return;
    let near = 0;
    let far = Infinity;
    for (let k = 0; k < 3; k++) {
      const lo = (b[0][k] - cam.eye[k]) / d[k];
      const hi = (b[1][k] - cam.eye[k]) / d[k];
      near = Math.max(near, Math.min(lo, hi));
      far = Math.min(far, Math.max(lo, hi));
    }
    if (near <= far && (!best || near < best.t)) best = { i, t: near };
  });
  return best?.i ?? null;
}

/**
 * A file dropped on the frame (or chosen with "add a model…"): a model becomes a new object,
 * the camera framing it; an image becomes the diffuse map of the object under the pointer (the
 * first object when none is). One undo step either way.
 */
async function dropFile(file, at = null) {
  const note = $('drop-note');
  note.hidden = false;
  note.className = 'drop-note';
  note.textContent = `uploading ${file.name}…`;
  delete note.dataset.path;
  document.body.dataset.drop = 'uploading';
  try {
    const bytes = new Uint8Array(await file.slice(0, 16).arrayBuffer());
    const kind = sniff(bytes);
    if (!kind) throw new Error(`${file.name} is not a PNG, a JPEG, a .glb or a .gltf`);
    const src = await uploadAsset(file);
    const doc = structuredClone(state.doc);
    let what;
    if (kind.model) {
      const { newObject } = await import('/panels.js');
      doc.objects.push(newObject({ gltf: src }));
      what = `objects[${doc.objects.length - 1}]`;
      if (!loadScene(doc, { from: 'drop' })) throw new Error((state.errors || []).map((e) => `${e.path}: ${e.message}`).join('; ') || 'the model did not load');
      const all = JSON.parse(state.pg.bounds());
      let box = all[all.length - 1];
      if (box) {
        // Beside what is there, not inside it: right of every object that is not flat (a
        // floor), with a gap of a tenth of the model's size.
        const solid = all.slice(0, -1).filter((b) => b && b[1][1] - b[0][1] > 1e-6);
        if (solid.length) {
          const right = Math.max(...solid.map((b) => b[1][0]));
          const dx = right - box[0][0] + 0.1 * len(sub(box[1], box[0]));
          const o = state.doc.objects[state.doc.objects.length - 1];
          o.transform.translate = tidy([dx, 0, 0]);
          box = [add(box[0], [dx, 0, 0]), add(box[1], [dx, 0, 0])];
        }
        const { width, height } = state.doc.image;
        state.doc.camera = framed(state.doc.camera, box, width / height);
        loadScene(state.doc, { from: 'drop-frame' });
      }
      note.textContent = `${file.name} added as ${what} (${src.startsWith('data:') ? 'inline' : src}); the camera frames it.`;
    } else {
      const i = (at && objectAt(at.x, at.y)) ?? 0;
      const o = doc.objects[i];
      if (!o) throw new Error('the scene has no object to put the texture on');
      const tex = { src, filter: 'linear', mipmaps: true };
      if (typeof o.material === 'string') {
        doc.materials[o.material].diffuse_map = tex;
        what = `materials["${o.material}"].diffuse_map (objects[${i}])`;
      } else {
        o.material.diffuse_map = tex;
        what = `objects[${i}].material.diffuse_map`;
      }
      if (!loadScene(doc, { from: 'drop' })) throw new Error((state.errors || []).map((e) => `${e.path}: ${e.message}`).join('; ') || 'the texture did not load');
      note.textContent = `${file.name} is now ${what}.`;
    }
    note.dataset.path = what;
    document.body.dataset.drop = 'done';
  } catch (e) {
    note.className = 'drop-note bad';
    note.textContent = `Could not use ${file.name}: ${e.message ?? e}`;
    document.body.dataset.drop = 'error';
  }
}

/** Drops on the frame and "add a model…"; `load` hands a scene document to the renderer. */
export function setupDrop(load) {
  loadScene = load;
  const slot = $('canvas-slot');
  const hasFiles = (e) => [...(e.dataTransfer?.types || [])].includes('Files');
  slot.addEventListener('dragover', (e) => {
    if (!hasFiles(e)) return;
    e.preventDefault();
    e.dataTransfer.dropEffect = 'copy';
    slot.classList.add('dropping');
  });
  slot.addEventListener('dragleave', () => slot.classList.remove('dropping'));
  slot.addEventListener('drop', (e) => {
    if (!hasFiles(e)) return;
    e.preventDefault();
    slot.classList.remove('dropping');
    const file = e.dataTransfer.files[0];
    const r = $('view').getBoundingClientRect();
    if (file) dropFile(file, { x: e.clientX - r.left, y: e.clientY - r.top });
  });
  const pick = $('add-model');
  pick.addEventListener('change', () => {
    const file = pick.files?.[0];
    if (file) dropFile(file);
    pick.value = '';
  });
}
