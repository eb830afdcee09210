//! The CPU ground truth: every pixel ray-cast in f64 against the exact geometry (spheres, planes,
//! cubes and tori solved analytically, triangle meshes through a BVH) and lit by the normative
//! equation of [`lighting`], at every pixel, for every object, whatever its `shading` method —
//! flat and Gouraud are the approximations that get measured against this.
//!
//! Texture maps, reflections and the environment background are sampled through
//! `crate::texture` (the one statement of the sampling rules) with uv, tangent frames and λ from
//! [`maps`]; glTF assets are traced as the parts `crate::mesh::parts` resolves them into.
//!
//! The camera, clipping, culling and multisampling follow what the GPU renderer does, so that
//! the two images differ only by what the GPU approximates (tessellation, f32, interpolation).
//! See `docs/reference.md`.

mod bvh;
pub mod explain;
pub mod lighting;
pub mod maps;
mod objects;
mod roots;
mod shapes;

use crate::color::{srgb_encode, to_unorm8};
use crate::mesh::parts::{Geometry, Loaded, Part};
use crate::mesh::MeshData;
use crate::scene::{
    Encoding, Filter, Material, Mesh, Object, Projection, Scene, SceneError, Shading, TriangleMesh,
};
use crate::texture::{
    env_direction_to_uv, lod, sample, sample_level, Address, AssetLookup, ColorSpace, MipChain,
    NoAssets, TextureLimits, TextureSet,
};
use glam::{DMat3, DMat4, DVec3};
use lighting::{
    emitted, light_sum, local_terms, normalize_or, reflection_vector, shading_normal, Coefficients,
    LightSum, LightTerm, LocalTerms,
};
use rayon::prelude::*;
use std::sync::Arc;

/// Why the reference cannot render a (validated) scene.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    /// A texture or a glTF asset could not be loaded; each error names its JSON path.
    #[error("{}", .0.iter().map(|e| format!("{}: {}", e.path, e.message)).collect::<Vec<_>>().join("; "))]
    Assets(Vec<SceneError>),
    /// [`explain::explain`] was asked for a pixel the image does not have.
    #[error("pixel ({x}, {y}) is outside the {width}×{height} image")]
    OutsideImage {
        x: u32,
        y: u32,
        width: u32,
        height: u32,
    },
}

/// The 4× MSAA sample positions (the standard D3D/Vulkan/WebGPU pattern), as offsets from the
/// pixel's top-left corner in pixels, y growing downward.
pub const MSAA4_SAMPLE_POSITIONS: [[f64; 2]; 4] = [
    [0.375, 0.125],
    [0.875, 0.375],
    [0.125, 0.625],
    [0.625, 0.875],
];

/// Where the reference samples each pixel, as offsets from its top-left corner: the centre, or
/// with `render.msaa` 4 the [`MSAA4_SAMPLE_POSITIONS`].
pub fn sample_offsets(msaa: u32) -> &'static [[f64; 2]] {
    if msaa == 4 {
        &MSAA4_SAMPLE_POSITIONS
    } else {
        &[[0.5, 0.5]]
    }
}

/// The contract's resolve of a pixel's samples (linear RGB, each clamped to [0, 1]): their
/// average, as an sRGB or float target resolves; only the average is encoded. One sample is
/// itself.
pub fn resolve(samples: impl ExactSizeIterator<Item = [f64; 3]>) -> [f64; 3] {
    let count = samples.len().max(1) as f64;
    let mut sum = DVec3::ZERO;
    for rgb in samples {
        sum += DVec3::from(rgb).clamp(DVec3::ZERO, DVec3::ONE);
    }
    (sum / count).to_array()
}

/// A resolved linear pixel as the reference image's 8-bit RGB.
pub fn encode_pixel(linear: [f64; 3], encoding: Encoding) -> [u8; 3] {
    linear.map(|c| to_unorm8(encode_channel(c, encoding)))
}

/// The reference before encoding: per pixel (row-major, row 0 the top) the linear RGB of the
/// equation at the pixel centre, clamped to [0, 1], and the index (into `scene.objects`) of the
/// object seen there, `None` for the background. Multisampling is not applied here: only
/// [`render`] resolves 4× MSAA (the samples' clamped linear values averaged, then encoded).
#[derive(Clone, Debug, PartialEq)]
pub struct LinearImage {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<[f64; 3]>,
    pub ids: Vec<Option<u32>>,
}

impl LinearImage {
    pub fn rgb_at(&self, x: u32, y: u32) -> [f64; 3] {
        self.rgb[(y * self.width + x) as usize]
    }

    pub fn id_at(&self, x: u32, y: u32) -> Option<u32> {
        self.ids[(y * self.width + x) as usize]
    }

    /// Encodes and quantises, exactly as [`render`] does for a single-sampled scene.
    pub fn encode(&self, encoding: Encoding) -> image::RgbaImage {
        let mut out = image::RgbaImage::new(self.width, self.height);
        for (pixel, rgb) in out.pixels_mut().zip(&self.rgb) {
            let [r, g, b] = rgb.map(|c| to_unorm8(encode_channel(c, encoding)));
            *pixel = image::Rgba([r, g, b, 255]);
        }
        out
    }
}

/// A linear channel value to the output encoding, clamped to [0, 1] first (not yet quantised).
pub fn encode_channel(linear: f64, encoding: Encoding) -> f64 {
    let c = linear.clamp(0.0, 1.0);
    match encoding {
        Encoding::Srgb => srgb_encode(c),
        Encoding::Linear => c,
    }
}

/// How the reference treats each object's shading method.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Methods {
    /// The ground truth: the exact equation per fragment on the exact surface for every object,
    /// whatever its method; flat and Gouraud are the approximations measured against it.
    #[default]
    Exact,
    /// Each object as its method draws it, in f64: a flat or Gouraud object is traced as the
    /// same tessellated mesh the GPU draws (`crate::mesh::build`), flat with each triangle's
    /// face normal, Gouraud with the equation evaluated at the triangle's three vertices and
    /// interpolated by the hit's barycentric weights (which is the perspective-correct
    /// interpolation); Phong objects are exact. `"auto"` is resolved first, as the GPU does.
    /// The independent oracle for the GPU's flat and Gouraud shading.
    AsDrawn,
}

