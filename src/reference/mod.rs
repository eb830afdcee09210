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
//!
//! The files: this one (the entry points), `pixels.rs` (sampling, resolve, encoding, the
//! silhouette mask), `camera.rs`, `lookup.rs` (environment and map lookups), `prepare.rs`
//! (objects into what is traced), `tracer.rs` (rays, hits, colour), `seen.rs` (what a sample
//! sees), and below them `lighting.rs` (the equation), `maps.rs`, `shapes.rs`, `bvh.rs`,
//! `objects.rs`, `roots.rs`, `explain.rs`.

mod bvh;
mod camera;
pub mod explain;
pub mod lighting;
mod lookup;
pub mod maps;
mod objects;
mod pixels;
mod prepare;
mod roots;
mod seen;
mod shapes;
mod tracer;

pub use camera::PinholeCamera;
pub use pixels::{
    encode_channel, encode_pixel, resolve, sample_offsets, silhouette_mask, LinearImage,
    MSAA4_SAMPLE_POSITIONS,
};
pub use seen::{ReflectionTerm, Seen, Surface, SurfaceTerms};

use crate::scene::{Scene, SceneError};
use crate::texture::{AssetLookup, NoAssets, TextureLimits};
use rayon::prelude::*;
use tracer::Tracer;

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
/// against (`tests/it/reference_objects.rs`).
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
