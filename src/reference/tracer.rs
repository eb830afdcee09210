//! The tracer: a scene's prepared objects under the object BVH, a ray per image point, the
//! nearest accepted hit (clipped, culled), and the colour there — the exact equation with its
//! terms, Gouraud as drawn, the maps and the environment's reflection — or the background.

use super::camera::PinholeCamera;
use super::lighting::{
    emitted, light_sum, local_terms, normalize_or, reflection_vector, shading_normal, Coefficients,
    LightSum, LightTerm,
};
use super::lookup::{chain_lod, EnvironmentLookup, SurfacePerturbation, REPEAT};
use super::pixels::resolve;
use super::prepare::{prepare, ExactGeometry, PreparedObject};
use super::seen::{ReflectionTerm, Seen, Surface, SurfaceTerms};
use super::{bvh, maps, objects, shapes, Methods, ReferenceError, Traversal};
use crate::mesh::parts::Loaded;
use crate::scene::{Filter, Scene, Shading};
use crate::texture::{sample, AssetLookup, ColorSpace, MipChain, TextureLimits};
use glam::DVec3;
use std::sync::Arc;

/// The nearest accepted crossing so far, in the object's own space.
pub(super) struct NearestHit {
    pub(super) t: f64,
    pub(super) object: usize,
    pub(super) dir: DVec3,
    pub(super) shading: DVec3,
    pub(super) geometric: DVec3,
    pub(super) mesh: Option<bvh::MeshHit>,
}

pub(super) struct Tracer<'a> {
    pub(super) scene: &'a Scene,
    pub(super) camera: PinholeCamera,
    pub(super) objects: Vec<PreparedObject>,
    /// Over `objects`' world-space boxes.
    pub(super) bvh: objects::ObjectBvh,
    pub(super) traversal: Traversal,
    pub(super) environment: Option<EnvironmentLookup>,
}

impl<'a> Tracer<'a> {
    pub(super) fn new(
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
    pub(super) fn pixel(&self, x: u32, y: u32, offsets: &[[f64; 2]]) -> [f64; 3] {
        resolve(
            offsets
                .iter()
                .map(|[dx, dy]| self.sample(f64::from(x) + dx, f64::from(y) + dy).0),
        )
    }

    /// The clamped linear colour and object id seen through image point (px, py).
    pub(super) fn sample(&self, px: f64, py: f64) -> ([f64; 3], Option<u32>) {
        let seen = self.sample_with(px, py, |_, _| {});
        (seen.clamped(), seen.id())
    }

    /// What is seen through image point (px, py), with every light's term at a surface point
    /// passed to `each` (see [`lighting::local_terms`]).
    pub(super) fn sample_with(
        &self,
        px: f64,
        py: f64,
        each: impl FnMut(usize, &LightTerm),
    ) -> Seen {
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
pub(super) struct MapsAt {
    /// The diffuse map's colour (multiplies k_a and k_d), 1 without one.
    pub(super) diffuse: DVec3,
    /// The emission map's colour (multiplies k_e), 1 without one.
    pub(super) emission: DVec3,
    /// The shading normal, perturbed by a bump or normal map.
    pub(super) normal: DVec3,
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