/// The reference with each object drawn by its own method ([`Methods::AsDrawn`]), as RGBA8.
pub fn render_as_drawn(scene: &Scene) -> Result<image::RgbaImage, ReferenceError> {
    let scene = &*crate::auto::resolved(scene);
    render_methods(
        scene,
        &NoAssets,
        &TextureLimits::default(),
        Methods::AsDrawn,
    )
}

/// Renders the ground truth as an RGBA8 image (alpha 255), resolving 4× MSAA when asked. Only
/// built-in and `data:` textures can be had (no uploaded assets); see [`render_with`].
pub fn render(scene: &Scene) -> Result<image::RgbaImage, ReferenceError> {
    render_with(scene, &NoAssets, &TextureLimits::default())
}

/// [`render`] with uploaded assets (`asset:ID` textures) and decode limits.
pub fn render_with(
    scene: &Scene,
    assets: &dyn AssetLookup,
    limits: &TextureLimits,
) -> Result<image::RgbaImage, ReferenceError> {
    render_methods(scene, assets, limits, Methods::Exact)
}

fn render_methods(
    scene: &Scene,
    assets: &dyn AssetLookup,
    limits: &TextureLimits,
    methods: Methods,
) -> Result<image::RgbaImage, ReferenceError> {
    let tracer = Tracer::new(scene, assets, limits, methods)?;
    let (width, height) = (scene.image.width, scene.image.height);
    let mut out = image::RgbaImage::new(width, height);
    if width == 0 || height == 0 {
        return Ok(out);
    }
    let encoding = scene.render.encoding;
    let offsets = sample_offsets(scene.render.msaa);
    out.par_chunks_mut(4 * width as usize)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, pixel) in row.chunks_exact_mut(4).enumerate() {
                let [r, g, b] = encode_pixel(tracer.pixel(x as u32, y as u32, offsets), encoding);
                pixel.copy_from_slice(&[r, g, b, 255]);
            }
        });
    Ok(out)
}

/// Renders the per-pixel linear values and object ids, sampled at pixel centres.
pub fn render_linear(scene: &Scene) -> Result<LinearImage, ReferenceError> {
    render_linear_with(scene, &NoAssets, &TextureLimits::default())
}

/// [`render_linear`] with uploaded assets and decode limits.
pub fn render_linear_with(
    scene: &Scene,
    assets: &dyn AssetLookup,
    limits: &TextureLimits,
) -> Result<LinearImage, ReferenceError> {
    render_linear_methods(scene, assets, limits, Methods::Exact, Traversal::Bvh)
}

/// How a ray finds the objects it may hit. Both give the same pixels bit for bit (see
/// `Tracer::intersect`); the brute-force loop is kept as the definition the BVH is tested
/// against (`tests/reference_objects.rs`).
#[doc(hidden)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Traversal {
    /// Through the object BVH: only the objects whose boxes the ray enters, nearest box first,
    /// until the next box starts beyond the nearest hit. What every render uses.
    #[default]
    Bvh,
    /// Every object, in the order of `scene.objects`.
    BruteForce,
}

/// [`render_linear`] (with [`Methods`] as given: `render_as_drawn`'s `"auto"` resolution is the
/// caller's) by either traversal, for the tests that compare them.
#[doc(hidden)]
pub fn render_linear_traversal(
    scene: &Scene,
    methods: Methods,
    traversal: Traversal,
) -> Result<LinearImage, ReferenceError> {
    render_linear_methods(
        scene,
        &NoAssets,
        &TextureLimits::default(),
        methods,
        traversal,
    )
}

/// [`render_linear`] by the brute-force loop over every object ([`Traversal::BruteForce`]).
#[doc(hidden)]
pub fn render_linear_brute_force(scene: &Scene) -> Result<LinearImage, ReferenceError> {
    render_linear_traversal(scene, Methods::Exact, Traversal::BruteForce)
}

fn render_linear_methods(
    scene: &Scene,
    assets: &dyn AssetLookup,
    limits: &TextureLimits,
    methods: Methods,
    traversal: Traversal,
) -> Result<LinearImage, ReferenceError> {
    let mut tracer = Tracer::new(scene, assets, limits, methods)?;
    tracer.traversal = traversal;
    let (width, height) = (scene.image.width, scene.image.height);
    let n = width as usize * height as usize;
    let mut rgb = vec![[0.0; 3]; n];
    let mut ids = vec![None; n];
    if n > 0 {
        rgb.par_chunks_mut(width as usize)
            .zip(ids.par_chunks_mut(width as usize))
            .enumerate()
            .for_each(|(y, (rgb_row, id_row))| {
                for (x, (rgb, id)) in rgb_row.iter_mut().zip(id_row).enumerate() {
                    (*rgb, *id) = tracer.sample(x as f64 + 0.5, y as f64 + 0.5);
                }
            });
    }
    Ok(LinearImage {
        width,
        height,
        rgb,
        ids,
    })
}

/// For each pixel of a `width × height` id image (as [`LinearImage::ids`]), whether it is away
/// from every silhouette: `true` when every pixel within `radius` (the (2r+1)² square around it,
/// clipped to the image) shows the same object (or the background) as it does. Tests compare the
/// GPU's tessellated meshes with the exact geometry only where this is true. If `ids` does not
/// hold `width × height` entries, nothing is marked away.
pub fn silhouette_mask(ids: &[Option<u32>], width: u32, height: u32, radius: u32) -> Vec<bool> {
    let (w, h) = (width as usize, height as usize);
    if ids.len() != w * h {
        return vec![false; ids.len()];
    }
    let r = radius as usize;
    let key = |id: Option<u32>| id.map_or(u64::MAX, u64::from);
    // Separable window min and max: a pixel is away iff its window's min equals its max.
    let mut row_min = vec![0u64; w * h];
    let mut row_max = vec![0u64; w * h];
    for y in 0..h {
        for x in 0..w {
            let (lo, hi) = (x.saturating_sub(r), (x + r).min(w - 1));
            let window = ids[y * w + lo..=y * w + hi].iter().map(|&id| key(id));
            row_min[y * w + x] = window.clone().min().unwrap_or(u64::MAX);
            row_max[y * w + x] = window.max().unwrap_or(0);
        }
    }
    let mut away = vec![false; w * h];
    for y in 0..h {
        let (lo, hi) = (y.saturating_sub(r), (y + r).min(h - 1));
        for x in 0..w {
            let min = (lo..=hi).map(|yy| row_min[yy * w + x]).min();
            let max = (lo..=hi).map(|yy| row_max[yy * w + x]).max();
            away[y * w + x] = min == max;
        }
    }
    away
}

