// The first picture (docs/playground.md#the-first-picture): the live frame waits for the wasm
// renderer to download and compile, and the server already has the picture. This module — the
// page's first module, importing nothing of the renderer — asks the server for its render of
// the opening scene at once (`GET /api/scenes/{id}/render.png` for `/s/{id}`; for a `#scene=`
// link, `GET /api/render.png?scene=…`, which the page's inline script, static/early-picture.js,
// has already started; else `POST /api/render` with the scene the page will open: a long
// link's, `?example=`'s, the autosaved one or the default example), shows it where the frame
// will be, labelled as the server's render, and removes it when the live frame has been
// presented (`body[data-state]` leaves `loading`). `body[data-placeholder]` says where it is:
// `shown`, then `replaced` (or `withdrawn` when the renderer failed); absent when none was
// shown (no answer, or the live frame came first). `body[data-state]` is the live frame's
// alone, as before: `ready` still means the renderer's frame is on screen.
//
// It also holds the frame's geometry (`fitFrame`), which app.js uses for the live canvas, so
// that the picture and the frame that replaces it have the same place and size.
// On `/s/{id}` the server writes the picture into the page (`img#first-picture`, at the scene's
// size, in the frame's place: src/server/page.rs), so it is painted as soon as it has arrived,
// and this module only sizes it. It imports the link codec and the gallery (14 KB, so that a
// `#scene=` link's scene is posted without waiting for another module) and nothing of the
// renderer, and starts the rest of the page (app.js) once the picture is painted.

import { EXAMPLES, DEFAULT_EXAMPLE } from '/examples.js';
import { payloadOf, decodeScene } from '/share.js';

const params = new URLSearchParams(location.search);
const frameMode = params.get('frame') === '1';
const storedId = (/^\/s\/([^/]+)\/?$/.exec(location.pathname) || [])[1] || null;

/** The largest canvas side the renderer draws (the wasm's MAX_CANVAS_SIDE: WebGL2's
 * guaranteed texture size). */
export const MAX_CANVAS_SIDE = 2048;

/**
 * Where the frame of a `width` × `height` scene goes on the full page: it fits its column and
 * the window's height (whichever is smaller, the aspect kept), with a canvas pixel per device
 * pixel (`scale` canvas pixels per scene pixel, at most MAX_CANVAS_SIDE a side). Where the
 * window's height is what limits it, the frame's column is narrowed to the frame, so that the
 * panel beside it starts where the frame ends (no gap between them: the panel takes the
 * width). Sets the column; returns the CSS size and the scale, or null when the slot has no
 * width yet.
 */
export function fitFrame(width, height) {
  const slot = document.getElementById('canvas-slot');
  const main = slot.closest('main');
  const full = document.fullscreenElement === slot;
  // Measured with the column as the style sheet has it.
  if (main) main.style.gridTemplateColumns = '';
  const top = full ? 0 : Math.max(0, slot.getBoundingClientRect().top + window.scrollY);
  const availW = full ? window.innerWidth : slot.clientWidth;
  // The whole frame stays in view below the header (never smaller than 160 px high).
  const availH = full ? window.innerHeight : Math.max(160, window.innerHeight - Math.min(top, 120) - 40);
  if (!(availW > 0)) return null;
  const dpr = window.devicePixelRatio || 1;
  const css = Math.min(availW / width, availH / height);
  const scale = Math.min(css * dpr, MAX_CANVAS_SIDE / Math.max(width, height));
  const w = Math.max(1, Math.round(width * scale));
  const h = Math.max(1, Math.round(height * scale));
  // Two columns (a wide window) and the frame narrower than its column: the column shrinks.
  const twoColumns = main && getComputedStyle(main).gridTemplateColumns.split(' ').length > 1;
  if (!full && twoColumns && w / dpr < availW - 1) main.style.gridTemplateColumns = `${w / dpr}px minmax(380px, 1fr)`;
  return { cssWidth: w / dpr, cssHeight: h / dpr, scale, dpr };
}

/** The opening scene's server render: a URL to fetch, or the scene text to post; null when
 * the page will open something else (an unknown example, a damaged link: the page says why). */
async function openingScene() {
  if (storedId) return { url: `/api/scenes/${encodeURIComponent(storedId)}/render.png` };
  const payload = payloadOf(location.hash);
  if (payload) return { text: await decodeScene(payload) };
  const asked = params.get('example');
  if (asked) {
    const ex = EXAMPLES.find((e) => e.id === asked);
    return ex ? { text: JSON.stringify(ex.scene) } : null;
  }
  let saved = null;
  try {
    saved = frameMode ? null : localStorage.getItem('shadelab.autosave');
  } catch {
    saved = null;
  }
  return { text: saved ?? JSON.stringify(EXAMPLES.find((e) => e.id === DEFAULT_EXAMPLE).scene) };
}

const live = () => document.body.dataset.state !== 'loading';

const LABEL = "the server's render · starting the live frame…";
const LABEL_TITLE = 'Drawn by the server (the same WGSL on its software adapter); the live frame, drawn by this browser, replaces it when it is ready.';

