//! Suite expansion: each scene of a suite into its ground truths (one per specular model, MSAA
//! and map choice) and, under each, the configurations to measure (method × tessellation),
//! every object of the frame given the configuration; and a frame's triangle count.

use crate::lab::suite::*;
use crate::scene::{Mesh, Scene, Shading};
use std::path::{Path, PathBuf};

/// One configuration to measure.
pub(super) struct Config {
    pub(super) method: Shading,
    pub(super) segments: Option<u32>,
    pub(super) rings: Option<u32>,
    pub(super) scene: Scene,
}

/// A ground truth and the configurations measured against it.
pub(super) struct Group {
    pub(super) scene: String,
    pub(super) object: usize,
    pub(super) variant: Option<Variant>,
    pub(super) truth: Scene,
    pub(super) configs: Vec<Config>,
}

/// Gives the configuration to the whole scene, so no part of the frame is held fixed while
/// the studied object is swept (a floor left at one subdivision under Gouraud would keep the
/// frame's error from falling however fine the sphere): every object gets `method`; the
/// studied object gets the tessellation `t`, and every other sphere, torus or plane the same
/// fineness — a plane of `n` subdivisions matches a sphere of `2n × n` (its rows as many as
/// the sphere's rings).
pub(super) fn sweep_every_object(
    scene: &mut Scene,
    studied: usize,
    method: Shading,
    t: Option<[u32; 2]>,
) {
    use crate::scene::{MAX_SEGMENTS, MIN_SEGMENTS};
    let studied_is_plane = matches!(scene.objects[studied].mesh, Mesh::Plane { .. });
    for (i, object) in scene.objects.iter_mut().enumerate() {
        object.shading = Some(method.into());
        let Some([segments, rings]) = t else {
            continue;
        };
        if i == studied {
            object.mesh.set_tessellation(segments, rings);
            continue;
        }
        match (&object.mesh, studied_is_plane) {
            (Mesh::Plane { .. }, false) => {
                object.mesh.set_tessellation(rings.max(1), rings.max(1));
            }
            (Mesh::Sphere { .. } | Mesh::Torus { .. }, true) => {
                let s = (2 * segments).clamp(MIN_SEGMENTS, MAX_SEGMENTS);
                let r = segments.clamp(MIN_SEGMENTS, MAX_SEGMENTS);
                object.mesh.set_tessellation(s, r);
            }
            (Mesh::Plane { .. }, true) | (Mesh::Sphere { .. } | Mesh::Torus { .. }, false) => {
                object.mesh.set_tessellation(segments, rings);
            }
            _ => {}
        }
    }
}

pub(super) fn expand(
    suite: &Suite,
    lab: &Path,
    only: Option<&regex::Regex>,
) -> anyhow::Result<Vec<Group>> {
    use crate::scene::{MAX_SEGMENTS, MIN_SEGMENTS};
    let mut groups = Vec::new();
    for (i, s) in suite.scenes.iter().enumerate() {
        let name = scene_name(&s.scene).to_string();
        if only.is_some_and(|re| !re.is_match(&name)) {
            continue;
        }
        let invalid = |message: String| SuiteError::Invalid {
            path: PathBuf::from(&s.scene),
            message: format!("scenes[{i}]: {message}"),
        };
        let mut base = load_scene(lab, &s.scene)?;
        if let Some([w, h]) = suite.size {
            base.image.width = w;
            base.image.height = h;
        }
        if s.object >= base.objects.len() {
            return Err(invalid(format!(
                "object {} does not exist (the scene has {})",
                s.object,
                base.objects.len()
            ))
            .into());
        }
        let (lowest, kind) = match base.objects[s.object].mesh {
            Mesh::Plane { .. } => (1, "a plane's subdivisions"),
            _ => (MIN_SEGMENTS, "segments and rings"),
        };
        if let Some(t) = s
            .tessellations
            .iter()
            .flatten()
            .find(|&&n| !(lowest..=MAX_SEGMENTS).contains(&n))
        {
            return Err(invalid(format!(
                "tessellations: {t} is outside {lowest}..={MAX_SEGMENTS} ({kind})"
            ))
            .into());
        }
        let speculars = if s.specular.is_empty() {
            vec![base.render.specular]
        } else {
            s.specular.clone()
        };
        let msaas = if s.msaa.is_empty() {
            vec![base.render.msaa]
        } else {
            s.msaa.clone()
        };
        let variants: Vec<Option<Variant>> = if s.variants.is_empty() {
            vec![None]
        } else {
            s.variants.iter().copied().map(Some).collect()
        };
        let tessellations: Vec<Option<[u32; 2]>> = if s.tessellations.is_empty() {
            vec![None]
        } else {
            s.tessellations.iter().copied().map(Some).collect()
        };
        for &specular in &speculars {
            for &msaa in &msaas {
                for &variant in &variants {
                    let mut truth = base.clone();
                    truth.render.specular = specular;
                    truth.render.msaa = msaa;
                    if let Some(v) = variant {
                        v.apply(&mut truth, s.object);
                    }
                    let mut configs = Vec::new();
                    for &method in &s.methods {
                        for &t in &tessellations {
                            let mut scene = truth.clone();
                            if suite.sweep_every_object {
                                sweep_every_object(&mut scene, s.object, method, t);
                            } else {
                                let object = &mut scene.objects[s.object];
                                if let Some([segments, rings]) = t {
                                    object.mesh.set_tessellation(segments, rings);
                                }
                                object.shading = Some(method.into());
                            }
                            let object = &scene.objects[s.object];
                            let (segments, rings) = object.mesh.tessellation().unzip();
                            configs.push(Config {
                                method,
                                segments,
                                rings,
                                scene,
                            });
                        }
                    }
                    groups.push(Group {
                        scene: name.clone(),
                        object: s.object,
                        variant,
                        truth,
                        configs,
                    });
                }
            }
        }
    }
    Ok(groups)
}

/// Triangles of the whole frame; glTF assets counted after import.
pub(super) fn triangles(scene: &Scene, imported: &[u64]) -> u64 {
    scene
        .objects
        .iter()
        .enumerate()
        .map(|(i, o)| match o.mesh {
            Mesh::Gltf(_) => imported.get(i).copied().unwrap_or(0),
            ref m => m.triangle_count(),
        })
        .sum()
}

/// Each object's imported triangle count (0 for meshes the project tessellates).
pub(super) fn imported_triangles(scene: &Scene) -> anyhow::Result<Vec<u64>> {
    if !scene
        .objects
        .iter()
        .any(|o| matches!(o.mesh, Mesh::Gltf(_)))
    {
        return Ok(vec![0; scene.objects.len()]);
    }
    let resolved = crate::mesh::parts::Loaded::new(
        scene,
        &crate::texture::NoAssets,
        &crate::texture::TextureLimits::default(),
    )
    .map_err(|e| anyhow::anyhow!("{}", crate::scene::SceneErrors(e)))?;
    Ok(resolved
        .parts
        .iter()
        .map(|parts| {
            parts
                .iter()
                .map(|p| match &p.geometry {
                    crate::mesh::parts::Geometry::Imported { data, .. } => {
                        data.triangle_count() as u64
                    }
                    crate::mesh::parts::Geometry::Primitive { mesh: m, .. } => m.triangle_count(),
                })
                .sum()
        })
        .collect())
}