/// The camera as rays: `look_at(eye, target, up)`, vertical field of view, aspect width/height.
/// A ray's direction has a forward component of exactly 1, so its parameter `t` *is* the
/// view-space depth that the near and far planes clip.
#[derive(Clone, Copy, Debug)]
pub struct PinholeCamera {
    pub eye: DVec3,
    pub forward: DVec3,
    /// Right and up, scaled to the image plane at depth 1: half the view's width and height.
    pub right: DVec3,
    pub up: DVec3,
    pub width: f64,
    pub height: f64,
}

impl PinholeCamera {
    /// A degenerate camera does not fail: `target == eye` looks down −Z, and an `up` parallel to
    /// the view direction is replaced by the world axis least parallel to it.
    pub fn new(camera: &crate::scene::Camera, width: u32, height: u32) -> Self {
        let eye = DVec3::from(camera.eye);
        let forward = normalize_or(DVec3::from(camera.target) - eye, -DVec3::Z);
        let up_hint = DVec3::from(camera.up);
        let fallback_up = if forward.x.abs() < 0.9 {
            DVec3::X
        } else {
            DVec3::Y
        };
        let right = normalize_or(
            forward.cross(up_hint),
            forward.cross(fallback_up).normalize(),
        );
        let up = right.cross(forward);
        let tan_half = (0.5 * camera.fov_y_deg.to_radians()).tan();
        let (w, h) = (f64::from(width.max(1)), f64::from(height.max(1)));
        Self {
            eye,
            forward,
            right: right * tan_half * (w / h),
            up: up * tan_half,
            width: w,
            height: h,
        }
    }

    /// The direction through image point (px, py) in pixels from the top-left corner (a pixel's
    /// centre is (x + 0.5, y + 0.5)).
    pub fn ray_through(&self, px: f64, py: f64) -> DVec3 {
        let ndc_x = 2.0 * px / self.width - 1.0;
        let ndc_y = 1.0 - 2.0 * py / self.height;
        self.forward + ndc_x * self.right + ndc_y * self.up
    }

    /// World to view space (x right, y up, z toward the viewer, who looks down −Z): the rotation
    /// whose rows are right, up and −forward. Sphere maps are looked up in this space.
    pub fn world_to_view(&self) -> DMat3 {
        let right = normalize_or(self.right, DVec3::X);
        let up = normalize_or(self.up, DVec3::Y);
        DMat3::from_cols(right, up, -self.forward).transpose()
    }
}

/// The scene's environment, ready to look up: E(R) = intensity · the map's level 0, bilinear,
/// repeat in u and clamped in v (equirect) or clamped in both (sphere).
struct EnvironmentLookup {
    chain: Arc<MipChain>,
    projection: Projection,
    intensity: f64,
    background: bool,
    world_to_view: DMat3,
}

impl EnvironmentLookup {
    /// intensity · E in world direction `r` (any length), linear RGB.
    fn radiance(&self, r: DVec3) -> DVec3 {
        let Some(level) = self.chain.levels.first() else {
            return DVec3::ZERO;
        };
        let uv = env_direction_to_uv(r.to_array(), self.projection, self.world_to_view);
        let address = match self.projection {
            Projection::Equirect => [Address::Repeat, Address::ClampToEdge],
            Projection::Sphere => [Address::ClampToEdge, Address::ClampToEdge],
        };
        let [red, green, blue, _] =
            sample_level(level, self.chain.space, Filter::Linear, address, uv);
        self.intensity * DVec3::new(red, green, blue)
    }
}

/// A material's maps, resolved: the chains to sample and how.
#[derive(Default)]
struct ObjectMaps {
    diffuse: Option<(Arc<MipChain>, Filter)>,
    /// The emission map, when k_e ≠ 0 (a map times zero emits nothing).
    emission: Option<(Arc<MipChain>, Filter)>,
    surface: SurfacePerturbation,
}

/// What perturbs the shading normal. A material with both maps uses the normal map, as the
/// GPU does (the scene warns).
#[derive(Default)]
enum SurfacePerturbation {
    #[default]
    None,
    Bump {
        chain: Arc<MipChain>,
        filter: Filter,
        scale: f64,
    },
    Normal {
        chain: Arc<MipChain>,
        filter: Filter,
        xy_scale: f64,
    },
}

impl ObjectMaps {
    fn of(material: &Material, normal_scale: f64, textures: &TextureSet) -> Self {
        let chain = |tex: &crate::scene::Texture, space| textures.get(tex, space).cloned();
        let diffuse = material
            .diffuse_map
            .as_ref()
            .and_then(|tex| chain(tex, ColorSpace::Srgb).map(|c| (c, tex.filter)));
        let normal = material.normal_map.as_ref().and_then(|tex| {
            chain(tex, ColorSpace::Linear).map(|c| SurfacePerturbation::Normal {
                chain: c,
                filter: tex.filter,
                xy_scale: normal_scale,
            })
        });
        let bump = || {
            material.bump_map.as_ref().and_then(|tex| {
                chain(tex, ColorSpace::Linear).map(|c| SurfacePerturbation::Bump {
                    chain: c,
                    filter: tex.filter,
                    scale: material.bump_scale,
                })
            })
        };
        let emission = material
            .emission_map
            .as_ref()
            .filter(|_| material.emission != [0.0; 3])
            .and_then(|tex| chain(tex, ColorSpace::Srgb).map(|c| (c, tex.filter)));
        Self {
            diffuse,
            emission,
            surface: normal.or_else(bump).unwrap_or_default(),
        }
    }

