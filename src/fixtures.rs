//! Scenes the bench, the lab and the server's benchmark share: the benchmark scene and its map
//! variants. Built in code from the scene model alone (no file is read), so every layer above
//! the scene may use them.

use crate::scene::*;

/// The benchmark scene: a fine sphere over a floor lit by `lights` point lights (unit total).
pub fn bench_scene(size: u32, lights: usize) -> Scene {
    let lights = (0..lights)
        .map(|i| {
            let a = i as f64 / lights as f64 * std::f64::consts::TAU;
            let c = 1.0 / lights as f64;
            Light {
                diffuse: [c; 3],
                specular: [c; 3],
                kind: LightKind::Point {
                    position: [3.0 * a.cos(), 3.0, 3.0 * a.sin() + 1.0],
                    attenuation: Attenuation::default(),
                },
            }
        })
        .collect();
    Scene {
        image: Image {
            width: size,
            height: size,
            background: [0.0; 3],
        },
        camera: Camera {
            eye: [0.0, 2.0, 5.0],
            ..Camera::default()
        },
        lights,
        objects: vec![
            Object {
                mesh: Mesh::Sphere {
                    radius: 1.0,
                    segments: 256,
                    rings: 128,
                },
                material: MaterialRef::default(),
                transform: Transform::default(),
                shading: None,
            },
            Object {
                mesh: Mesh::Plane {
                    size: [8.0, 8.0],
                    subdivisions: 1,
                },
                material: MaterialRef::default(),
                transform: Transform {
                    translate: [0.0, -1.0, 0.0],
                    ..Transform::default()
                },
                shading: None,
            },
        ],
        ..Scene::default()
    }
}

/// The benchmark scene with each kind of map on every object, one at a time.
pub fn map_scenes(plain: &Scene) -> Vec<(&'static str, Scene)> {
    let with = |f: &dyn Fn(&mut Material, &mut Scene)| {
        let mut s = plain.clone();
        let mut m = Material::default();
        f(&mut m, &mut s);
        for o in &mut s.objects {
            o.material = MaterialRef::Inline(m.clone());
        }
        s
    };
    let tex = |name: &str| Some(Texture::new(format!("builtin:{name}")));
    let env = |projection| Environment {
        map: Texture::new(if projection == Projection::Equirect {
            "builtin:environment".to_string()
        } else {
            "builtin:environment-sphere".to_string()
        }),
        projection,
        intensity: 1.0,
        background: false,
    };
    vec![
        ("plain Phong", plain.clone()),
        ("diffuse map", with(&|m, _| m.diffuse_map = tex("bricks"))),
        ("bump map", with(&|m, _| m.bump_map = tex("bricks-height"))),
        (
            "normal map",
            with(&|m, _| m.normal_map = tex("bricks-normal")),
        ),
        (
            "reflection (equirect)",
            with(&|m, s| {
                m.reflectivity = [0.5; 3];
                s.environment = Some(env(Projection::Equirect));
            }),
        ),
        (
            "reflection (sphere map)",
            with(&|m, s| {
                m.reflectivity = [0.5; 3];
                s.environment = Some(env(Projection::Sphere));
            }),
        ),
    ]
}
