// The example gallery: the seed's topics, one small scene each. Every scene is ordinary scene
// JSON (docs/scene-format.md); the page canonicalises it on load. Beside the scene, an example
// may carry `labels` (one per object, shown under it on the frame; null for a floor), a
// `note` (shown under the frame) and `variants`: the same scene with scene-wide fields set
// (`set`: [[path, value], …]), each drawn below the frame with its label (docs/playground.md).

const sphere = (x = 0, material = undefined, extra = {}) => ({
  mesh: { sphere: {} },
  ...(material ? { material } : {}),
  transform: { translate: [x, 0, 0], ...(extra.transform || {}) },
  ...(extra.shading ? { shading: extra.shading } : {}),
});

const floor = (material = { kd: [0.6, 0.6, 0.6], ks: [0.2, 0.2, 0.2], shininess: 16 }, y = -1) => ({
  mesh: { plane: { size: [8, 8], subdivisions: 1 } },
  material,
  transform: { translate: [0, y, 0] },
});

const camera = (eye = [0, 1.2, 5], target = [0, 0, 0], fov = 45) => ({ eye, target, up: [0, 1, 0], fov_y_deg: fov, near: 0.1, far: 100 });
const key = { type: 'point', position: [3, 3, 4] };

// A row of five spheres differing in one material field.
const row = (name, field, values, base = {}) => ({
  name,
  image: { width: 640, height: 256, background: [0.02, 0.02, 0.03] },
  camera: camera([0, 0, 9], [0, 0, 0], 31),
  ambient: [0.05, 0.05, 0.05],
  lights: [{ type: 'point', position: [2, 4, 6] }],
  objects: values.map((v, i) => ({
    mesh: { sphere: {} },
    material: { kd: [0.6, 0.15, 0.1], ks: [0.8, 0.8, 0.8], shininess: 32, ...base, [field]: v },
    transform: { translate: [(i - 2) * 2.3, 0, 0] },
  })),
});
const rowLabels = (symbol, values, show = (v) => v) => values.map((v) => `${symbol} = ${show(v)}`);
const NO_SHADOWS = 'No shadows: nothing here (nor in the Phong model) blocks light, so the spot lights the floor under the sphere as if the sphere were not there.';