    fn any(&self) -> bool {
        self.diffuse.is_some()
            || self.emission.is_some()
            || !matches!(self.surface, SurfacePerturbation::None)
    }

    /// Whether λ is needed: only the diffuse and emission maps have mip levels to choose from
    /// (bump and normal maps are sampled at level 0).
    fn needs_lod(&self) -> bool {
        self.diffuse.is_some() || self.emission.is_some()
    }
}

/// λ of a chain for the uv steps to the neighbouring pixels.
fn chain_lod(chain: &MipChain, steps: [[f64; 2]; 2]) -> f64 {
    match chain.levels.first() {
        Some(level) => lod(steps[0], steps[1], level.width, level.height),
        None => 0.0,
    }
}

const REPEAT: [Address; 2] = [Address::Repeat, Address::Repeat];

enum ExactGeometry {
    Sphere { radius: f64 },
    Plane { size: [f64; 2] },
    Cube { size: f64 },
    Torus { major: f64, minor: f64 },
    Triangles(TriangleGeometry),
}

impl ExactGeometry {
    /// The object-space box that every hit lies in (up to rounding), `None` when there is none
    /// (a non-finite size; such an object is then tested for every ray).
    fn bounds(&self) -> Option<(DVec3, DVec3)> {
        let symmetric = |half: DVec3| (-half, half);
        let b = match self {
            ExactGeometry::Sphere { radius } => symmetric(DVec3::splat(radius.abs())),
            ExactGeometry::Plane { size } => {
                symmetric(0.5 * DVec3::new(size[0], 0.0, size[1]).abs())
            }
            ExactGeometry::Cube { size } => symmetric(DVec3::splat(0.5 * size.abs())),
            ExactGeometry::Torus { major, minor } => {
                let (outer, tube) = (major.abs() + minor.abs(), minor.abs());
                symmetric(DVec3::new(outer, tube, outer))
            }
            ExactGeometry::Triangles(mesh) => mesh.bvh.bounds()?,
        };
        (b.0.is_finite() && b.1.is_finite()).then_some(b)
    }
}

/// A triangle mesh: the BVH, and per vertex the uv, per corner (3 per triangle, in the order
/// the mesh lists them) the tangent (xyz, w) — what the GPU's vertex buffers hold.
struct TriangleGeometry {
    bvh: bvh::TriangleBvh,
    /// Object-space positions and normals per vertex (for Gouraud's per-vertex lighting).
    positions: Vec<DVec3>,
    normals: Vec<DVec3>,
    uvs: Vec<[f64; 2]>,
    corner_tangents: Vec<[f64; 4]>,
}

/// One part of an object (a primitive is one part; a glTF asset one per primitive), ready.
struct PreparedObject {
    /// The index of the object in `scene.objects`.
    id: u32,
    geometry: ExactGeometry,
    object_to_world: DMat4,
    world_to_object: DMat4,
    normal_matrix: DMat3,
    /// The camera's eye in object space (the same for every ray).
    eye: DVec3,
    material: Material,
    maps: ObjectMaps,
    /// How it is shaded: always Phong for [`Methods::Exact`]; flat and Gouraud objects are
    /// triangle meshes here.
    method: Shading,
}

/// The nearest accepted crossing so far, in the object's own space.
struct NearestHit {
    t: f64,
    object: usize,
    dir: DVec3,
    shading: DVec3,
    geometric: DVec3,
    mesh: Option<bvh::MeshHit>,
}

struct Tracer<'a> {
    scene: &'a Scene,
    camera: PinholeCamera,
    objects: Vec<PreparedObject>,
    /// Over `objects`' world-space boxes.
    bvh: objects::ObjectBvh,
    traversal: Traversal,
    environment: Option<EnvironmentLookup>,
}

impl<'a> Tracer<'a> {
    fn new(
        scene: &'a Scene,
        assets: &dyn AssetLookup,
        limits: &TextureLimits,
        methods: Methods,
    ) -> Result<Self, ReferenceError> {
        let Loaded {
            textures, parts, ..
        } = Loaded::new(scene, assets, limits).map_err(ReferenceError::Assets)?;
        let camera = PinholeCamera::new(&scene.camera, scene.image.width, scene.image.height);
        let mut objects = Vec::with_capacity(scene.objects.len());
        for (i, (object, parts)) in scene.objects.iter().zip(parts).enumerate() {
            let method = match methods {
                Methods::Exact => Shading::Phong,
                Methods::AsDrawn => scene.shading_of(object),
            };
            for part in parts {
                let prepared = prepare(object, part, i as u32, camera.eye, &textures, method);
                objects.extend(prepared);
            }
        }
        let boxes: Vec<_> = objects
            .iter()
            .map(|object| {
                objects::world_box(
                    object.geometry.bounds()?,
                    &object.object_to_world,
                    &object.world_to_object,
                    camera.eye,
                )
            })
            .collect();
        let bvh = objects::ObjectBvh::build(&boxes);
        let environment = scene.environment.as_ref().and_then(|env| {
            Some(EnvironmentLookup {
                chain: textures.get(&env.map, ColorSpace::Srgb)?.clone(),
                projection: env.projection,
                intensity: env.intensity,
                background: env.background,
                world_to_view: camera.world_to_view(),
            })
        });
        Ok(Self {
            scene,
            camera,
            objects,
            bvh,
            traversal: Traversal::Bvh,
            environment,
        })
    }

    /// Pixel (x, y) resolved from its samples at `offsets` (linear, clamped, not encoded).
    fn pixel(&self, x: u32, y: u32, offsets: &[[f64; 2]]) -> [f64; 3] {
        resolve(
            offsets
                .iter()
                .map(|[dx, dy]| self.sample(f64::from(x) + dx, f64::from(y) + dy).0),
        )
    }

    /// The clamped linear colour and object id seen through image point (px, py).
    fn sample(&self, px: f64, py: f64) -> ([f64; 3], Option<u32>) {
        let seen = self.sample_with(px, py, |_, _| {});
        (seen.clamped(), seen.id())
    }

