// The first picture of a `#scene=` link, asked for before anything else on the page
// (docs/playground.md#the-first-picture). The server writes this file into the page as its one
// inline script, ahead of the style sheet, allowed by its hash in the page's
// Content-Security-Policy (src/server/page.rs): a module runs only once the page is parsed and
// its style sheet has arrived, and a fragment never reaches the server, so nothing sooner can
// ask for the link's render. It starts `GET /api/render.png?scene=…` (the server inflates the
// payload) and leaves the image for first-picture.js, which places, labels and removes it. A
// link too long for a request line (nginx's is 8 KB) is posted by first-picture.js instead.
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
})();