/** The picture the server wrote into the page (`/s/{id}`: src/server/page.rs), else a new one
 * of the opening scene's render, and its label; null when there is none. */
async function pictureOf() {
  // The server's (`/s/{id}`, with the scene's size) or the inline script's (a `#scene=` link's,
  // its size known once it has decoded), already in the frame's place.
  const written = document.getElementById('first-picture');
  if (written) {
    let label = document.getElementById('first-picture-label');
    if (!label) {
      label = newLabel();
      written.after(label);
    }
    return { img: written, label, written: true };
  }
  // A `#scene=` link's render, asked for by the page's inline script (static/early-picture.js)
  // before this module was fetched.
  const early = window.shadelabEarlyPicture;
  const opening = early?.payload === payloadOf(location.hash) ? { early: early.img } : await openingScene().catch(() => null);
  if (!opening || live()) return null;
  const img = opening.early ?? new Image();
  img.id = 'first-picture';
  img.alt = "the server's render of this scene, shown until the live frame is ready";
  img.dataset.source = 'server';
  img.setAttribute('elementtiming', 'first-picture');
  if (opening.early) {
    // Already on its way.
  } else if (opening.url) {
    img.src = opening.url;
  } else {
    const controller = new AbortController();
    const watch = new MutationObserver(() => { if (live()) controller.abort(); });
    watch.observe(document.body, { attributes: true, attributeFilter: ['data-state'] });
    try {
      const r = await fetch('/api/render', { method: 'POST', headers: { 'content-type': 'application/json' }, body: opening.text, signal: controller.signal });
      if (!r.ok || r.headers.get('content-type') !== 'image/png') return null;
      img.src = URL.createObjectURL(await r.blob());
    } catch {
      return null;
    } finally {
      watch.disconnect();
    }
  }
  return { img, label: newLabel(), written: false };
}

function newLabel() {
  const label = document.createElement('span');
  label.id = 'first-picture-label';
  label.textContent = LABEL;
  label.title = LABEL_TITLE;
  return label;
}

/** Sizes the picture and the canvas as the live frame will be (fitFrame), on the full page. */
function place(img, width, height) {
  if (frameMode) return true;
  const canvas = document.getElementById('view');
  const fit = fitFrame(width, height);
  if (!fit) return false;
  img.style.width = canvas.style.width = `${fit.cssWidth}px`;
  img.style.height = canvas.style.height = `${fit.cssHeight}px`;
  return true;
}

async function showFirstPicture() {
  const canvas = document.getElementById('view');
  const slot = document.getElementById('canvas-slot');
  if (frameMode) document.body.classList.add('frame');
  else slot.append(canvas);
  const picture = await pictureOf();
  if (!picture) return;
  const { img, label, written } = picture;
  const drop = () => {
    img.remove();
    label?.remove();
    if (img.src.startsWith('blob:')) URL.revokeObjectURL(img.src);
  };
  // The server's picture is sized at once from the scene's size it carries (no jump when it
  // has loaded); a link's or a posted scene's once it has decoded.
  const sized = img.hasAttribute('width');
  if (sized && !place(img, Number(img.getAttribute('width')), Number(img.getAttribute('height')))) return drop();
  try {
    await img.decode();
  } catch {
    // An error answer does not decode: no picture.
    return drop();
  }
  if (live()) return drop();
  if (!sized && !place(img, img.naturalWidth, img.naturalHeight)) return drop();
  if (!written) (frameMode ? document.body : slot).append(img, label);
  document.body.dataset.placeholder = 'shown';
  const done = new MutationObserver(() => {
    if (!live()) return;
    done.disconnect();
    drop();
    // `withdrawn`: the renderer failed (`data-state=error`): no picture stands in for it.
    document.body.dataset.placeholder = document.body.dataset.state === 'ready' ? 'replaced' : 'withdrawn';
  });
  done.observe(document.body, { attributes: true, attributeFilter: ['data-state'] });
}

/** Settles when the first picture is on the page, or when none will be: app.js waits for it
 * (at most a second) before it opens the GPU device, whose set-up holds the main thread for
 * hundreds of milliseconds and would hold the picture's answer with it. */
export const firstPicture = showFirstPicture().catch(() => {});

/** The latest app.js starts, in ms from navigation start, when the picture is slower (a
 * scene the server must render first): the live frame is not held longer than that. */
const START_BY_MS = 400;

// The rest of the page (app.js: its modules, the renderer's download and compile, which take
// both cores of a small machine) starts once the picture has been painted — a frame after it
// is on the page — or at once when there is none, and never after START_BY_MS.
const painted = () => new Promise((resolve) => requestAnimationFrame(() => setTimeout(resolve, 0)));
const latest = new Promise((resolve) => setTimeout(resolve, Math.max(0, START_BY_MS - performance.now())));
Promise.race([firstPicture.then(painted), latest])
  .then(() => import('/app.js'))
  .catch((e) => console.error('shadelab: the page could not start:', e));