    /// What is seen through image point (px, py), with every light's term at a surface point
    /// passed to `each` (see [`lighting::local_terms`]).
    fn sample_with(&self, px: f64, py: f64, each: impl FnMut(usize, &LightTerm)) -> Seen {
        match self.trace_with(px, py, each) {
            Some(surface) => Seen::Surface(surface),
            None => match &self.environment {
                Some(env) if env.background => {
                    let direction = self.camera.ray_through(px, py);
                    Seen::Environment {
                        direction,
                        radiance: env.radiance(direction),
                    }
                }
                _ => Seen::Background(DVec3::from(self.scene.image.background)),
            },
        }
    }

    /// The nearest accepted hit along the ray through image point (px, py), and the ray's
    /// world direction.
    ///
    /// The nearest is the one with the least `t`; of hits at exactly the same `t`, the last
    /// object in `objects` (the highest index). That is the rule of the brute-force loop over
    /// every object in order with `t ≤ t_max` accepted ([`Traversal::BruteForce`]), which the
    /// object BVH reproduces whatever order it visits the objects in, so both give the same
    /// pixels bit for bit.
    fn intersect(&self, px: f64, py: f64) -> Option<(NearestHit, DVec3)> {
        let dir = self.camera.ray_through(px, py);
        let (near, far) = (self.scene.camera.near, self.scene.camera.far);
        let mut best: Option<NearestHit> = None;
        let mut t_max = far;
        let mut visit = |index: usize| {
            if let Some(hit) = self.hit_object(index, dir, near, t_max) {
                // hit.t ≤ t_max: nearer, or as near and later in the list.
                let wins = best
                    .as_ref()
                    .is_none_or(|b| hit.t < b.t || (hit.t == b.t && index > b.object));
                if wins {
                    t_max = hit.t;
                    best = Some(hit);
                }
            }
            t_max
        };
        match self.traversal {
            Traversal::Bvh => self.bvh.visit(self.camera.eye, dir, near, far, &mut visit),
            Traversal::BruteForce => {
                for index in 0..self.objects.len() {
                    visit(index);
                }
            }
        }
        best.map(|hit| (hit, dir))
    }

    /// The nearest crossing of object `index` accepted along the world direction `dir` with
    /// `t` in `[near, t_max]`: clipped by view depth, back faces culled unless double-sided.
    fn hit_object(&self, index: usize, dir: DVec3, near: f64, t_max: f64) -> Option<NearestHit> {
        let object = &self.objects[index];
        let origin = object.eye;
        let d = object.world_to_object.transform_vector3(dir);
        let double_sided = object.material.double_sided;
        // Clip to [near, far] by view depth, and cull back faces (n·d > 0; the sign of n·d
        // is the same in object and world space, since n transforms by M⁻ᵀ and d by M).
        let accept =
            |t: f64, n: DVec3| t >= near && t <= t_max && (double_sided || n.dot(d) <= 0.0);
        let shape = |hit: Option<shapes::ShapeHit>| hit.map(|h| (h.t, h.normal, h.normal, None));
        let hit = match &object.geometry {
            ExactGeometry::Sphere { radius } => shape(shapes::sphere(origin, d, *radius, accept)),
            ExactGeometry::Plane { size } => shape(shapes::plane(origin, d, *size, accept)),
            ExactGeometry::Cube { size } => shape(shapes::cube(origin, d, *size, accept)),
            ExactGeometry::Torus { major, minor } => {
                shape(shapes::torus(origin, d, *major, *minor, accept))
            }
            ExactGeometry::Triangles(mesh) => mesh
                .bvh
                .intersect(origin, d, near, t_max, accept)
                .map(|h| (h.t, h.vertex_normal, h.face_normal, Some(h))),
        };
        hit.map(|(t, shading, geometric, mesh)| NearestHit {
            t,
            object: index,
            dir: d,
            shading,
            geometric,
            mesh,
        })
    }

    /// The colour at the surface seen through image point (px, py), if any: with its terms for
    /// an exactly shaded (Phong) point, whose colour is their sum.
    fn trace_with(&self, px: f64, py: f64, each: impl FnMut(usize, &LightTerm)) -> Option<Surface> {
        let (hit, dir) = self.intersect(px, py)?;
        let object = &self.objects[hit.object];
        let p = self.camera.eye + hit.t * dir;
        let v = normalize_or(self.camera.eye - p, -dir.normalize());
        let mut geometric = object.normal_matrix * hit.geometric;
        let mut shading = object.normal_matrix * hit.shading;
        let back_face = hit.geometric.dot(hit.dir) > 0.0;
        if back_face {
            // A back face that was let through (double-sided): turn it to the viewer.
            geometric = -geometric;
            shading = -shading;
        }
        if object.method == Shading::Flat {
            // The triangle's own plane: the face normal, toward the viewer as `geometric` is.
            shading = geometric;
        }
        let mut n = shading_normal(shading, geometric, v);
        let material = &object.material;
        if object.method == Shading::Gouraud {
            let colour = self.gouraud(object, &hit, px, py, n, back_face);
            return Some(Surface {
                id: object.id,
                colour,
                terms: None,
            });
        }
        let interpolated = n;
        let mut coefficients = Coefficients::of(material);
        let mut diffuse_texel = DVec3::ONE;
        let mut emission_texel = DVec3::ONE;
        if object.maps.any() {
            if let Some(surface) = surface_point(object, &hit) {
                let at = self.apply_maps(object, &hit, &surface, px, py, n, back_face);
                coefficients.ka *= at.diffuse;
                coefficients.kd *= at.diffuse;
                n = at.normal;
                diffuse_texel = at.diffuse;
                emission_texel = at.emission;
            }
        }
        let local = local_terms(self.scene, &coefficients, p, n, v, each);
        let emission = emitted(DVec3::from(material.emission), emission_texel);
        let mut colour = local.total() + emission;
        let kr = DVec3::from(material.reflectivity);
        let mut reflection = None;
        if let Some(env) = &self.environment {
            if kr != DVec3::ZERO {
                let r = reflection_vector(n, v);
                let radiance = env.radiance(r);
                let term = kr * radiance;
                colour += term;
                reflection = Some(ReflectionTerm {
                    kr,
                    r,
                    radiance,
                    term,
                });
            }
        }
        Some(Surface {
            id: object.id,
            colour,
            terms: Some(SurfaceTerms {
                object: object.id,
                t: hit.t,
                p,
                geometric_normal: normalize_or(geometric, interpolated),
                interpolated_normal: interpolated,
                n,
                v,
                back_face,
                coefficients,
                diffuse_texel,
                emission_texel,
                local,
                emission,
                reflection,
            }),
        })
    }

