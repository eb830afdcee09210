// Orbit, pan and zoom on the frame: pointer and wheel input turned into the scene's camera.
import { state } from '/state.js';
import { sub, add, scale, dot, cross, len, norm, tidy, rotate } from '/vec.js';

/** Drag to orbit about the target, shift- (or right-) drag to pan, wheel to zoom: each moves
 * `state.doc.camera` and calls `changed` (the page schedules a load). */
export function setupOrbit(canvas, changed) {
  let drag = null;
  canvas.addEventListener('contextmenu', (e) => e.preventDefault());
  canvas.addEventListener('pointerdown', (e) => {
    if (!state.doc) return;
    canvas.setPointerCapture(e.pointerId);
    drag = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.button === 1 || e.shiftKey };
  });
  canvas.addEventListener('pointerup', () => { drag = null; });
  canvas.addEventListener('pointercancel', () => { drag = null; });
  canvas.addEventListener('pointermove', (e) => {
    if (!drag || !state.doc) return;
    const dx = e.clientX - drag.x;
    const dy = e.clientY - drag.y;
    drag.x = e.clientX;
    drag.y = e.clientY;
    const cam = state.doc.camera;
    const up = norm(cam.up);
    let offset = sub(cam.eye, cam.target);
    const r = len(offset);
    if (drag.pan) {
      const forward = norm(scale(offset, -1));
      const right = norm(cross(forward, up));
      const camUp = cross(right, forward);
      const perPixel = (2 * r * Math.tan((cam.fov_y_deg * Math.PI) / 360)) / canvas.clientHeight;
      const move = add(scale(right, -dx * perPixel), scale(camUp, dy * perPixel));
      cam.eye = tidy(add(cam.eye, move));
      cam.target = tidy(add(cam.target, move));
    } else {
      offset = rotate(offset, up, -dx * 0.01);
      const right = norm(cross(up, offset));
      const turned = rotate(offset, right, -dy * 0.01);
      // Stop short of the poles: looking straight along `up` has no defined orientation.
      const angle = Math.acos(Math.max(-1, Math.min(1, dot(norm(turned), up))));
      if (angle > 0.02 && angle < Math.PI - 0.02) offset = turned;
      cam.eye = tidy(add(cam.target, offset));
    }
    changed();
  });
  canvas.addEventListener('wheel', (e) => {
    if (!state.doc) return;
    e.preventDefault();
    const cam = state.doc.camera;
    const offset = sub(cam.eye, cam.target);
    const r = len(offset);
    const next = Math.min(cam.far * 0.9, Math.max(cam.near * 2, r * Math.exp(e.deltaY * 0.001)));
    cam.eye = tidy(add(cam.target, scale(offset, next / r)));
    changed();
  }, { passive: false });
}
