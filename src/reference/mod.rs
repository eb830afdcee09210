//! The CPU ground truth: every pixel ray-cast in f64 against the exact geometry (spheres, planes,
//! cubes and tori solved analytically, triangle meshes through a BVH) and lit by the normative
//! equation of [`lighting`], at every pixel, for every object, whatever its `shading` method —
//! flat and Gouraud are the approximations that get measured against this.
//!
//! The camera, clipping, culling and multisampling follow what the GPU renderer does, so that
//! the two images differ only by what the GPU approximates (tessellation, f32, interpolation).
//! See `docs/reference.md`.

mod bvh;
pub mod lighting;
mod roots;
mod shapes;

use crate::color::{srgb_encode, to_unorm8};
use crate::scene::{Encoding, Material, Mesh, Object, Scene, TriangleMesh};
use glam::{DMat3, DMat4, DVec3};
use lighting::{normalize_or, shade, shading_normal};
use rayon::prelude::*;

/// What the reference cannot render (yet); everything else in a validated scene renders.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ReferenceError {
    #[error("the reference renderer does not support {0} yet")]
    Unsupported(String),
}

/// The 4× MSAA sample positions (the standard D3D/Vulkan/WebGPU pattern), as offsets from the
/// pixel's top-left corner in pixels, y growing downward.
pub const MSAA4_SAMPLE_POSITIONS: [[f64; 2]; 4] = [
    [0.375, 0.125],
    [0.875, 0.375],
    [0.125, 0.625],
    [0.625, 0.875],
];

/// The reference before encoding: per pixel (row-major, row 0 the top) the linear RGB of the
/// equation at the pixel centre, clamped to [0, 1], and the index (into `scene.objects`) of the
/// object seen there, `None` for the background. Multisampling is not applied here: it is a
/// resolve of *encoded* samples, which only [`render`] does.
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

/// Renders the ground truth as an RGBA8 image (alpha 255), resolving 4× MSAA when asked.
pub fn render(scene: &Scene) -> Result<image::RgbaImage, ReferenceError> {
    if scene.render.msaa != 4 {
        return Ok(render_linear(scene)?.encode(scene.render.encoding));
    }
    let tracer = Tracer::new(scene)?;
    let (width, height) = (scene.image.width, scene.image.height);
    let mut out = image::RgbaImage::new(width, height);
    if width == 0 || height == 0 {
        return Ok(out);
    }
    let encoding = scene.render.encoding;
    out.par_chunks_mut(4 * width as usize)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, pixel) in row.chunks_exact_mut(4).enumerate() {
                // The GPU resolves the 8-bit target, which holds encoded values: average those.
                let mut sum = DVec3::ZERO;
                for [dx, dy] in MSAA4_SAMPLE_POSITIONS {
                    let (rgb, _) = tracer.sample(x as f64 + dx, y as f64 + dy);
                    sum += DVec3::from(rgb.map(|c| encode_channel(c, encoding)));
                }
                let mean = sum / 4.0;
                pixel.copy_from_slice(&[
                    to_unorm8(mean.x),
                    to_unorm8(mean.y),
                    to_unorm8(mean.z),
                    255,
                ]);
            }
        });
    Ok(out)
}

/// Renders the per-pixel linear values and object ids, sampled at pixel centres.
pub fn render_linear(scene: &Scene) -> Result<LinearImage, ReferenceError> {
    let tracer = Tracer::new(scene)?;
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

/// Whether the reference can render this scene: it has no reflection term or texture maps yet.
pub fn check_supported(scene: &Scene) -> Result<(), ReferenceError> {
    if let Some(env) = &scene.environment {
        if env.background {
            return Err(ReferenceError::Unsupported(
                "environment maps (`environment.background`: true)".into(),
            ));
        }
    }
    for (i, object) in scene.objects.iter().enumerate() {
        let m = scene.material_of(object);
        if scene.environment.is_some() && m.reflectivity.iter().any(|&k| k != 0.0) {
            return Err(ReferenceError::Unsupported(format!(
                "reflections (objects[{i}]'s material has a non-zero `reflectivity` and the scene \
                 has an `environment`)"
            )));
        }
        for (field, map) in [
            ("diffuse_map", &m.diffuse_map),
            ("bump_map", &m.bump_map),
            ("normal_map", &m.normal_map),
        ] {
            if map.is_some() {
                return Err(ReferenceError::Unsupported(format!(
                    "texture maps (objects[{i}]'s material has a `{field}`)"
                )));
            }
        }
        if let Mesh::Gltf(_) = object.mesh {
            return Err(ReferenceError::Unsupported(format!(
                "glTF meshes (objects[{i}].mesh.gltf)"
            )));
        }
    }
    Ok(())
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
}

enum Geometry {
    Sphere { radius: f64 },
    Plane { size: [f64; 2] },
    Cube { size: f64 },
    Torus { major: f64, minor: f64 },
    Triangles(bvh::TriangleBvh),
}

struct PreparedObject<'a> {
    id: u32,
    geometry: Geometry,
    world_to_object: DMat4,
    normal_matrix: DMat3,
    /// The camera's eye in object space (the same for every ray).
    eye: DVec3,
    material: &'a Material,
}

/// The nearest accepted crossing so far, in the object's own space.
struct Candidate {
    t: f64,
    object: usize,
    dir: DVec3,
    shading: DVec3,
    geometric: DVec3,
}