    /// Gouraud at a hit on a triangle mesh: the equation's light at each of the triangle's
    /// vertices (world position, vertex normal, the view vector from there; the reflection
    /// travels with the specular), interpolated by the hit's weights, then k_a, k_d and the
    /// diffuse map applied per fragment (the shader's split). A double-sided back face uses
    /// the flipped vertex normals.
    fn gouraud(
        &self,
        object: &PreparedObject,
        hit: &NearestHit,
        px: f64,
        py: f64,
        n: DVec3,
        back_face: bool,
    ) -> DVec3 {
        let (ExactGeometry::Triangles(mesh), Some(h)) = (&object.geometry, hit.mesh.as_ref())
        else {
            return DVec3::ZERO;
        };
        let material = &object.material;
        let coefficients = Coefficients::of(material);
        let kr = DVec3::from(material.reflectivity);
        let side = if back_face { -1.0 } else { 1.0 };
        let mut lit = LightSum::default();
        for (&i, &w) in h.vertices.iter().zip(&h.weights) {
            let (Some(&p), Some(&normal)) =
                (mesh.positions.get(i as usize), mesh.normals.get(i as usize))
            else {
                continue;
            };
            let p = object.object_to_world.transform_point3(p);
            let v = normalize_or(self.camera.eye - p, DVec3::Z);
            // No face normal exists at a vertex: a zero normal falls back to the view vector.
            let n = side * normalize_or(object.normal_matrix * normal, v);
            let mut vertex = light_sum(self.scene, &coefficients, p, n, v);
            if let Some(env) = self.environment.as_ref().filter(|_| kr != DVec3::ZERO) {
                vertex.specular += kr * env.radiance(reflection_vector(n, v));
            }
            lit.diffuse += w * vertex.diffuse;
            lit.specular += w * vertex.specular;
        }
        let (colour, emission_texel) = match surface_point(object, hit) {
            Some(surface) if object.maps.diffuse.is_some() || object.maps.emission.is_some() => {
                let at = self.apply_maps(object, hit, &surface, px, py, n, back_face);
                (at.diffuse, at.emission)
            }
            _ => (DVec3::ONE, DVec3::ONE),
        };
        colour * (coefficients.ka * DVec3::from(self.scene.ambient) + coefficients.kd * lit.diffuse)
            + lit.specular
            + emitted(DVec3::from(material.emission), emission_texel)
    }

    /// The diffuse map's colour (1 without one), the emission map's (1 without one) and the
    /// mapped shading normal (`n` without a bump or normal map, or where the tangent frame
    /// degenerates) at a hit through image point (px, py). `n` faces the viewer; a double-sided back face (`back_face`) is mapped with
    /// the outward frame and the result turned round (the glTF sample viewer's rule: T, B and N
    /// all flip), so both sides show the same relief.
    #[allow(clippy::too_many_arguments)]
    fn apply_maps(
        &self,
        object: &PreparedObject,
        hit: &NearestHit,
        surface: &maps::SurfacePoint,
        px: f64,
        py: f64,
        n: DVec3,
        back_face: bool,
    ) -> MapsAt {
        let maps = &object.maps;
        let uv = surface.uv;
        let steps = if maps.needs_lod() {
            let p = object.eye + hit.t * hit.dir;
            let step = |qx: f64, qy: f64| {
                let neighbour = object
                    .world_to_object
                    .transform_vector3(self.camera.ray_through(qx, qy));
                maps::uv_step(object.eye, neighbour, p, hit.geometric, surface)
            };
            [step(px + 1.0, py), step(px, py + 1.0)]
        } else {
            [[0.0; 2]; 2]
        };
        let texel = |map: &Option<(Arc<MipChain>, Filter)>| match map {
            Some((chain, filter)) => {
                let [r, g, b, _] = sample(chain, *filter, REPEAT, uv, chain_lod(chain, steps));
                DVec3::new(r, g, b)
            }
            None => DVec3::ONE,
        };
        let colour = texel(&maps.diffuse);
        let emission = texel(&maps.emission);
        let at = |normal| MapsAt {
            diffuse: colour,
            emission,
            normal,
        };
        if matches!(maps.surface, SurfacePerturbation::None) {
            return at(n);
        }
        let side = if back_face { -1.0 } else { 1.0 };
        let outward = side * n;
        let tangent = object.object_to_world.transform_vector3(surface.tangent);
        let up = object.object_to_world.transform_vector3(surface.up);
        let Some(frame) = maps::tangent_frame(outward, tangent, up) else {
            return at(n);
        };
        let mapped = match &maps.surface {
            SurfacePerturbation::None => outward,
            SurfacePerturbation::Bump {
                chain,
                filter,
                scale,
            } => maps::bump_normal(&frame, maps::bump_gradient(chain, *filter, uv), *scale),
            SurfacePerturbation::Normal {
                chain,
                filter,
                xy_scale,
            } => {
                // Level 0, like the bump map, so that a normal map derived from a height field
                // lights exactly like the height field (a mip of normals is not the
                // derivative of a mip of heights).
                let [r, g, b, _] = sample(chain, *filter, REPEAT, uv, 0.0);
                maps::normal_map_normal(&frame, [r, g, b], *xy_scale)
            }
        };
        at(side * mapped)
    }
}

