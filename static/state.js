// The page's state, declared in one place: the renderer, the scene document and its canonical
// text, the editors, the history, what is drawn and checked (static/app.js and the modules it
// uses read and write it; nothing else holds scene state).
import { parseView } from '/view.js';

export const $ = (id) => document.getElementById(id);
export const params = new URLSearchParams(location.search);
export const frameMode = params.get('frame') === '1';
export const storedId = (/^\/s\/([^/]+)\/?$/.exec(location.pathname) || [])[1] || null;
// What the frame shows besides the scene (view.js): from `?view=`, kept there as it changes.
export const askedView = parseView(params.get('view'));

export const state = {
  pg: null,
  view: askedView.view,
  doc: null, // the scene being edited (canonical form after every successful load)
  canonical: '', // canonical JSON text of the scene drawn
  sent: null, // the JSON text last handed to the renderer
  needsLoad: false,
  needsRender: false,
  live: !frameMode && params.get('live') !== '0',
  crashed: false,
  frames: 0,
  stats: { count: 0, since: performance.now(), cpu: NaN },
  example: null,
  panels: null,
  json: null,
  wgsl: null,
  shaderText: null,
  tolerance: null,
  paused: false, // the Lab tab or the compare view is drawing its own variants of the scene
  lab: null,
  compare: null,
  // Work is never lost (docs/playground.md#work-is-never-lost): every scene drawn is autosaved;
  // `history` holds the canonical scenes for undo / redo; `pristine` is the canonical text of the
  // last example or link opened (an edit makes the scene differ from it: `dirty()`).
  history: [],
  historyAt: -1,
  historyStamp: 0,
  historyBurst: false,
  pristine: null,
  initialCamera: null,
  // The canvas fits its column at the device pixel ratio (docs/playground.md#the-frame-on-screen):
  // `displayScale` canvas pixels per scene pixel; `loaded` is the text of the last scene that
  // loaded, handed to the renderer again when the scale changes.
  displayScale: 1,
  loaded: null,
  labels: null,
  // Set as the page runs (declared here so that the whole state is in one place):
  errors: null, // the last failed load's errors ({path, message}), for the panels and a drop
  jsonMarks: null, // the JSON editor's marks of those errors ({path, line})
  shaderErrors: null, // the custom shader's diagnostics, with their editor offsets
  drawn: null, // the canonical text of the scene on screen (what Validate sends)
  validated: null, // the canonical text the last validation checked
  variants: null, // the open example's variants, drawn below the frame
  variantBlobs: null, // their frames as drawn there, PNG blobs
  fittedFor: null, // the scene size (`W×H`) the canvas was last fitted for
};

export const AUTOSAVE_KEY = 'shadelab.autosave';
export const dirty = () => state.canonical !== '' && state.pristine !== null && state.canonical !== state.pristine;
