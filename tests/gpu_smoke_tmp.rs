use shadelab::scene::*;
#[test]
fn smoke() {
    let scene = Scene {
        lights: vec![Light {
            diffuse: [1.0; 3],
            specular: [1.0; 3],
            kind: LightKind::Point {
                position: [2.0, 2.0, 3.0],
                attenuation: Attenuation::default(),
            },
        }],
        objects: vec![Object {
            mesh: DEFAULT_SPHERE,
            material: MaterialRef::default(),
            transform: Transform::default(),
            shading: None,
        }],
        ..Default::default()
    };
    let mut r = shadelab::gpu::native::NativeRenderer::new(None).unwrap();
    eprintln!("{}", shadelab::gpu::native::describe(r.adapter_info()));
    for shading in Shading::ALL {
        let mut s = scene.clone();
        s.render.shading = shading;
        let img = r.render(&s).unwrap();
        img.save(format!("/tmp/t/smoke-{shading:?}.png")).unwrap();
    }
}