/// What the maps give at one surface point.
struct MapsAt {
    /// The diffuse map's colour (multiplies k_a and k_d), 1 without one.
    diffuse: DVec3,
    /// The emission map's colour (multiplies k_e), 1 without one.
    emission: DVec3,
    /// The shading normal, perturbed by a bump or normal map.
    normal: DVec3,
}

/// What one sample sees: a surface, the environment (as the background) or the background colour.
// A surface's terms are most of a sample (496 bytes against 48): it lives on the stack for one
// sample at a time and is never stored in bulk, and boxing it would allocate for every pixel.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Seen {
    Surface(Surface),
    /// The environment map seen along `direction` (the ray's, unnormalised): intensity · E.
    Environment {
        direction: DVec3,
        radiance: DVec3,
    },
    /// `image.background`.
    Background(DVec3),
}

impl Seen {
    /// The sample's linear colour before the clamp.
    pub fn colour(&self) -> DVec3 {
        match self {
            Seen::Surface(surface) => surface.colour,
            Seen::Environment { radiance, .. } => *radiance,
            Seen::Background(colour) => *colour,
        }
    }

    /// The colour clamped to [0, 1]: the sample's value in the image before the resolve.
    pub fn clamped(&self) -> [f64; 3] {
        self.colour().to_array().map(|c| c.clamp(0.0, 1.0))
    }

    /// The index (into `scene.objects`) of the object seen, `None` for the background.
    pub fn id(&self) -> Option<u32> {
        match self {
            Seen::Surface(surface) => Some(surface.id),
            _ => None,
        }
    }
}

/// A surface point's colour (linear, unclamped) and, where the exact equation shaded it (every
/// object of the ground truth), the terms it is the sum of.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    pub id: u32,
    pub colour: DVec3,
    /// `None` for a Gouraud object drawn as such ([`Methods::AsDrawn`]).
    pub terms: Option<SurfaceTerms>,
}

/// Everything the equation used and gave at one surface point. The colour is
/// `local.total() + emission (+ reflection.term)`, in that order.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceTerms {
    /// The index of the object in `scene.objects`.
    pub object: u32,
    /// The ray's parameter at the hit, which is the view depth (the ray's forward component is 1).
    pub t: f64,
    /// The world position.
    pub p: DVec3,
    /// The surface's own (face) normal, unit, turned to the viewer.
    pub geometric_normal: DVec3,
    /// The shading normal before any bump or normal map (the exact surface normal, or a mesh's
    /// interpolated vertex normal), unit.
    pub interpolated_normal: DVec3,
    /// The normal the equation used: [`Self::interpolated_normal`] perturbed by the maps.
    pub n: DVec3,
    /// The unit view vector (surface → eye).
    pub v: DVec3,
    /// A double-sided object's back face (its normals were turned round).
    pub back_face: bool,
    /// k_a, k_d (times the diffuse map's colour), k_s and α.
    pub coefficients: Coefficients,
    /// The diffuse map's colour there (1 without one).
    pub diffuse_texel: DVec3,
    /// The emission map's colour there (1 without one).
    pub emission_texel: DVec3,
    pub local: LocalTerms,
    /// k_e ⊙ M_e.
    pub emission: DVec3,
    /// k_r ⊙ E(R), with an environment and a reflectivity.
    pub reflection: Option<ReflectionTerm>,
}

/// The reflection term k_r ⊙ E(R).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReflectionTerm {
    pub kr: DVec3,
    /// R = 2(n·v)n − v.
    pub r: DVec3,
    /// intensity · E(R).
    pub radiance: DVec3,
    pub term: DVec3,
}

/// The hit's uv parametrisation (object space); `None` for a triangle whose attributes are
/// missing (which the preparation never leaves).
fn surface_point(object: &PreparedObject, hit: &NearestHit) -> Option<maps::SurfacePoint> {
    let p = object.eye + hit.t * hit.dir;
    Some(match &object.geometry {
        ExactGeometry::Sphere { radius } => maps::sphere(p, *radius),
        ExactGeometry::Plane { size } => maps::plane(p, *size),
        ExactGeometry::Cube { size } => maps::cube(p, hit.geometric, *size),
        ExactGeometry::Torus { major, minor } => maps::torus(p, *major, *minor),
        ExactGeometry::Triangles(mesh) => {
            let h = hit.mesh.as_ref()?;
            let uv = |i: u32| mesh.uvs.get(i as usize).copied().unwrap_or([0.0; 2]);
            let corner = |k: usize| {
                mesh.corner_tangents
                    .get(3 * h.triangle as usize + k)
                    .copied()
                    .unwrap_or([1.0, 0.0, 0.0, 1.0])
            };
            maps::triangle(
                h.vertices.map(uv),
                [corner(0), corner(1), corner(2)],
                h.weights,
                h.edges,
                h.vertex_normal,
            )
        }
    })
}

/// An object's part ready to trace, or `None` if it can never be seen (a singular transform:
/// a zero scale flattens it to nothing; or a mesh with no valid triangle).
fn prepare(
    object: &Object,
    part: Part,
    id: u32,
    eye: DVec3,
    textures: &TextureSet,
    method: Shading,
) -> Option<PreparedObject> {
    let object_to_world = object.transform.matrix();
    let det = DMat3::from_mat4(object_to_world).determinant();
    if !det.is_finite() || det.abs() < 1e-300 {
        return None;
    }
    let world_to_object = object_to_world.inverse();
    if !world_to_object.is_finite() {
        return None;
    }
    let geometry = match &part.geometry {
        // Flat and Gouraud as drawn: the very triangles the GPU draws.
        Geometry::Primitive { mesh, .. } if method != Shading::Phong => {
            ExactGeometry::Triangles(imported_geometry(&crate::mesh::build(mesh).ok()?)?)
        }
        Geometry::Primitive { mesh, .. } => match mesh {
            Mesh::Sphere { radius, .. } => ExactGeometry::Sphere { radius: *radius },
            Mesh::Plane { size, .. } => ExactGeometry::Plane { size: *size },
            Mesh::Cube { size } => ExactGeometry::Cube { size: *size },
            Mesh::Torus { major, minor, .. } => ExactGeometry::Torus {
                major: *major,
                minor: *minor,
            },
            Mesh::Triangles(mesh) => ExactGeometry::Triangles(triangle_geometry(mesh)?),
            Mesh::Gltf(_) => return None, // resolved into imported parts
        },
        Geometry::Imported { data, .. } => ExactGeometry::Triangles(imported_geometry(data)?),
    };
    let maps = ObjectMaps::of(&part.material, part.normal_scale, textures);
    Some(PreparedObject {
        id,
        geometry,
        object_to_world,
        world_to_object,
        normal_matrix: object.transform.normal_matrix(),
        eye: world_to_object.transform_point3(eye),
        material: part.material,
        maps,
        method,
    })
}

