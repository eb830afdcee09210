// Self-contained share links: the scene's JSON text, deflated (raw DEFLATE, RFC 1951) and
// base64url-encoded without padding, in the URL fragment `#scene=…`. The fragment never
// reaches a server, so the link works with no store at all.

const toBase64Url = (bytes) => {
  let s = '';
  for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(s).replace(/\+/g, '-').replace(/\//g, '_').replace(/=+$/, '');
};

const fromBase64Url = (text) => {
  const b64 = text.replace(/-/g, '+').replace(/_/g, '/') + '==='.slice((text.length + 3) % 4);
  const bin = atob(b64);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out;
};

async function pipe(bytes, stream) {
  const buffer = await new Response(new Blob([bytes]).stream().pipeThrough(stream)).arrayBuffer();
  return new Uint8Array(buffer);
}

/** The fragment payload for a scene's JSON text. */
export async function encodeScene(json) {
  return toBase64Url(await pipe(new TextEncoder().encode(json), new CompressionStream('deflate-raw')));
}

/** The JSON text back from a fragment payload; throws a readable error on a damaged link. */
export async function decodeScene(payload) {
  let bytes;
  try {
    bytes = fromBase64Url(decodeURIComponent(payload));
  } catch {
    throw new Error('the #scene= link is not valid base64url');
  }
  try {
    return new TextDecoder('utf-8', { fatal: true }).decode(await pipe(bytes, new DecompressionStream('deflate-raw')));
  } catch {
    throw new Error('the #scene= link is damaged (it does not inflate to UTF-8 text)');
  }
}

/** `#scene=…` for the current origin. */
export async function fragmentLink(json) {
  return `${location.origin}/#scene=${await encodeScene(json)}`;
}

/** The `#scene=` payload of a URL hash, or null. */
export function payloadOf(hash) {
  const m = /^#scene=(.+)$/.exec(hash || '');
  return m ? m[1] : null;
}

export function bytesToBase64(bytes) {
  let s = '';
  for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(s);
}
