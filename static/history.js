// Work is never lost (docs/playground.md#work-is-never-lost): every scene drawn is autosaved,
// and the canonical scenes are kept for undo and redo (a burst of edits is one step).
import { $, frameMode, state, AUTOSAVE_KEY } from '/state.js';
import { markValidation } from '/validate.js';

/**
 * After a successful load: autosave the scene, and record it for undo (a burst of edits, such
 * as an orbit drag, within 500 ms is one step); undo and redo themselves move in the history.
 */
export function remember(from) {
  try {
    localStorage.setItem(AUTOSAVE_KEY, state.canonical);
  } catch { /* storage full or refused: the history still holds the scene */ }
  if (from === 'example' || from === 'link' || from === 'restore') {
    // A restored scene is the person's own work: an example replacing it asks first.
    state.pristine = from === 'restore' ? '' : state.canonical;
    state.initialCamera = JSON.stringify(state.doc.camera);
  }
  markValidation();
  if (from === 'history') return updateHeader();
  // Framing a dropped model is part of the drop: one undo step.
  if (from === 'drop-frame') {
    state.history[state.historyAt] = state.canonical;
    return updateHeader();
  }
  const now = performance.now();
  if (state.history[state.historyAt] === state.canonical) return updateHeader();
  state.history.length = state.historyAt + 1;
  const burst = from === 'panel' || from === 'orbit' || from === 'json' || from === 'shader';
  // Only a burst continues a burst: an example or a link stays its own step.
  if (burst && state.historyBurst && state.historyAt > 0 && now - state.historyStamp < 500) state.history[state.historyAt] = state.canonical;
  else state.history.push(state.canonical);
  state.historyBurst = burst;
  state.history.splice(0, Math.max(0, state.history.length - 200));
  state.historyAt = state.history.length - 1;
  state.historyStamp = now;
  updateHeader();
}

function updateHeader() {
  if (frameMode) return;
  $('undo').disabled = state.historyAt <= 0;
  $('redo').disabled = state.historyAt >= state.history.length - 1;
  // visibility, not display: the header keeps its layout (the frame must not move when a
  // shader is edited).
  $('custom-mark').classList.toggle('on', !!state.doc?.shader);
}

/** The scene `step` places back (−1, undo) or forward (+1, redo) in the history, now current;
 * null at either end. */
export function historyStep(step) {
  const at = state.historyAt + step;
  if (at < 0 || at >= state.history.length) return null;
  state.historyAt = at;
  return state.history[at];
}

export function autosaved() {
  try {
    return frameMode ? null : localStorage.getItem(AUTOSAVE_KEY);
  } catch {
    return null;
  }
}
