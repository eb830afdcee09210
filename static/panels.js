// The scene panels: a form for every field of the scene format, bound by JSON path to the
// page's scene document (the canonical form, so every field is present). Editing a field calls
// `ctx.edit(path, value)`; adding, removing or retyping calls `ctx.edit(..., {structural: true})`
// and the page rebuilds the panels. Inputs carry `data-path` in the parser's path syntax
// (`lights[0].attenuation.linear`), so an error from the Rust parser lands on its input.
// An object under "auto" shows what auto chose for it (the wasm module's `load_scene`, which
// resolves with the same model the renderer draws with).

import { wasm } from '/renderer.js';

export const BUILTIN_TEXTURES = [
  'builtin:checker', 'builtin:bricks', 'builtin:bricks-height', 'builtin:bricks-normal',
  'builtin:environment', 'builtin:environment-sphere',
];
const MESH_DEFAULTS = {
  sphere: { radius: 1, segments: 64, rings: 32 },
  plane: { size: [2, 2], subdivisions: 1 },
  cube: { size: 2 },
  torus: { major: 1, minor: 0.25, segments: 64, rings: 32 },
  // A model at once (the built-in UV sphere), never an empty source that is an error before
  // anything is chosen; the source field and the file picker replace it.
  gltf: 'builtin:uv-sphere',
};
export const DEFAULT_MATERIAL = {
  ka: [1, 1, 1], kd: [0.8, 0.8, 0.8], ks: [0.5, 0.5, 0.5], shininess: 32, reflectivity: [0, 0, 0],
  diffuse_map: null, bump_map: null, bump_scale: 1, normal_map: null, double_sided: false,
};
/** A new object: `mesh`, the default material, no transform, the scene's shading (the
 * panels' "+ sphere" and a model dropped on the frame). */
export const newObject = (mesh) => ({ mesh, material: clone(DEFAULT_MATERIAL), transform: { translate: [0, 0, 0], rotate_deg: [0, 0, 0], scale: [1, 1, 1] }, shading: null });
const ATTENUATION = { constant: 1, linear: 0, quadratic: 0 };
const texture = (src) => ({ src, filter: 'linear', mipmaps: true });
const clone = (v) => JSON.parse(JSON.stringify(v));

/** `lights[0].attenuation.linear` from ['lights', 0, 'attenuation', 'linear']. */
export function pathText(path) {
  let out = '';
  for (const seg of path) {
    if (typeof seg === 'number') out += `[${seg}]`;
    else if (/^[A-Za-z0-9_-]+$/.test(seg)) out += out ? `.${seg}` : seg;
    else out += `[${JSON.stringify(seg)}]`;
  }
  return out || '$';
}

export function getAt(obj, path) {
  return path.reduce((o, k) => (o == null ? undefined : o[k]), obj);
}

export function setAt(obj, path, value) {
  let o = obj;
  for (let i = 0; i < path.length - 1; i++) {
    if (o[path[i]] == null || typeof o[path[i]] !== 'object') o[path[i]] = typeof path[i + 1] === 'number' ? [] : {};
    o = o[path[i]];
  }
  o[path[path.length - 1]] = value;
}

// sRGB transfer function, for showing linear colours in a colour picker.
const encode = (c) => (c <= 0.0031308 ? 12.92 * c : 1.055 * Math.pow(c, 1 / 2.4) - 0.055);
const decode = (c) => (c <= 0.04045 ? c / 12.92 : Math.pow((c + 0.055) / 1.055, 2.4));
const round = (v, d = 4) => Math.round(v * 10 ** d) / 10 ** d;
export const linearToHex = (rgb) => '#' + rgb.map((c) => Math.round(Math.min(1, Math.max(0, encode(c))) * 255).toString(16).padStart(2, '0')).join('');
export const hexToLinear = (hex) => [1, 3, 5].map((i) => round(decode(parseInt(hex.slice(i, i + 2), 16) / 255)));

function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v == null || v === false) continue;
    if (k.startsWith('on')) el.addEventListener(k.slice(2), v);
    else if (k === 'class') el.className = v;
    else if (k === 'text') el.textContent = v;
    else el.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat(Infinity)) if (c != null && c !== false) el.append(c);
  return el;
}

