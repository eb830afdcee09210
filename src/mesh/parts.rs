//! What each object of a scene draws: its parts. A primitive mesh is one part with the
//! object's material; a glTF asset is one part per primitive, each with the material the
//! asset gives it (baseColorFactor → k_d, baseColorTexture → the diffuse map, normalTexture
//! and its scale → the normal map, emissiveFactor × emissiveStrength → k_e and
//! emissiveTexture → the emission map; KHR_materials_unlit → the base colour as emission and
//! nothing lit; every other term from the object's material). A primitive
//! without a material keeps the object's k_d. The GPU
//! renderer and the f64 reference both draw from this one resolution.

use super::gltf::{self, EmbeddedImage, GltfLimits, GltfMaterial};
use super::MeshData;
use crate::scene::{AssetSource, Material, Mesh, Scene, SceneError, Texture, MAX_TRIANGLES};
use crate::texture::{decode_image, mip_chain, AssetLookup, ColorSpace, TextureLimits, TextureSet};
use std::sync::Arc;

/// A part's geometry: a primitive the renderer tessellates (or the reference intersects
/// exactly), or imported triangles.
#[derive(Clone, Debug)]
pub enum Geometry {
    /// `key` names the mesh description (its canonical JSON), computed once here so that a
    /// renderer's mesh cache never serialises a mesh per frame.
    Primitive { mesh: Mesh, key: String },
    /// `key` names the data uniquely (the asset's hash and the primitive's index), for caches.
    Imported { key: String, data: Arc<MeshData> },
}

impl Geometry {
    pub fn primitive(mesh: Mesh) -> Self {
        // Serialising a validated mesh cannot fail (every number is finite); were it to, the
        // Debug form still names this mesh alone, never a shared fallback key.
        let key = serde_json::to_string(&mesh).unwrap_or_else(|_| format!("{mesh:?}"));
        Geometry::Primitive { mesh, key }
    }

    /// The cache key: one per distinct geometry.
    pub fn key(&self) -> &str {
        match self {
            Geometry::Primitive { key, .. } | Geometry::Imported { key, .. } => key,
        }
    }
}

#[derive(Clone, Debug)]
pub struct Part {
    pub geometry: Geometry,
    pub material: Material,
    /// Scales the normal map's x and y (glTF's normalTexture.scale; 1 otherwise).
    pub normal_scale: f64,
}

fn hash_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    let digest = Sha256::digest(bytes);
    digest[..12].iter().map(|b| format!("{b:02x}")).collect()
}

/// The bytes of a glTF source: a built-in mesh, a `data:` URI or an uploaded asset.
fn gltf_bytes(src: &str, assets: &dyn AssetLookup) -> Result<Arc<[u8]>, String> {
    match AssetSource::parse(src) {
        Some(AssetSource::Data { .. }) => AssetSource::parse(src)
            .and_then(|s| s.decode())
            .map(Arc::from)
            .ok_or_else(|| "the data URI does not decode".to_string()),
        Some(AssetSource::Asset(id)) => assets
            .asset(id)
            .ok_or_else(|| format!("no uploaded asset has the id `{id}`")),
        Some(AssetSource::Builtin(name)) => super::builtin::glb(name)
            .map(Arc::from)
            .ok_or_else(|| format!("unknown builtin mesh `{name}`")),
        None => Err(format!("`{src}` is not a glTF source")),
    }
}

/// An embedded image as a texture of the set, decoded and mip-mapped once.
fn embedded_texture(
    image: &EmbeddedImage,
    space: ColorSpace,
    textures: &mut TextureSet,
    limits: &TextureLimits,
) -> Result<Texture, String> {
    let tex = Texture::new(format!("gltf-image:{}", hash_hex(&image.bytes)));
    if textures.get(&tex, space).is_none() {
        let level = decode_image(&image.bytes, limits).map_err(|e| e.to_string())?;
        textures.insert(&tex, mip_chain(level, space, tex.mipmaps));
    }
    Ok(tex)
}

