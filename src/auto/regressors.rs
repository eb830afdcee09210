//! What the lab records about an object, and what `"auto"` predicts from: its size on screen,
//! its material's shininess, the scene's light types and the object's maps. One function serves
//! both, so the model is fitted on exactly what it is later asked about. Pure geometry on the
//! scene: no GPU, no meshes built (so the browser can run it too).

use crate::scene::{LightKind, Mesh, Scene};
use glam::DVec3;

/// An object's features, as the lab's rows record them.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectFeatures {
    /// The projected diameter, in pixels, of the object's bounding sphere (0 when it lies
    /// behind the camera; for a glTF asset, whose size is not known without importing it, the
    /// bounding sphere of radius 1 scaled by the transform).
    pub extent_px: f64,
    /// The share (0..=1) of the frame that disc covers, clipped to the frame: an estimate of
    /// the object's coverage that needs no rendering.
    pub disc_coverage: f64,
    /// The pixels that disc covers, clipped to the frame (`disc_coverage` × the frame's).
    pub disc_px: f64,
    /// The material's shininess α; 0 when the material has no specular term (`ks` zero).
    pub shininess: f64,
    /// The scene's light types, sorted, joined with `+` (`directional+point`), or empty.
    pub lights: String,
    /// The maps the object's material uses (`bump`, `diffuse`, `normal`, `reflection`), sorted,
    /// joined with `+`, or empty.
    pub maps: String,
}

/// The radius of a mesh's bounding sphere about its object-space origin.
pub fn bounding_radius(mesh: &Mesh) -> f64 {
    match mesh {
        Mesh::Sphere { radius, .. } => *radius,
        Mesh::Plane { size, .. } => 0.5 * (size[0] * size[0] + size[1] * size[1]).sqrt(),
        Mesh::Cube { size } => 0.5 * size * 3f64.sqrt(),
        Mesh::Torus { major, minor, .. } => major + minor,
        Mesh::Gltf(_) => 1.0,
        Mesh::Triangles(t) => t
            .positions
            .iter()
            .map(|p| DVec3::from(*p).length())
            .fold(0.0, f64::max),
    }
}

/// The features of `scene.objects[index]`; `None` when there is no such object.
pub fn object_features(scene: &Scene, index: usize) -> Option<ObjectFeatures> {
    let object = scene.objects.get(index)?;
    let material = scene.material_of(object);
    let scale = object
        .transform
        .scale
        .iter()
        .fold(0.0f64, |m, s| m.max(s.abs()));
    let radius = bounding_radius(&object.mesh) * scale;
    let centre = DVec3::from(object.transform.translate);
    let (width, height) = (
        f64::from(scene.image.width.max(1)),
        f64::from(scene.image.height.max(1)),
    );
    let eye = DVec3::from(scene.camera.eye);
    let forward = (DVec3::from(scene.camera.target) - eye).normalize_or(-DVec3::Z);
    let depth = (centre - eye).dot(forward);
    let tan_half = (0.5 * scene.camera.fov_y_deg.to_radians()).tan();
    // Pixels per world unit at the centre's depth; a sphere reaching the eye covers everything.
    let extent_px = if depth > radius {
        2.0 * radius / (depth * tan_half) * (0.5 * height)
    } else if depth + radius > 0.0 {
        2.0 * width.max(height)
    } else {
        0.0
    };
    let disc = std::f64::consts::FRAC_PI_4 * extent_px * extent_px;
    let disc_coverage = (disc / (width * height)).min(1.0);
    let mut lights: Vec<&str> = scene
        .lights
        .iter()
        .map(|l| match l.kind {
            LightKind::Directional { .. } => "directional",
            LightKind::Point { .. } => "point",
            LightKind::Spot { .. } => "spot",
        })
        .collect();
    lights.sort_unstable();
    lights.dedup();
    let mut maps = Vec::new();
    if material.bump_map.is_some() {
        maps.push("bump");
    }
    if material.diffuse_map.is_some() {
        maps.push("diffuse");
    }
    if material.normal_map.is_some() {
        maps.push("normal");
    }
    if scene.environment.is_some() && material.reflectivity.iter().any(|&k| k > 0.0) {
        maps.push("reflection");
    }
    Some(ObjectFeatures {
        extent_px,
        disc_coverage,
        disc_px: disc_coverage * width * height,
        // A material with no specular term has no highlight however large its α: it is
        // modelled as α = 0 (the highlight's tightness is what α stands for).
        shininess: if material.ks.iter().all(|&k| k == 0.0) {
            0.0
        } else {
            material.shininess
        },
        lights: lights.join("+"),
        maps: maps.join("+"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::parse_scene;

    #[test]
    fn a_unit_sphere_at_the_default_camera_spans_what_the_pinhole_says() {
        // Camera at z = 5, 45° vertical field, 512 px high: a unit sphere at the origin spans
        // 2 / (5 · tan 22.5°) · 256 = 247.2 px (small-angle: the centre's depth, not the rim's).
        let scene =
            parse_scene(r#"{"objects": [{"mesh": {"sphere": {}}}], "lights": []}"#).unwrap();
        let f = object_features(&scene, 0).unwrap();
        let expected = 2.0 / (5.0 * 22.5f64.to_radians().tan()) * 256.0;
        assert!((f.extent_px - expected).abs() < 1e-9, "{}", f.extent_px);
        // Twice as far: half the size.
        let far = parse_scene(
            r#"{"objects": [{"mesh": {"sphere": {}}, "transform": {"translate": [0, 0, -5]}}]}"#,
        )
        .unwrap();
        let g = object_features(&far, 0).unwrap();
        assert!(
            (g.extent_px - expected / 2.0).abs() < 1e-9,
            "{}",
            g.extent_px
        );
        assert!(object_features(&scene, 1).is_none());
    }

    #[test]
    fn lights_and_maps_are_listed_sorted_and_once() {
        let scene = parse_scene(
            r#"{"lights": [{"type": "spot", "position": [0, 2, 0], "direction": [0, -1, 0]},
                           {"type": "point", "position": [1, 1, 1]},
                           {"type": "point", "position": [2, 1, 1]}],
                "objects": [{"mesh": {"plane": {}},
                             "material": {"normal_map": "builtin:bricks-normal",
                                          "diffuse_map": "builtin:bricks", "shininess": 7}}]}"#,
        )
        .unwrap();
        let f = object_features(&scene, 0).unwrap();
        assert_eq!(f.lights, "point+spot");
        assert_eq!(f.maps, "diffuse+normal");
        assert_eq!(f.shininess, 7.0);
    }
}