struct Tracer<'a> {
    scene: &'a Scene,
    camera: PinholeCamera,
    objects: Vec<PreparedObject<'a>>,
}

impl<'a> Tracer<'a> {
    fn new(scene: &'a Scene) -> Result<Self, ReferenceError> {
        check_supported(scene)?;
        let camera = PinholeCamera::new(&scene.camera, scene.image.width, scene.image.height);
        let mut objects = Vec::with_capacity(scene.objects.len());
        for (i, object) in scene.objects.iter().enumerate() {
            if let Some(prepared) = prepare(scene, object, i as u32, camera.eye) {
                objects.push(prepared);
            }
        }
        Ok(Self {
            scene,
            camera,
            objects,
        })
    }

    /// The clamped linear colour and object id seen through image point (px, py).
    fn sample(&self, px: f64, py: f64) -> ([f64; 3], Option<u32>) {
        let dir = self.camera.ray_through(px, py);
        match self.trace(dir) {
            Some((id, colour)) => (colour.to_array().map(|c| c.clamp(0.0, 1.0)), Some(id)),
            None => (self.scene.image.background.map(|c| c.clamp(0.0, 1.0)), None),
        }
    }

    fn trace(&self, dir: DVec3) -> Option<(u32, DVec3)> {
        let near = self.scene.camera.near;
        let mut best: Option<Candidate> = None;
        let mut t_max = self.scene.camera.far;
        for (index, object) in self.objects.iter().enumerate() {
            let origin = object.eye;
            let d = object.world_to_object.transform_vector3(dir);
            let double_sided = object.material.double_sided;
            // Clip to [near, far] by view depth, and cull back faces (n·d > 0; the sign of n·d
            // is the same in object and world space, since n transforms by M⁻ᵀ and d by M).
            let accept =
                |t: f64, n: DVec3| t >= near && t <= t_max && (double_sided || n.dot(d) <= 0.0);
            let shape = |hit: Option<shapes::ShapeHit>| hit.map(|h| (h.t, h.normal, h.normal));
            let hit = match &object.geometry {
                Geometry::Sphere { radius } => shape(shapes::sphere(origin, d, *radius, accept)),
                Geometry::Plane { size } => shape(shapes::plane(origin, d, *size, accept)),
                Geometry::Cube { size } => shape(shapes::cube(origin, d, *size, accept)),
                Geometry::Torus { major, minor } => {
                    shape(shapes::torus(origin, d, *major, *minor, accept))
                }
                Geometry::Triangles(mesh) => mesh
                    .intersect(origin, d, near, t_max, accept)
                    .map(|h| (h.t, h.vertex_normal, h.face_normal)),
            };
            if let Some((t, shading, geometric)) = hit {
                t_max = t;
                best = Some(Candidate {
                    t,
                    object: index,
                    dir: d,
                    shading,
                    geometric,
                });
            }
        }
        let hit = best?;
        let object = &self.objects[hit.object];
        let p = self.camera.eye + hit.t * dir;
        let v = normalize_or(self.camera.eye - p, -dir.normalize());
        let mut geometric = object.normal_matrix * hit.geometric;
        let mut shading = object.normal_matrix * hit.shading;
        if hit.geometric.dot(hit.dir) > 0.0 {
            // A back face that was let through (double-sided): turn it to the viewer.
            geometric = -geometric;
            shading = -shading;
        }
        let n = shading_normal(shading, geometric, v);
        Some((object.id, shade(self.scene, object.material, p, n, v)))
    }
}

/// The object ready to trace, or `None` if it can never be seen (a singular transform: a zero
/// scale flattens it to nothing; or a mesh with no valid triangle).
fn prepare<'a>(
    scene: &'a Scene,
    object: &'a Object,
    id: u32,
    eye: DVec3,
) -> Option<PreparedObject<'a>> {
    let object_to_world = object.transform.matrix();
    let det = DMat3::from_mat4(object_to_world).determinant();
    if !det.is_finite() || det.abs() < 1e-300 {
        return None;
    }
    let world_to_object = object_to_world.inverse();
    if !world_to_object.is_finite() {
        return None;
    }
    let geometry = match &object.mesh {
        Mesh::Sphere { radius, .. } => Geometry::Sphere { radius: *radius },
        Mesh::Plane { size, .. } => Geometry::Plane { size: *size },
        Mesh::Cube { size } => Geometry::Cube { size: *size },
        Mesh::Torus { major, minor, .. } => Geometry::Torus {
            major: *major,
            minor: *minor,
        },
        Mesh::Triangles(mesh) => Geometry::Triangles(triangle_bvh(mesh)?),
        Mesh::Gltf(_) => return None, // rejected by check_supported
    };
    Some(PreparedObject {
        id,
        geometry,
        world_to_object,
        normal_matrix: object.transform.normal_matrix(),
        eye: world_to_object.transform_point3(eye),
        material: scene.material_of(object),
    })
}

fn triangle_bvh(mesh: &TriangleMesh) -> Option<bvh::TriangleBvh> {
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
    let normals = match &mesh.normals {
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
    let bvh = bvh::TriangleBvh::build(&positions, &triangles, normals);
    (bvh.triangle_count() > 0).then_some(bvh)
}