/// Every object's parts, in scene order. glTF assets are imported (their images added to
/// `textures`) under the scene's triangle budget; failures name the object's path.
pub fn load_parts(
    scene: &Scene,
    assets: &dyn AssetLookup,
    textures: &mut TextureSet,
    limits: &TextureLimits,
    warnings: &mut Vec<SceneError>,
) -> Result<Vec<Vec<Part>>, Vec<SceneError>> {
    let primitive_triangles: u64 = scene
        .objects
        .iter()
        .filter(|o| !matches!(o.mesh, Mesh::Gltf(_)))
        .map(|o| o.mesh.triangle_count())
        .sum();
    let mut budget = MAX_TRIANGLES.saturating_sub(primitive_triangles);
    let mut errors = Vec::new();
    let mut out = Vec::with_capacity(scene.objects.len());
    for (i, object) in scene.objects.iter().enumerate() {
        let material = scene.material_of(object);
        let Mesh::Gltf(src) = &object.mesh else {
            out.push(vec![Part {
                geometry: Geometry::primitive(object.mesh.clone()),
                material: material.clone(),
                normal_scale: 1.0,
            }]);
            continue;
        };
        let path = format!("objects[{i}].mesh.gltf");
        let imported = gltf_bytes(src, assets).and_then(|bytes| {
            let limits = GltfLimits {
                max_triangles: budget,
                ..GltfLimits::default()
            };
            let model = gltf::import(&bytes, &limits).map_err(|e| e.to_string())?;
            Ok((hash_hex(&bytes), model))
        });
        let (hash, model) = match imported {
            Ok(m) => m,
            Err(message) => {
                errors.push(SceneError { path, message });
                out.push(Vec::new());
                continue;
            }
        };
        budget = budget.saturating_sub(model.triangle_count());
        warnings.extend(model.warnings.iter().map(|message| SceneError {
            path: path.clone(),
            message: message.clone(),
        }));
        let mut parts = Vec::with_capacity(model.primitives.len());
        for (p, primitive) in model.primitives.into_iter().enumerate() {
            let g = &primitive.material;
            let mut m = material.clone();
            // A primitive with no material of its own (glTF's default: white, untextured)
            // keeps the object's k_d; one with a material brings its base colour.
            if *g != GltfMaterial::default() {
                m.kd = [g.base_color[0], g.base_color[1], g.base_color[2]];
            }
            m.double_sided |= g.double_sided;
            let mut texture = |image: &Option<EmbeddedImage>, space| match image {
                Some(image) => embedded_texture(image, space, textures, limits).map(Some),
                None => Ok(None),
            };
            let maps = (|| {
                Ok::<_, String>((
                    texture(&g.base_color_texture, ColorSpace::Srgb)?,
                    texture(&g.normal_texture, ColorSpace::Linear)?,
                    texture(&g.emissive_texture, ColorSpace::Srgb)?,
                ))
            })();
            let (diffuse, normal, emission) = match maps {
                Ok(maps) => maps,
                Err(message) => {
                    errors.push(SceneError {
                        path: path.clone(),
                        message,
                    });
                    continue;
                }
            };
            if g.unlit {
                // KHR_materials_unlit: the base colour (times its texture) is the colour, with
                // no light: the emission term alone (docs/gltf.md#extensions).
                m = Material {
                    ka: [0.0; 3],
                    kd: [0.0; 3],
                    ks: [0.0; 3],
                    reflectivity: [0.0; 3],
                    diffuse_map: None,
                    bump_map: None,
                    normal_map: None,
                    emission: [g.base_color[0], g.base_color[1], g.base_color[2]],
                    emission_map: diffuse,
                    ..m
                };
            } else {
                if diffuse.is_some() {
                    m.diffuse_map = diffuse;
                }
                if normal.is_some() {
                    m.normal_map = normal;
                }
                if g.emissive != [0.0; 3] {
                    m.emission = g.emissive;
                    m.emission_map = emission;
                }
            }
            parts.push(Part {
                geometry: Geometry::Imported {
                    key: format!("gltf:{hash}#{p}"),
                    data: Arc::new(primitive.mesh),
                },
                material: m,
                normal_scale: g.normal_scale,
            });
        }
        out.push(parts);
    }
    if errors.is_empty() {
        Ok(out)
    } else {
        Err(errors)
    }
}

/// Everything a renderer needs beyond the scene itself: its textures and its objects' parts.
#[derive(Clone, Debug, Default)]
pub struct Loaded {
    pub textures: TextureSet,
    pub parts: Vec<Vec<Part>>,
    /// What the glTF importer skipped or ignored (points and lines, skins, morph targets,
    /// unsupported optional extensions), each at its object's `objects[i].mesh.gltf`: drawn
    /// anyway, but a user must hear of it (the CLI's stderr, the API's answers, the playground).
    pub warnings: Vec<SceneError>,
}

impl Loaded {
    /// Loads the scene's textures and imports its glTF assets; all failures together, each
    /// with its JSON path.
    pub fn new(
        scene: &Scene,
        assets: &dyn AssetLookup,
        limits: &TextureLimits,
    ) -> Result<Self, Vec<SceneError>> {
        let mut textures = crate::texture::load_textures(scene, assets, limits)?;
        let mut warnings = Vec::new();
        let parts = load_parts(scene, assets, &mut textures, limits, &mut warnings)?;
        Ok(Self {
            textures,
            parts,
            warnings,
        })
    }
}