export function buildPanels(root, ctx) {
  const bound = [];
  const scene = ctx.scene;
  const S = () => ctx.scene;

  const bind = (el, path, read, write) => {
    el.dataset.path = pathText(path);
    bound.push({ el, path, read, write });
    write(getAt(S(), path));
    return el;
  };

  // A number field: an edit that is not a number (emptied, or text the browser cannot read)
  // is marked and changes nothing; leaving the field puts the scene's value back, visibly.
  const num = (path, opts = {}) => {
    const el = h('input', { type: 'number', step: opts.step ?? 'any', min: opts.min, max: opts.max, class: 'num', title: opts.title });
    const readable = () => el.value.trim() !== '' && !el.validity.badInput && Number.isFinite(Number(el.value));
    el.addEventListener('input', () => {
      el.classList.remove('reverted');
      if (!readable()) {
        el.classList.add('invalid');
        el.title = `${pathText(path)}: enter a number (leaving the field keeps ${JSON.stringify(getAt(S(), path))})`;
        return;
      }
      el.classList.remove('invalid');
      el.title = opts.title || '';
      const v = Number(el.value);
      ctx.edit(path, opts.integer ? Math.round(v) : v);
    });
    el.addEventListener('change', () => {
      if (readable()) return;
      el.value = getAt(S(), path) ?? '';
      el.classList.remove('invalid');
      el.classList.add('reverted');
      el.title = `${pathText(path)}: not a number; back to ${el.value}`;
      setTimeout(() => el.classList.remove('reverted'), 1500);
    });
    return bind(el, path, () => Number(el.value), (v) => { el.value = v ?? ''; });
  };
  // A slider beside a number field, for the values a learner sweeps: linear for 0–1 and
  // angles, logarithmic for exponents (shininess, the spot exponent).
  const slider = (path, { min, max, log = false, step = 0.01 }) => {
    const lo = log ? Math.log10(min) : min;
    const hi = log ? Math.log10(max) : max;
    const el = h('input', { type: 'range', class: 'slider', min: lo, max: hi, step: log ? 0.01 : step, title: `${pathText(path)}${log ? ' (logarithmic)' : ''}` });
    el.dataset.slider = pathText(path);
    el.addEventListener('input', () => {
      const t = Number(el.value);
      const v = log ? Math.round(10 ** t * 100) / 100 : Math.round(t * 1000) / 1000;
      ctx.edit(path, v);
      const field = root.querySelector(`input.num[data-path="${CSS.escape(pathText(path))}"]`);
      if (field && document.activeElement !== field) field.value = v;
    });
    bound.push({ el, path, write: (v) => { if (typeof v === 'number') el.value = log ? Math.log10(Math.max(min, v)) : v; } });
    bound[bound.length - 1].write(getAt(S(), path));
    return el;
  };
  // A number field with its slider.
  const ranged = (path, opts, range) => h('span', { class: 'vec' }, num(path, opts), slider(path, range));
  // An RGB colour's strength: one slider scaling all three channels (0–1 coefficients), its
  // hue kept.
  const strength = (path) => {
    const el = h('input', { type: 'range', class: 'slider', min: 0, max: 1, step: 0.01, title: `${pathText(path)}: strength (scales the three channels)` });
    el.dataset.slider = pathText(path);
    el.addEventListener('input', () => {
      const c = getAt(S(), path) || [0, 0, 0];
      const m = Math.max(...c);
      const t = Number(el.value);
      const next = m > 0 ? c.map((v) => Math.round((v / m) * t * 1e4) / 1e4) : [t, t, t];
      ctx.edit(path, next);
      for (let i = 0; i < 3; i++) {
        const f = root.querySelector(`input.num[data-path="${CSS.escape(pathText([...path, i]))}"]`);
        if (f) f.value = next[i];
      }
    });
    bound.push({ el, path, write: (v) => { if (Array.isArray(v)) el.value = Math.max(...v); } });
    bound[bound.length - 1].write(getAt(S(), path));
    return el;
  };
  const vec = (path, n = 3, opts = {}) => h('span', { class: 'vec' }, Array.from({ length: n }, (_, i) => num([...path, i], opts)));
  const rgb = (path, opts = {}) => {
    const picker = h('input', { type: 'color', class: 'swatch', title: 'colour (shown sRGB-encoded; stored linear)' });
    const fields = [0, 1, 2].map((i) => num([...path, i], { step: 0.05, min: 0, max: opts.max }));
    picker.addEventListener('input', () => {
      const lin = hexToLinear(picker.value);
      ctx.edit(path, lin);
      fields.forEach((f, i) => { f.value = lin[i]; });
    });
    bind(picker, path, () => hexToLinear(picker.value), (v) => { if (Array.isArray(v)) picker.value = linearToHex(v); });
    delete picker.dataset.path; // the number fields carry the path
    // The three numbers wrap as one (never 2 + 1 on a phone); the swatch and the strength
    // slider may wrap around them.
    return h('span', { class: 'rgb' }, picker, h('span', { class: 'triplet' }, fields), opts.max === 1 ? strength(path) : null);
  };
  const select = (path, options, opts = {}) => {
    const el = h('select', {}, options.map(([value, label]) => h('option', { value: JSON.stringify(value), text: label })));
    el.addEventListener('change', () => ctx.edit(path, JSON.parse(el.value), { structural: opts.structural }));
    return bind(el, path, () => JSON.parse(el.value), (v) => { el.value = JSON.stringify(v ?? null); });
  };
  const check = (path) => {
    const el = h('input', { type: 'checkbox' });
    el.addEventListener('change', () => ctx.edit(path, el.checked));
    return bind(el, path, () => el.checked, (v) => { el.checked = !!v; });
  };
  const text = (path, opts = {}) => {
    const el = h('input', { type: 'text', class: 'text', placeholder: opts.placeholder, maxlength: opts.maxlength });
    el.addEventListener(opts.onCommit ? 'change' : 'input', () => (opts.onCommit ? opts.onCommit(el.value) : ctx.edit(path, el.value)));
    return bind(el, path, () => el.value, (v) => { el.value = v ?? ''; });
  };
  const row = (label, ...inputs) => h('div', { class: 'row' }, h('label', { text: label }), h('div', { class: 'inputs' }, inputs));
  const section = (title, open, ...body) => h('details', { class: 'panel', open, 'data-section': title }, h('summary', { text: title }), body);
  const button = (label, onclick, cls = '') => h('button', { type: 'button', class: cls, onclick }, label);
  const structural = (mutate) => () => { const s = S(); mutate(s); ctx.edit([], s, { structural: true }); };

  const textureSelect = (path) => {
    const current = getAt(S(), path);
    const src = current?.src ?? null;
    const options = [[null, 'none'], ...BUILTIN_TEXTURES.map((t) => [t, t])];
    if (src && !BUILTIN_TEXTURES.includes(src)) options.push([src, src.length > 40 ? src.slice(0, 37) + '…' : src]);
    const el = h('select', {}, options.map(([v, l]) => h('option', { value: JSON.stringify(v), text: l })));
    el.value = JSON.stringify(src);
    el.dataset.path = pathText(path);
    el.addEventListener('change', () => {
      const v = JSON.parse(el.value);
      ctx.edit(path, v == null ? null : { ...(getAt(S(), path) || texture(v)), src: v }, { structural: true });
    });
    const custom = h('input', { type: 'text', class: 'text', placeholder: 'asset id or data:image/png;base64,… (or image/jpeg)' });
    custom.addEventListener('change', () => {
      const v = custom.value.trim();
      if (v) ctx.edit(path, { ...(getAt(S(), path) || texture(v)), src: v }, { structural: true });
    });
    const upload = h('input', { type: 'file', accept: 'image/png,image/jpeg', class: 'upload', title: 'upload a PNG or JPEG' });
    upload.addEventListener('change', async () => {
      const file = upload.files?.[0];
      if (!file) return;
      try {
        const src = await ctx.upload(file);
        ctx.edit(path, { ...(getAt(S(), path) || texture(src)), src }, { structural: true });
      } catch (e) {
        upload.title = `upload failed: ${e.message}`;
        upload.classList.add('invalid');
      }
    });
    const extra = current ? [
      select([...path, 'filter'], [['linear', 'linear'], ['nearest', 'nearest']]),
      h('label', { class: 'inline' }, check([...path, 'mipmaps']), 'mipmaps'),
    ] : [];
    return h('span', { class: 'texture' }, el, extra, h('details', { class: 'more' }, h('summary', { text: 'other…' }), custom, h('label', { class: 'inline' }, 'PNG or JPEG:', upload)));
  };

  const materialEditor = (path) => h('div', { class: 'material' },
    row('k_a', rgb([...path, 'ka'], { max: 1 })),
    row('k_d', rgb([...path, 'kd'], { max: 1 })),
    row('k_s', rgb([...path, 'ks'], { max: 1 })),
    row('shininess α', ranged([...path, 'shininess'], { min: 0, max: 10000, step: 1 }, { min: 1, max: 10000, log: true })),
    row('k_r (reflect)', rgb([...path, 'reflectivity'], { max: 1 })),
    row('diffuse map', textureSelect([...path, 'diffuse_map'])),
    row('bump map', textureSelect([...path, 'bump_map'])),
    row('bump scale', num([...path, 'bump_scale'], { step: 0.1 })),
    row('normal map', textureSelect([...path, 'normal_map'])),
    row('double sided', check([...path, 'double_sided'])),
  );

  // Scene-wide settings.
  const general = section('Scene', true,
    row('name', text(['name'], { maxlength: 200 })),
    row('image size', num(['image', 'width'], { min: 1, max: 4096, step: 1, integer: true }), '×', num(['image', 'height'], { min: 1, max: 4096, step: 1, integer: true })),
    row('background', rgb(['image', 'background'], { max: 1 })),
    row('ambient L_a', rgb(['ambient'])),
    row('shading', select(['render', 'shading'], [['phong', 'Phong (per fragment)'], ['gouraud', 'Gouraud (per vertex)'], ['flat', 'flat (face normals)'], ['auto', 'auto (cheapest within the budget)']])),
    row('error budget', ranged(['render', 'error_budget'], { min: 0, max: 1, step: 0.001, title: 'mean FLIP of the frame that "auto" must stay within' }, { min: 0, max: 0.2, step: 0.001 })),
    row('specular', select(['render', 'specular'], [['phong', 'Phong (r·v)'], ['blinn', 'Blinn (n·h)']])),
    row('MSAA', select(['render', 'msaa'], [[1, '1 (off)'], [4, '4×']])),
    row('encoding', select(['render', 'encoding'], [['srgb', 'sRGB'], ['linear', 'linear (no encoding)']])),
  );

  const cameraPanel = section('Camera', false,
    row('eye', vec(['camera', 'eye'], 3, { step: 0.1 })),
    row('target', vec(['camera', 'target'], 3, { step: 0.1 })),
    row('up', vec(['camera', 'up'], 3, { step: 0.1 })),
    row('fov y (deg)', num(['camera', 'fov_y_deg'], { min: 1, max: 179, step: 1 })),
    row('near / far', num(['camera', 'near'], { step: 0.01 }), num(['camera', 'far'], { step: 1 })),
    h('p', { class: 'hint', text: 'On the canvas: drag to orbit, shift- or right-drag to pan, wheel to zoom.' }),
  );

  // Lights.
  const retype = (i, type) => structural((s) => {
    const old = s.lights[i];
    const base = { type, diffuse: old.diffuse, specular: old.specular };
    const position = old.position ?? [2, 2, 2];
    const direction = old.direction ?? (old.position ? old.position.map((c) => -c) : [0, -1, 0]);
    if (type === 'directional') s.lights[i] = { ...base, direction };
    if (type === 'point') s.lights[i] = { ...base, position, attenuation: old.attenuation ?? { ...ATTENUATION } };
    if (type === 'spot') s.lights[i] = { ...base, position, direction, cutoff_deg: old.cutoff_deg ?? 30, exponent: old.exponent ?? 0, attenuation: old.attenuation ?? { ...ATTENUATION } };
  });
  const newLight = (type) => ({
    directional: { type, diffuse: [1, 1, 1], specular: [1, 1, 1], direction: [-1, -1, -1] },
    point: { type, diffuse: [1, 1, 1], specular: [1, 1, 1], position: [2, 2, 2], attenuation: { ...ATTENUATION } },
    spot: { type, diffuse: [1, 1, 1], specular: [1, 1, 1], position: [0, 3, 0], direction: [0, -1, 0], cutoff_deg: 30, exponent: 0, attenuation: { ...ATTENUATION } },
  })[type];
  const lightCard = (light, i) => {
    const p = ['lights', i];
    const type = h('select', { 'data-path': pathText([...p, 'type']) }, ['directional', 'point', 'spot'].map((t) => h('option', { value: t, text: t })));
    type.value = light.type;
    type.addEventListener('change', () => retype(i, type.value)());
    const att = (ap) => [
      row('attenuation c', num([...ap, 'constant'], { min: 0, step: 0.1 })),
      row('attenuation b (d)', num([...ap, 'linear'], { min: 0, step: 0.01 })),
      row('attenuation a (d²)', num([...ap, 'quadratic'], { min: 0, step: 0.01 })),
    ];
    return h('div', { class: 'card', 'data-light': i },
      h('div', { class: 'card-head' }, h('strong', { text: `light ${i}` }), type,
        button('remove', structural((s) => s.lights.splice(i, 1)), 'small danger')),
      row('diffuse L_d', rgb([...p, 'diffuse'])),
      row('specular L_s', rgb([...p, 'specular'])),
      light.type !== 'directional' ? row('position', vec([...p, 'position'], 3, { step: 0.1 })) : null,
      light.type !== 'point' ? row('direction', vec([...p, 'direction'], 3, { step: 0.1 })) : null,
      light.type === 'spot' ? row('cutoff (deg)', ranged([...p, 'cutoff_deg'], { min: 0, max: 90, step: 1 }, { min: 0, max: 90, step: 0.5 })) : null,
      light.type === 'spot' ? row('exponent', ranged([...p, 'exponent'], { min: 0, step: 1 }, { min: 0.1, max: 1000, log: true })) : null,
      light.type !== 'directional' ? att([...p, 'attenuation']) : null,
    );
  };
  const lights = section(`Lights (${scene.lights.length}/16)`, true,
    scene.lights.map(lightCard),
    h('div', { class: 'adders' }, ['point', 'directional', 'spot'].map((t) =>
      button(`+ ${t}`, structural((s) => { if (s.lights.length < 16) s.lights.push(newLight(t)); }), 'small'))),
  );

  // Named materials.
  const names = Object.keys(scene.materials);
  const rename = (from) => (to) => {
    to = to.trim();
    if (!to || to === from || to in S().materials) { ctx.rebuild(); return; }
    structural((s) => {
      const m = {};
      for (const [k, v] of Object.entries(s.materials)) m[k === from ? to : k] = v;
      s.materials = m;
      for (const o of s.objects) if (o.material === from) o.material = to;
    })();
  };
  const materials = section(`Materials (${names.length})`, false,
    names.map((name) => h('div', { class: 'card', 'data-material': name },
      h('div', { class: 'card-head' }, text(['materials', name, '__name'], { onCommit: rename(name) }),
        button('remove', structural((s) => {
          for (const o of s.objects) if (o.material === name) o.material = clone(s.materials[name]);
          delete s.materials[name];
        }), 'small danger')),
      materialEditor(['materials', name]))),
    h('div', { class: 'adders' }, button('+ material', structural((s) => {
      let n = 1;
      while (`material ${n}` in s.materials) n++;
      s.materials[`material ${n}`] = clone(DEFAULT_MATERIAL);
    }), 'small')),
  );
  // The rename fields show the name, not a value at a path.
  for (const b of bound) if (b.path[b.path.length - 1] === '__name') { b.el.value = b.path[1]; b.write = () => {}; delete b.el.dataset.path; }

  // Objects.
  const meshKind = (mesh) => Object.keys(mesh)[0];
  const objectCard = (object, i) => {
    const p = ['objects', i];
    const kind = meshKind(object.mesh);
    const kindSel = h('select', { 'data-path': pathText([...p, 'mesh']) },
      [...Object.keys(MESH_DEFAULTS), ...(kind in MESH_DEFAULTS ? [] : [kind])].map((k) => h('option', { value: k, text: k })));
    kindSel.value = kind;
    kindSel.addEventListener('change', structural((s) => { s.objects[i].mesh = { [kindSel.value]: clone(MESH_DEFAULTS[kindSel.value]) }; }));
    const mp = [...p, 'mesh', kind];
    const meshFields = {
      sphere: () => [row('radius', num([...mp, 'radius'], { step: 0.1 })), row('segments / rings', num([...mp, 'segments'], { step: 1, integer: true }), num([...mp, 'rings'], { step: 1, integer: true }))],
      plane: () => [row('size x / z', num([...mp, 'size', 0], { step: 0.5 }), num([...mp, 'size', 1], { step: 0.5 })), row('subdivisions', num([...mp, 'subdivisions'], { step: 1, integer: true }))],
      cube: () => [row('size', num([...mp, 'size'], { step: 0.1 }))],
      torus: () => [row('major / minor', num([...mp, 'major'], { step: 0.1 }), num([...mp, 'minor'], { step: 0.05 })), row('segments / rings', num([...mp, 'segments'], { step: 1, integer: true }), num([...mp, 'rings'], { step: 1, integer: true }))],
      gltf: () => {
        const pick = h('input', { type: 'file', accept: '.glb,.gltf,model/gltf-binary,model/gltf+json', class: 'upload', title: 'upload a .glb or a .gltf (its buffers and images embedded)' });
        pick.dataset.upload = pathText(mp);
        pick.addEventListener('change', async () => {
          const file = pick.files?.[0];
          if (!file) return;
          try {
            ctx.edit(mp, await ctx.upload(file), { structural: true });
          } catch (e) {
            pick.title = `upload failed: ${e.message}`;
            pick.classList.add('invalid');
          }
        });
        return [
          row('source', text([...mp], { placeholder: 'builtin:NAME, asset:ID or data:model/gltf…', onCommit: (v) => ctx.edit(mp, v.trim(), { structural: true }) })),
          row('file', h('label', { class: 'inline' }, pick)),
        ];
      },
    }[kind] || (() => [h('p', { class: 'hint', text: `${kind} mesh: edit it in the JSON view.` })]);
    const inline = typeof object.material !== 'string';
    const matSel = h('select', { 'data-path': pathText([...p, 'material']) },
      h('option', { value: '', text: 'inline material' }), Object.keys(S().materials).map((n) => h('option', { value: n, text: n })));
    matSel.value = inline ? '' : object.material;
    matSel.addEventListener('change', structural((s) => {
      const o = s.objects[i];
      o.material = matSel.value === '' ? clone(typeof o.material === 'string' ? s.materials[o.material] ?? DEFAULT_MATERIAL : o.material) : matSel.value;
    }));
    const shading = select([...p, 'shading'], [[null, `scene (${S().render.shading})`], ['flat', 'flat'], ['gouraud', 'Gouraud'], ['phong', 'Phong'], ['auto', 'auto']]);
    // "scene (…)" follows the scene's shading (`refresh`).
    shading.options[0].dataset.sceneShading = '';
    const autoChoice = h('span', { class: 'auto-choice', 'data-auto-object': i });
    return h('div', { class: 'card', 'data-object': i },
      h('div', { class: 'card-head' }, h('strong', { text: `object ${i}` }), kindSel,
        button('remove', structural((s) => s.objects.splice(i, 1)), 'small danger')),
      meshFields(),
      row('translate', vec([...p, 'transform', 'translate'], 3, { step: 0.1 })),
      row('rotate (deg)', vec([...p, 'transform', 'rotate_deg'], 3, { step: 5 })),
      row('scale', vec([...p, 'transform', 'scale'], 3, { step: 0.1 })),
      row('shading', shading),
      row('auto chose', autoChoice),
      row('material', matSel),
      inline ? materialEditor([...p, 'material']) : null,
    );
  };
  const objects = section(`Objects (${scene.objects.length})`, true,
    scene.objects.map(objectCard),
    h('div', { class: 'adders' }, Object.keys(MESH_DEFAULTS).filter((k) => k !== 'gltf').map((k) =>
      button(`+ ${k}`, structural((s) => s.objects.push(newObject({ [k]: clone(MESH_DEFAULTS[k]) }))), 'small'))),
  );

  // Environment.
  const env = scene.environment;
  const envToggle = h('input', { type: 'checkbox', 'data-path': 'environment' });
  envToggle.checked = env != null;
  envToggle.addEventListener('change', structural((s) => {
    s.environment = envToggle.checked ? { map: texture('builtin:environment'), projection: 'equirect', intensity: 1, background: false } : null;
  }));
  const environment = section('Environment', false,
    row('environment map', h('label', { class: 'inline' }, envToggle, 'on')),
    env ? [
      row('map', textureSelect(['environment', 'map'])),
      row('projection', select(['environment', 'projection'], [['equirect', 'equirect'], ['sphere', 'sphere map']])),
      row('intensity', num(['environment', 'intensity'], { min: 0, step: 0.1 })),
      row('as background', check(['environment', 'background'])),
    ] : h('p', { class: 'hint', text: 'Reflection (k_r) needs an environment map.' }),
  );

  root.replaceChildren(general, lights, objects, materials, environment, cameraPanel);
  /** Each object's auto choice beside it; the row is hidden for objects not under auto. */
  const showAuto = () => {
    let choices = [];
    try {
      const r = JSON.parse(wasm.load_scene(JSON.stringify(S())));
      choices = r.ok ? r.auto ?? [] : [];
    } catch (e) {
      console.warn('auto choices unavailable', e);
    }
    for (const el of root.querySelectorAll('[data-auto-object]')) {
      const c = choices.find((c) => c.object === `objects[${el.dataset.autoObject}]`);
      el.closest('.row').hidden = !c;
      if (!c) continue;
      const geometry = c.segments != null ? ` ${c.segments}×${c.rings}` : ' (its own geometry)';
      // An infinite prediction (no fit for the method) arrives as null.
      const flip = Number.isFinite(c.predicted_flip) ? c.predicted_flip.toPrecision(2) : 'unknown';
      el.textContent = `${c.method}${geometry} · predicted FLIP ${flip}`;
      el.dataset.method = c.method;
    }
  };
  showAuto();
  /** The field of a path: the input at it, else the nearest one above it (a whole vector's
   * error lands on its first field; a missing field's on its object's first). */
  const fieldOf = (path) => {
    const all = [...root.querySelectorAll('[data-path]')];
    const exact = all.find((el) => el.dataset.path === path);
    if (exact) return exact;
    const under = all.find((el) => el.dataset.path.startsWith(path + '.') || el.dataset.path.startsWith(path + '['));
    if (under) return under;
    let p = path;
    while (p) {
      p = p.replace(/(\.[^.[\]]+|\[[^\]]*\])$/, '');
      const at = all.find((el) => el.dataset.path === p);
      if (at) return at;
      if (!/[.[]/.test(p)) break;
    }
    return null;
  };
  return {
    /** Writes current values into every input that does not have focus. */
    refresh() {
      for (const b of bound) if (document.activeElement !== b.el) b.write(getAt(S(), b.path));
      for (const o of root.querySelectorAll('option[data-scene-shading]')) o.textContent = `scene (${S().render.shading})`;
      showAuto();
    },
    /** The words the panels label a path's field with ("light 0 · position"), or null. */
    labelOf(path) {
      const el = fieldOf(path);
      if (!el) return null;
      const row = el.closest('.row');
      const card = el.closest('.card');
      const section = el.closest('details.panel')?.querySelector('summary')?.textContent.replace(/ \(.*/, '');
      const cardName = card?.querySelector('.card-head strong')?.textContent
        ?? (card?.dataset.material != null ? `material “${card.dataset.material}”` : null);
      // A path that holds fields (`lights`, `objects[0].mesh.sphere`) is named as what holds
      // them, not as the first field inside (`lights` was "light 0 · type").
      if (el.dataset.path.startsWith(`${path}.`) || el.dataset.path.startsWith(`${path}[`)) {
        if (!/[.[]/.test(path)) return section || null;
        const last = path.match(/\.([^.[\]]+)$/)?.[1];
        return [cardName ?? section, last].filter(Boolean).join(' · ') || null;
      }
      const words = row?.querySelector(':scope > label')?.textContent
        ?? (card && el.closest('.card-head') ? 'type' : null);
      return [cardName ?? section, words].filter(Boolean).join(' · ') || null;
    },
    /** Shows and focuses a path's field (its section opened); false when no field has it. */
    focus(path) {
      const el = fieldOf(path);
      if (!el) return false;
      for (let d = el.closest('details'); d; d = d.parentElement?.closest('details')) d.open = true;
      el.scrollIntoView({ block: 'center' });
      el.focus();
      return true;
    },
    /** Marks the inputs an error path points at (or lies under). */
    markErrors(errors) {
      for (const el of root.querySelectorAll('.invalid')) { el.classList.remove('invalid'); el.removeAttribute('title'); }
      for (const e of errors) {
        for (const el of root.querySelectorAll('[data-path]')) {
          const p = el.dataset.path;
          const under = (a, b) => a === b || a.startsWith(b + '.') || a.startsWith(b + '[');
          if (under(e.path, p) || under(p, e.path)) {
            el.classList.add('invalid');
            el.title = `${e.path}: ${e.message}`;
          }
        }
      }
    },
  };
}