/// An imported (glTF) primitive: its vertex buffers as the GPU draws them (f32 positions,
/// normals, uvs and MikkTSpace tangents, already split at mirrored seams).
fn imported_geometry(data: &MeshData) -> Option<TriangleGeometry> {
    let f64s = |p: &[f32; 3]| DVec3::from(p.map(f64::from));
    let positions: Vec<DVec3> = data.positions.iter().map(f64s).collect();
    let triangles: Vec<[u32; 3]> = data
        .indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .collect();
    let normals: Vec<DVec3> = data.normals.iter().map(f64s).collect();
    let uvs: Vec<[f64; 2]> = if data.uvs.len() == positions.len() {
        data.uvs.iter().map(|uv| uv.map(f64::from)).collect()
    } else {
        vec![[0.0; 2]; positions.len()]
    };
    let fallback = [1.0, 0.0, 0.0, 1.0];
    let corner_tangents = triangles
        .iter()
        .flat_map(|t| {
            t.map(|i| {
                data.tangents
                    .get(i as usize)
                    .map_or(fallback, |tan| tan.map(f64::from))
            })
        })
        .collect();
    let bvh = bvh::TriangleBvh::build(&positions, &triangles, normals.clone());
    (bvh.triangle_count() > 0).then_some(TriangleGeometry {
        bvh,
        positions,
        normals,
        uvs,
        corner_tangents,
    })
}

fn triangle_geometry(mesh: &TriangleMesh) -> Option<TriangleGeometry> {
    let positions: Vec<DVec3> = mesh.positions.iter().map(|&p| DVec3::from(p)).collect();
    let triangles: Vec<[u32; 3]> = match &mesh.indices {
        Some(indices) => indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect(),
        None => (0..positions.len() as u32 / 3)
            .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
            .collect(),
    };
    let normals: Vec<DVec3> = match &mesh.normals {
        Some(normals) if normals.len() == positions.len() => {
            normals.iter().map(|&n| DVec3::from(n)).collect()
        }
        // Area-weighted, by the one function the GPU's meshes use too (in f32: the normals are
        // a property of the mesh the user gave, and 1e-7 of them is far below 8 bits). Only
        // triangles with every index in range take part, so that it cannot index out of bounds.
        _ => {
            let in_range = |i: u32| (i as usize) < positions.len();
            let indices: Vec<u32> = triangles
                .iter()
                .filter(|t| t.iter().all(|&i| in_range(i)))
                .flatten()
                .copied()
                .collect();
            let positions_f32: Vec<[f32; 3]> =
                mesh.positions.iter().map(|p| p.map(|x| x as f32)).collect();
            crate::mesh::vertex_normals(&positions_f32, &indices)
                .into_iter()
                .map(|n| DVec3::from(n.map(f64::from)))
                .collect()
        }
    };
    let uvs: Vec<[f64; 2]> = match &mesh.uvs {
        Some(uvs) if uvs.len() == positions.len() => uvs.clone(),
        _ => vec![[0.0; 2]; positions.len()],
    };
    let corner_tangents = corner_tangents(mesh, &normals, &triangles);
    let bvh = bvh::TriangleBvh::build(&positions, &triangles, normals.clone());
    (bvh.triangle_count() > 0).then_some(TriangleGeometry {
        bvh,
        positions,
        normals,
        uvs,
        corner_tangents,
    })
}

/// The tangent (xyz, w) of each triangle corner, from the one definition the GPU's meshes use
/// (`crate::mesh::triangles`: MikkTSpace when the mesh has uvs, else UV gradients; in f32 as
/// they are), with only in-range triangles taking part.
fn corner_tangents(
    mesh: &TriangleMesh,
    normals: &[DVec3],
    triangles: &[[u32; 3]],
) -> Vec<[f64; 4]> {
    let n = mesh.positions.len();
    let in_range = |t: &[u32; 3]| t.iter().all(|&i| (i as usize) < n);
    let indices: Vec<u32> = triangles
        .iter()
        .filter(|t| in_range(t))
        .flatten()
        .copied()
        .collect();
    let f32s = |v: &[f64; 3]| v.map(|x| x as f32);
    let positions: Vec<[f32; 3]> = mesh.positions.iter().map(f32s).collect();
    let normals: Vec<[f32; 3]> = normals.iter().map(|v| f32s(&v.to_array())).collect();
    let uvs: Vec<[f32; 2]> = match &mesh.uvs {
        Some(uvs) if uvs.len() == n => uvs.iter().map(|p| p.map(|x| x as f32)).collect(),
        _ => vec![[0.0; 2]; n],
    };
    let fallback = [1.0, 0.0, 0.0, 1.0];
    if mesh.uvs.is_some() {
        // Per corner already, in the mesh's own triangle order (out-of-range ones get a
        // fallback frame), exactly what `crate::mesh::triangles` assigns.
        let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
        let corners = crate::mesh::tangents::mikktspace(&positions, &normals, &uvs, &flat);
        return (0..flat.len())
            .map(|k| corners.get(k).map_or(fallback, |t| t.map(f64::from)))
            .collect();
    }
    let per_vertex = crate::mesh::uv_tangents(&positions, &normals, &uvs, &indices);
    triangles
        .iter()
        .flat_map(|t| {
            let ok = in_range(t);
            t.map(|i| match per_vertex.get(i as usize) {
                Some(tan) if ok => tan.map(f64::from),
                _ => fallback,
            })
        })
        .collect()
}
