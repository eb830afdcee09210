// What the frame shows besides the scene (docs/playground.md#what-the-view-shows): the
// overlay's lines — the lights' markers, the meshes' edges, their vertex normals — and which
// Phong terms are drawn. All drawn by the renderer (`Playground.set_view`: the overlay pass of
// src/gpu/overlay.rs and the terms of src/scene/terms.rs), on WebGPU and WebGL2 alike; all
// off (the terms all on) by default; kept in the address and in share links as `?view=`:
// the overlays on by name, the terms off as `-name`, e.g. `?view=lights,wireframe,-specular`.

export const OVERLAYS = ['lights', 'wireframe', 'normals'];
export const TERMS = ['ambient', 'diffuse', 'specular'];

export function defaultView() {
  return { lights: false, wireframe: false, normals: false, ambient: true, diffuse: true, specular: true };
}

/** The view a `?view=` value asks for, and the words in it that name nothing. */
export function parseView(text) {
  const view = defaultView();
  const unknown = [];
  for (const word of (text || '').split(',').map((w) => w.trim()).filter(Boolean)) {
    const off = word.startsWith('-');
    const name = off ? word.slice(1) : word;
    if (!off && OVERLAYS.includes(name)) view[name] = true;
    else if (off && TERMS.includes(name)) view[name] = false;
    else unknown.push(word);
  }
  return { view, unknown };
}

/** The `?view=` value of `view` ('' for the default view). */
export function viewText(view) {
  return [...OVERLAYS.filter((k) => view[k]), ...TERMS.filter((k) => !view[k]).map((k) => `-${k}`)].join(',');
}

/** Whether any overlay line is drawn. */
export function hasOverlay(view) {
  return OVERLAYS.some((k) => view[k]);
}

/** `url` (absolute) with its `view` parameter saying `view` (removed for the default). */
export function withView(url, view) {
  const u = new URL(url);
  const text = viewText(view);
  if (text) u.searchParams.set('view', text);
  else u.searchParams.delete('view');
  // URLSearchParams writes ',' as %2C; the link reads better with the commas.
  return u.href.replace(/view=[^&#]*/, (m) => m.replace(/%2C/gi, ','));
}

/** Hands `view` to the renderer; with `overlay` false, draws its terms without the lines (what
 * is read from the frame — Validate, Save PNG, the explanation — is the scene's pixels). */
export function applyView(pg, view, { overlay = true } = {}) {
  pg.set_view(overlay && view.wireframe, overlay && view.normals, overlay && view.lights, view.ambient, view.diffuse, view.specular);
}