impl Part {
    /// The part's axis-aligned bounds in its object's space: exact for the primitives (their
    /// shapes' extents), the vertices' for imported and inline triangles. `None` for a part
    /// with no vertices.
    pub fn local_bounds(&self) -> Option<[glam::DVec3; 2]> {
        use glam::DVec3;
        let points: Box<dyn Iterator<Item = DVec3> + '_> = match &self.geometry {
            Geometry::Primitive { mesh, .. } => match mesh {
                Mesh::Sphere { radius, .. } => {
                    return Some([DVec3::splat(-radius), DVec3::splat(*radius)])
                }
                Mesh::Plane { size, .. } => {
                    let h = DVec3::new(size[0] / 2.0, 0.0, size[1] / 2.0);
                    return Some([-h, h]);
                }
                Mesh::Cube { size } => {
                    return Some([DVec3::splat(-size / 2.0), DVec3::splat(size / 2.0)])
                }
                Mesh::Torus { major, minor, .. } => {
                    let h = DVec3::new(major + minor, *minor, major + minor);
                    return Some([-h, h]);
                }
                Mesh::Triangles(t) => Box::new(t.positions.iter().map(|p| DVec3::from(*p))),
                Mesh::Gltf(_) => return None,
            },
            Geometry::Imported { data, .. } => Box::new(
                data.positions
                    .iter()
                    .map(|p| glam::Vec3::from(*p).as_dvec3()),
            ),
        };
        points.fold(None, |b, p| match b {
            None => Some([p, p]),
            Some([lo, hi]) => Some([lo.min(p), hi.max(p)]),
        })
    }
}

/// Each object's axis-aligned bounds in world space (its parts' bounds, transformed), in scene
/// order; `None` for an object with nothing to draw. The playground frames a dropped model and
/// finds the object under the pointer with these.
pub fn world_bounds(scene: &Scene, parts: &[Vec<Part>]) -> Vec<Option<[glam::DVec3; 2]>> {
    scene
        .objects
        .iter()
        .zip(parts)
        .map(|(object, parts)| {
            let m = object.transform.matrix();
            let mut out: Option<[glam::DVec3; 2]> = None;
            for [lo, hi] in parts.iter().filter_map(Part::local_bounds) {
                for i in 0..8 {
                    let corner = glam::DVec3::new(
                        if i & 1 == 0 { lo.x } else { hi.x },
                        if i & 2 == 0 { lo.y } else { hi.y },
                        if i & 4 == 0 { lo.z } else { hi.z },
                    );
                    let p = m.transform_point3(corner);
                    out = Some(match out {
                        None => [p, p],
                        Some([a, b]) => [a.min(p), b.max(p)],
                    });
                }
            }
            out
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// The primitives' exact bounds equal their tessellations' extremes (every tessellation
    /// here reaches its shape's extremes: segments divisible by 4), so they are neither loose
    /// nor too tight; an object's world bounds hold every vertex, transformed.
    #[test]
    fn bounds_are_the_shapes_extents_and_hold_every_transformed_vertex() {
        let scene = crate::scene::parse_value(&serde_json::json!({
            "objects": [
                {"mesh": {"sphere": {"radius": 0.7, "segments": 16, "rings": 8}},
                 "transform": {"translate": [1, 2, 3], "rotate_deg": [10, 20, 30], "scale": [1, 2, 0.5]}},
                {"mesh": {"plane": {"size": [3, 1]}}},
                {"mesh": {"cube": {"size": 1.5}}, "transform": {"rotate_deg": [0, 45, 0]}},
                {"mesh": {"torus": {"major": 1, "minor": 0.25, "segments": 16, "rings": 8}}},
            ]
        }))
        .unwrap();
        let resolved =
            Loaded::new(&scene, &crate::texture::NoAssets, &TextureLimits::default()).unwrap();
        let world = world_bounds(&scene, &resolved.parts);
        for (i, (object, parts)) in scene.objects.iter().zip(&resolved.parts).enumerate() {
            let data = crate::mesh::build(&object.mesh).unwrap();
            let [lo, hi] = parts[0].local_bounds().unwrap();
            let (mut tlo, mut thi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
            for p in &data.positions {
                let p = glam::Vec3::from(*p).as_dvec3();
                tlo = tlo.min(p);
                thi = thi.max(p);
            }
            assert!(
                lo.abs_diff_eq(tlo, 1e-6) && hi.abs_diff_eq(thi, 1e-6),
                "object {i}: {lo} {hi} vs {tlo} {thi}"
            );
            let [wlo, whi] = world[i].unwrap();
            let m = object.transform.matrix();
            for p in &data.positions {
                let p = m.transform_point3(glam::Vec3::from(*p).as_dvec3());
                assert!(
                    p.cmpge(wlo - 1e-9).all() && p.cmple(whi + 1e-9).all(),
                    "object {i}: {p} outside {wlo} {whi}"
                );
            }
        }
    }
}
