//! Warnings: scenes that are valid but will not look the way their author probably meant.
//! They never stop a render; the CLI prints them and the playground shows them.

use super::model::{LightKind, Mesh, Scene, Shading, ShadingChoice};
use super::parse::SceneError;

/// Every warning for a validated scene, each at the JSON path of its cause.
pub fn warnings(scene: &Scene) -> Vec<SceneError> {
    let mut out = Vec::new();
    let mut warn = |path: String, message: &str| {
        out.push(SceneError {
            path,
            message: message.into(),
        })
    };

    if scene.lights.is_empty() && !scene.objects.is_empty() {
        warn(
            "lights".into(),
            "the scene has no lights: surfaces show only ambient light and reflections",
        );
    }
    // f32 depth buffers resolve far/near ratios like this poorly: distant surfaces z-fight.
    const DEPTH_RATIO: f64 = 1e6;
    if scene.camera.far / scene.camera.near > DEPTH_RATIO {
        warn(
            "camera.near".into(),
            "far / near exceeds 1e6: the GPU depth buffer cannot separate distant surfaces \
             (raise near)",
        );
    }
    for (i, light) in scene.lights.iter().enumerate() {
        if let LightKind::Spot { cutoff_deg, .. } = light.kind {
            if cutoff_deg == 0.0 {
                warn(
                    format!("lights[{i}].cutoff_deg"),
                    "a spot light with cutoff_deg 0 lights nothing (its cone has no width)",
                );
            }
        }
        if light.diffuse == [0.0; 3] && light.specular == [0.0; 3] {
            warn(
                format!("lights[{i}]"),
                "this light is black (diffuse and specular are 0): it lights nothing",
            );
        }
    }
    for (i, object) in scene.objects.iter().enumerate() {
        let material = scene.material_of(object);
        if scene.choice_of(object) == ShadingChoice::Method(Shading::Gouraud)
            && (material.bump_map.is_some() || material.normal_map.is_some())
        {
            warn(
                format!("objects[{i}]"),
                "bump/normal map ignored under gouraud shading (needs per-fragment normals)",
            );
        }
        if material.reflectivity != [0.0; 3] && scene.environment.is_none() {
            warn(
                format!("objects[{i}]"),
                "reflectivity has no effect: the scene has no environment to reflect",
            );
        }
        let has_maps = material.diffuse_map.is_some()
            || material.bump_map.is_some()
            || material.normal_map.is_some()
            || material.emission_map.is_some();
        if material.emission_map.is_some() && material.emission == [0.0; 3] {
            warn(
                format!("objects[{i}]"),
                "emission_map has no effect: the material's emission is [0, 0, 0]",
            );
        }
        if let Mesh::Triangles(mesh) = &object.mesh {
            if has_maps && mesh.uvs.is_none() {
                warn(
                    format!("objects[{i}].mesh.triangles"),
                    "the material has texture maps but this mesh has no uvs to place them",
                );
            }
        }
        if scene.tessellation_given.contains(&i) {
            let kind = match object.mesh {
                Mesh::Torus { .. } => "torus",
                _ => "sphere",
            };
            warn(
                format!("objects[{i}].mesh.{kind}"),
                &format!(
                    "under auto, objects[{i}].mesh.{kind}.segments/rings are replaced \
                     (auto chooses the tessellation)"
                ),
            );
        }
        if object.transform.scale.contains(&0.0) {
            warn(
                format!("objects[{i}].transform.scale"),
                "a zero scale makes the transform singular: the object is flattened or invisible",
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::parse_scene;

    #[test]
    fn a_valid_lit_scene_has_no_warnings() -> Result<(), crate::scene::SceneErrors> {
        let s = parse_scene(
            r#"{"lights":[{"type":"point","position":[2,2,3]}],"objects":[{"mesh":{"sphere":{}}}]}"#,
        )?;
        assert_eq!(warnings(&s), vec![]);
        Ok(())
    }

    #[test]
    fn a_huge_depth_range_warns() -> Result<(), crate::scene::SceneErrors> {
        let s = parse_scene(r#"{"camera":{"near":0.001,"far":10000}}"#)?;
        let paths: Vec<String> = warnings(&s).into_iter().map(|w| w.path).collect();
        assert_eq!(paths, ["camera.near"]);
        Ok(())
    }

    #[test]
    fn zero_scale_and_black_light_warn() -> Result<(), crate::scene::SceneErrors> {
        let s = parse_scene(
            r#"{"lights":[{"type":"directional","direction":[0,-1,0],"color":[0,0,0]}],
                "objects":[{"mesh":{"cube":{}},"transform":{"scale":[1,0,1]}}]}"#,
        )?;
        let paths: Vec<String> = warnings(&s).into_iter().map(|w| w.path).collect();
        assert_eq!(paths, ["lights[0]", "objects[0].transform.scale"]);
        Ok(())
    }

    #[test]
    fn auto_warns_only_where_the_source_gave_the_tessellation(
    ) -> Result<(), crate::scene::SceneErrors> {
        let s = parse_scene(
            r#"{"lights":[{"type":"point","position":[2,2,3]}],"render":{"shading":"auto"},
                "objects":[{"mesh":{"sphere":{"segments":16}}},
                           {"mesh":{"torus":{}}},
                           {"mesh":{"torus":{"rings":8}}, "shading":"phong"},
                           {"mesh":{"torus":{"rings":8}}}]}"#,
        )?;
        let w = warnings(&s);
        let paths: Vec<&str> = w.iter().map(|w| w.path.as_str()).collect();
        assert_eq!(paths, ["objects[0].mesh.sphere", "objects[3].mesh.torus"]);
        assert!(
            w[0].message
                .contains("objects[0].mesh.sphere.segments/rings are replaced"),
            "{}",
            w[0].message
        );
        Ok(())
    }
}
