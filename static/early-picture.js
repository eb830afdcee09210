// The first picture of a `#scene=` link, asked for before anything else on the page
// (docs/playground.md#the-first-picture). The server writes this file into the page as its one
// inline script, ahead of the style sheet, allowed by its hash in the page's
// Content-Security-Policy (src/server/page.rs): a module runs only once the page is parsed and
// its style sheet has arrived, and a fragment never reaches the server, so nothing sooner can
// ask for the link's render. It starts `GET /api/render.png?scene=…` (the server inflates the
// payload) and puts the image where the frame will be as soon as the parser has made that
// place, as the server writes a stored scene's picture into its page (src/server/page.rs), so
// that it is painted once it has arrived, whatever the scripts are doing; first-picture.js
// sizes, labels and removes it. A link too long for a request line (nginx's is 8 KB) is
// posted by first-picture.js instead.
(() => {
  const m = /^#scene=(.+)$/.exec(location.hash);
  if (!m || m[1].length > 6000) return;
  let payload;
  try {
    payload = decodeURIComponent(m[1]);
  } catch {
    return;
  }
  const img = new Image();
  img.id = 'first-picture';
  img.alt = "the server's render of this scene, shown until the live frame is ready";
  img.dataset.source = 'server';
  img.setAttribute('elementtiming', 'first-picture');
  img.fetchPriority = 'high';
  img.src = `/api/render.png?scene=${encodeURIComponent(payload)}`;
  window.shadelabEarlyPicture = { img, payload: m[1] };
  // The frame-only page (`?frame=1`): beside the canvas; else the first thing in its slot.
  const frame = new URLSearchParams(location.search).get('frame') === '1';
  const put = () => {
    const at = document.getElementById(frame ? 'view' : 'canvas-slot');
    if (!at) return false;
    if (frame) at.after(img);
    else at.prepend(img);
    return true;
  };
  const watch = new MutationObserver(() => { if (put()) watch.disconnect(); });
  watch.observe(document, { childList: true, subtree: true });
  document.addEventListener('DOMContentLoaded', () => watch.disconnect());
})();