export const EXAMPLES = [
  {
    id: 'point', topic: 'Lights', title: 'Point light',
    text: 'A point light emits equally in all directions; its attenuation is 1/(a·d² + b·d + c).',
    scene: {
      name: 'point light', camera: camera(), lights: [{ type: 'point', position: [2, 2.5, 3], attenuation: { constant: 1, linear: 0.05, quadratic: 0.02 } }],
      objects: [sphere(0, { kd: [0.8, 0.3, 0.2], ks: [0.6, 0.6, 0.6], shininess: 40 }), floor()],
    },
  },
  {
    id: 'directional', topic: 'Lights', title: 'Directional light',
    text: 'A directional light (the sun) has only a direction: no position, no decay.',
    scene: {
      name: 'directional light', camera: camera(), lights: [{ type: 'directional', direction: [-1, -1.5, -1] }],
      objects: [sphere(0, { kd: [0.2, 0.5, 0.8], ks: [0.5, 0.5, 0.5], shininess: 60 }), floor()],
    },
  },
  {
    id: 'spot', topic: 'Lights', title: 'Spot light, hard edge',
    text: 'A spot light is a point light restricted to a cone; exponent 0 gives a hard-edged cone.',
    scene: {
      name: 'spot light', camera: camera([0, 3, 6], [0, -0.5, 0]), ambient: [0.03, 0.03, 0.03],
      lights: [{ type: 'spot', position: [0, 4, 0], direction: [0, -1, 0], cutoff_deg: 25, exponent: 0 }],
      objects: [sphere(0, { kd: [0.8, 0.8, 0.8], ks: [0.4, 0.4, 0.4], shininess: 30 }), floor()],
    },
    note: NO_SHADOWS,
  },
  {
    id: 'spot-exponent', topic: 'Lights', title: 'Spot light, soft falloff',
    text: 'The spot exponent shapes the fall-off inside the cone: (cos φ)^exponent.',
    scene: {
      name: 'spot exponent', camera: camera([0, 3, 6], [0, -0.5, 0]), ambient: [0.03, 0.03, 0.03],
      lights: [{ type: 'spot', position: [0, 4, 0], direction: [0, -1, 0], cutoff_deg: 40, exponent: 20, color: [1.5, 1.4, 1.2] }],
      objects: [sphere(0, { kd: [0.8, 0.8, 0.8], ks: [0.4, 0.4, 0.4], shininess: 30 }), floor()],
    },
    note: NO_SHADOWS,
  },
  {
    id: 'three-lights', topic: 'Lights', title: 'All three types',
    text: 'A red point, a green spot and a blue directional light on one scene.',
    scene: {
      name: 'three light types', camera: camera([0, 2, 6], [0, 0, 0]), ambient: [0.02, 0.02, 0.02],
      lights: [
        { type: 'point', position: [-3, 2, 2], color: [1, 0.2, 0.2] },
        { type: 'spot', position: [0, 4, 1], direction: [0, -1, -0.2], cutoff_deg: 20, exponent: 5, color: [0.2, 1, 0.2] },
        { type: 'directional', direction: [1, -1, -1], color: [0.3, 0.3, 1] },
      ],
      objects: [sphere(-1.2, { kd: [0.9, 0.9, 0.9] }), { mesh: { cube: { size: 1.4 } }, material: { kd: [0.9, 0.9, 0.9] }, transform: { translate: [1.3, 0, 0], rotate_deg: [20, 35, 0] } }, floor()],
    },
    labels: ['sphere', 'cube', null],
    note: 'No shadows: the spot’s cone reaches the floor through the objects.',
  },
  ...[
    ['ambient', 'Ambient term only', 'k_a ⊙ L_a: a flat disc, no sense of shape.', { ka: [1, 1, 1], kd: [0, 0, 0], ks: [0, 0, 0] }, [0.3, 0.3, 0.3]],
    ['diffuse', 'Diffuse term only', 'k_d ⊙ L_d · max(0, n·l): Lambert’s cosine law.', { ka: [0, 0, 0], kd: [0.8, 0.8, 0.8], ks: [0, 0, 0] }, [0, 0, 0]],
    ['specular', 'Specular term only', 'k_s ⊙ L_s · max(0, r·v)^α: the highlight alone.', { ka: [0, 0, 0], kd: [0, 0, 0], ks: [1, 1, 1], shininess: 32 }, [0, 0, 0]],
    ['phong', 'All three terms', 'I = ambient + diffuse + specular.', { ka: [1, 1, 1], kd: [0.7, 0.2, 0.2], ks: [0.6, 0.6, 0.6], shininess: 32 }, [0.1, 0.1, 0.1]],
  ].map(([id, title, text, material, ambient]) => ({
    id: `terms-${id}`, topic: 'Phong terms', title, text,
    scene: { name: title, camera: camera([0, 0, 4.5]), ambient, lights: [key], objects: [sphere(0, material)] },
  })),
  {
    id: 'shininess', topic: 'Specular', title: 'Shininess 1, 5, 20, 100, 500', text: 'The exponent α narrows the highlight.',
    scene: row('shininess 1 5 20 100 500', 'shininess', [1, 5, 20, 100, 500]), labels: rowLabels('α', [1, 5, 20, 100, 500]),
  },
  {
    id: 'ks', topic: 'Specular', title: 'k_s from 0.2 to 1', text: 'The specular coefficient scales the highlight’s strength.',
    scene: row('ks 0.2 to 1', 'ks', [0.2, 0.4, 0.6, 0.8, 1].map((k) => [k, k, k]), { shininess: 40 }), labels: rowLabels('k_s', [0.2, 0.4, 0.6, 0.8, 1]),
  },
  {
    id: 'blinn', topic: 'Specular', title: 'Phong vs Blinn–Phong',
    text: 'render.specular is scene-wide: below the frame, the same spheres under each model. Blinn–Phong’s half vector gives a wider highlight for the same α.',
    scene: { ...row('blinn', 'shininess', [10, 40, 160, 640, 2560]), render: { specular: 'blinn' } },
    labels: rowLabels('α', [10, 40, 160, 640, 2560]),
    variants: [
      { id: 'phong', label: 'Phong: k_s (r·v)^α', set: [[['render', 'specular'], 'phong']] },
      { id: 'blinn', label: 'Blinn–Phong: k_s (n·h)^α', set: [[['render', 'specular'], 'blinn']] },
    ],
  },
  {
    id: 'flat-smooth', topic: 'Shading', title: 'Flat, Gouraud, Phong',
    text: 'The same coarse sphere three ways: face normals, per-vertex lighting, per-fragment lighting.',
    scene: {
      name: 'flat gouraud phong', image: { width: 640, height: 256, background: [0.02, 0.02, 0.03] },
      camera: camera([0, 0, 8], [0, 0, 0], 26), lights: [{ type: 'point', position: [2, 3, 5] }],
      objects: ['flat', 'gouraud', 'phong'].map((shading, i) => ({
        mesh: { sphere: { radius: 1, segments: 12, rings: 8 } },
        material: { kd: [0.3, 0.6, 0.3], ks: [0.7, 0.7, 0.7], shininess: 50 },
        transform: { translate: [(i - 1) * 2.5, 0, 0] }, shading,
      })),
    },
    labels: ['flat', 'Gouraud', 'Phong'],
  },
  {
    id: 'shapes', topic: 'Shading', title: 'Cube, torus, plane',
    text: 'Each primitive mesh, flat-shaded cube beside a smooth torus.',
    scene: {
      name: 'shapes', camera: camera([0, 2.5, 6], [0, 0, 0]), lights: [{ type: 'point', position: [3, 4, 3] }, { type: 'directional', direction: [1, -0.5, -1], color: [0.3, 0.3, 0.3] }],
      objects: [
        { mesh: { cube: { size: 1.3 } }, material: { kd: [0.8, 0.5, 0.2] }, transform: { translate: [-1.4, 0, 0], rotate_deg: [0, 30, 0] }, shading: 'flat' },
        { mesh: { torus: { major: 0.8, minor: 0.3 } }, material: { kd: [0.2, 0.5, 0.8], ks: [0.8, 0.8, 0.8], shininess: 80 }, transform: { translate: [1.4, 0, 0], rotate_deg: [60, 0, 0] } },
        floor(),
      ],
    },
    labels: ['cube (flat)', 'torus (Phong)', null],
  },
  {
    id: 'sixteen', topic: 'Lights', title: 'Sixteen lights', text: 'The most a scene may have: sixteen coloured point lights in a ring.',
    scene: {
      name: 'sixteen lights', camera: camera([0, 3, 6]), ambient: [0, 0, 0],
      lights: Array.from({ length: 16 }, (_, i) => {
        const a = (i / 16) * 2 * Math.PI;
        const c = [0.5 + 0.5 * Math.cos(a), 0.5 + 0.5 * Math.cos(a + 2.1), 0.5 + 0.5 * Math.cos(a + 4.2)].map((v) => Math.round(v * 0.25 * 1000) / 1000);
        return { type: 'point', position: [Math.round(3 * Math.cos(a) * 1000) / 1000, 1.5, Math.round(3 * Math.sin(a) * 1000) / 1000], color: c };
      }),
      objects: [sphere(0, { kd: [0.9, 0.9, 0.9], ks: [0.5, 0.5, 0.5], shininess: 60 }), floor({ kd: [0.8, 0.8, 0.8], ks: [0, 0, 0] })],
    },
  },
  {
    id: 'msaa', topic: 'Shading', title: 'MSAA ×4', text: 'render.msaa 4: four samples per pixel smooth the silhouette edges.',
    scene: {
      name: 'msaa', camera: camera([0, 1.5, 4]), render: { msaa: 4 }, lights: [key],
      objects: [{ mesh: { cube: { size: 1.5 } }, material: { kd: [0.9, 0.9, 0.9] }, transform: { rotate_deg: [15, 40, 0] } }],
    },
  },
  // Maps (issue 3): drawn once the renderer has textures.
  {
    id: 'diffuse-map', topic: 'Maps', title: 'Diffuse map',
    text: 'A diffuse map multiplies k_d and k_a per fragment (builtin:checker).',
    scene: {
      name: 'diffuse map', camera: camera([0, 1.5, 4.5]), lights: [key],
      objects: [sphere(0, { kd: [1, 1, 1], diffuse_map: 'builtin:checker' }), floor({ kd: [1, 1, 1], ks: [0.1, 0.1, 0.1], diffuse_map: 'builtin:bricks' })],
    },
  },
  {
    id: 'bump-map', topic: 'Maps', title: 'Bump map',
    text: 'A height field (builtin:bricks-height) perturbs the normal; a low light shows the relief.',
    scene: {
      name: 'bump map', camera: camera([0, 2.5, 3], [0, 0, 0]), ambient: [0.05, 0.05, 0.05], lights: [{ type: 'point', position: [2.5, 0.8, -0.5] }],
      objects: [{ mesh: { plane: { size: [3, 3] } }, material: { kd: [0.85, 0.8, 0.75], ks: [0.3, 0.3, 0.3], shininess: 20, bump_map: 'builtin:bricks-height', bump_scale: 3 } }],
    },
  },
  {
    id: 'normal-map', topic: 'Maps', title: 'Normal map',
    text: 'A tangent-space normal map derived from the same height field (builtin:bricks-normal), with the colour map on top.',
    scene: {
      name: 'normal map', camera: camera([0, 2.5, 3], [0, 0, 0]), ambient: [0.05, 0.05, 0.05], lights: [{ type: 'point', position: [2.5, 0.8, -0.5] }],
      objects: [{ mesh: { plane: { size: [3, 3] } }, material: { kd: [1, 1, 1], ks: [0.3, 0.3, 0.3], shininess: 20, diffuse_map: 'builtin:bricks', normal_map: 'builtin:bricks-normal' } }],
    },
  },
  {
    id: 'reflection', topic: 'Maps', title: 'Reflection (environment)',
    text: 'k_r ⊙ E(R): a mirror-like sphere in an equirect sky, drawn as the background too.',
    scene: {
      name: 'reflection', camera: camera([0, 0.5, 4]), lights: [key],
      environment: { map: 'builtin:environment', projection: 'equirect', intensity: 1, background: true },
      objects: [sphere(0, { kd: [0.1, 0.1, 0.1], ks: [0.5, 0.5, 0.5], reflectivity: [0.8, 0.8, 0.8], shininess: 200 })],
    },
  },
  {
    id: 'sphere-map', topic: 'Maps', title: 'Sphere-map reflection',
    text: 'The same sky as a classic sphere map, in view space.',
    scene: {
      name: 'sphere map', camera: camera([0, 0.5, 4]), lights: [key],
      environment: { map: 'builtin:environment-sphere', projection: 'sphere', intensity: 1, background: false },
      objects: [{ mesh: { torus: { major: 0.9, minor: 0.4 } }, material: { kd: [0.1, 0.1, 0.1], reflectivity: [0.9, 0.9, 0.9] }, transform: { rotate_deg: [70, 0, 0] } }],
    },
  },
];

export const DEFAULT_EXAMPLE = 'point';
