//! JSON → [`Scene`], checking every rule of the format and collecting every error with its
//! JSON path, so that one attempt shows the author all their mistakes at once.
//!
//! Each `read_*` function reads one kind of object: it reports unknown keys, reads each field
//! with a default standing in for a wrong value (so parsing goes on), then checks the rules that
//! relate fields (near < far, minor < major) only when those fields read cleanly.
//!
//! Long for one concern: the format's rules, one `read_*` per kind of object, in the order of
//! `docs/scene-format.md`; cutting it by object kind would scatter one statement of the format.

pub use super::error::{SceneError, SceneErrors};
use super::model::*;
use super::reader::{
    describe, format_f64, format_vec, list, nearest, truncate, Bounds, Path, Reader,
};
use super::source::{check_gltf_src, check_texture_src};
use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use serde_json::{Map, Value};
use std::collections::BTreeMap;
use std::fmt;
use std::sync::LazyLock;

/// Parses and validates a scene from JSON text. Malformed JSON and duplicate keys are reported
/// at `$` with serde_json's line and column; everything else at its own path.
pub fn parse_scene(json: &str) -> Result<Scene, SceneErrors> {
    let value = serde_json::from_str::<NoDuplicateKeys>(json).map_err(|e| {
        SceneErrors(vec![SceneError {
            path: "$".into(),
            message: format!("malformed JSON: {e}"),
        }])
    })?;
    parse_value(&value.0)
}

/// Validates an already-parsed JSON value (duplicate keys can no longer be seen here).
pub fn parse_value(value: &Value) -> Result<Scene, SceneErrors> {
    let mut r = Reader::default();
    let scene = read_scene(&mut r, value);
    let errors = r.finish();
    if errors.is_empty() {
        Ok(scene)
    } else {
        Err(SceneErrors(errors))
    }
}

/// "a camera {eye, target, up, …}": what an object is, with its keys, for an error message.
fn shape(what: &str, keys: &[&str]) -> String {
    format!("{what} {{{}}}", list(keys))
}

// ---- The document --------------------------------------------------------------------------

fn read_scene(r: &mut Reader, v: &Value) -> Scene {
    let root = Path::ROOT;
    let Some(m) = r.object(v, &root, "a scene") else {
        return Scene::default();
    };
    // Another version's fields would only produce noise: check the version alone first.
    if let Some(version) = m.get("version") {
        if version.as_f64() != Some(1.0) {
            r.error(
                &root.key("version"),
                format!(
                    "expected version 1 (the only format version), got {}",
                    describe(version)
                ),
            );
            return Scene::default();
        }
    }
    r.check_keys(m, &root, Scene::FIELDS, "the scene");

    let d = Scene::default();
    let name = r.field(m, &root, "name", d.name, |r, v, p| {
        let s = r.string(v, p, "a display name")?;
        let chars = s.chars().count();
        if chars > MAX_NAME_CHARS {
            r.error(
                p,
                format!("expected at most {MAX_NAME_CHARS} characters, got {chars}"),
            );
            return None;
        }
        Some(s.to_owned())
    });
    let image = r.field(m, &root, "image", d.image, read_image);
    let camera = r.field(m, &root, "camera", d.camera, read_camera);
    let ambient = r.field(m, &root, "ambient", d.ambient, |r, v, p| {
        r.rgb(v, p, Bounds::Radiance)
    });
    let lights = r.field(m, &root, "lights", d.lights, read_lights);
    // `None`: the map itself was malformed, so names cannot be checked (that would only echo).
    let materials = r.field_or(m, &root, "materials", BTreeMap::new(), read_materials);
    let objects = match m.get("objects") {
        None => Vec::new(),
        Some(v) => read_objects(r, v, &root.key("objects"), materials.as_ref()),
    };
    let environment = r.optional(m, &root, "environment", read_environment);
    let render = r.field(m, &root, "render", d.render, read_render);
    let shader = r.optional(m, &root, "shader", read_shader);
    // Only auto objects keep the record: canonical JSON leaves their defaults out.
    let tessellation_given = match m.get("objects") {
        Some(Value::Array(items)) => items
            .iter()
            .enumerate()
            .filter(|(i, item)| {
                gives_tessellation(item)
                    && objects
                        .get(*i)
                        .is_some_and(|o| o.shading.unwrap_or(render.shading) == ShadingChoice::Auto)
            })
            .map(|(i, _)| i)
            .collect(),
        _ => Default::default(),
    };

    Scene {
        version: 1,
        name,
        image,
        camera,
        ambient,
        lights,
        materials: materials.unwrap_or_default(),
        objects,
        environment,
        render,
        shader,
        tessellation_given,
    }
}

/// Whether an object's JSON gives its sphere's or torus's `segments` or `rings`.
fn gives_tessellation(object: &Value) -> bool {
    let mesh = object.get("mesh");
    ["sphere", "torus"].iter().any(|kind| {
        mesh.and_then(|m| m.get(*kind))
            .and_then(Value::as_object)
            .is_some_and(|p| p.contains_key("segments") || p.contains_key("rings"))
    })
}

fn read_image(r: &mut Reader, v: &Value, path: &Path) -> Option<Image> {
    let m = r.object(v, path, &shape("an image", Image::FIELDS))?;
    r.check_keys(m, path, Image::FIELDS, "`image`");
    let d = Image::default();
    let side = |r: &mut Reader, v: &Value, p: &Path| r.integer(v, p, 1, MAX_IMAGE_SIDE, "pixels");
    Some(Image {
        width: r.field(m, path, "width", d.width, side),
        height: r.field(m, path, "height", d.height, side),
        background: r.field(m, path, "background", d.background, |r, v, p| {
            r.rgb(v, p, Bounds::UNIT)
        }),
    })
}

fn read_camera(r: &mut Reader, v: &Value, path: &Path) -> Option<Camera> {
    let m = r.object(v, path, &shape("a camera", Camera::FIELDS))?;
    r.check_keys(m, path, Camera::FIELDS, "`camera`");
    let d = Camera::default();
    let eye = r.field_or(m, path, "eye", d.eye, Reader::vec3);
    let target = r.field_or(m, path, "target", d.target, Reader::vec3);
    let up = r.field_or(m, path, "up", d.up, Reader::vec3);
    let fov = Bounds::Between(0.0, 180.0);
    let fov_y_deg = r.field_or(m, path, "fov_y_deg", d.fov_y_deg, |r, v, p| {
        r.number(v, p, fov)
    });
    let near = r.field_or(m, path, "near", d.near, |r, v, p| {
        r.number(v, p, Bounds::POSITIVE)
    });
    let far = r.field_or(m, path, "far", d.far, |r, v, p| {
        r.number(v, p, Bounds::POSITIVE)
    });

    if let (Some(near), Some(far)) = (near, far) {
        if far <= near {
            let message = format!(
                "expected far > near ({}), got {}",
                format_f64(near),
                format_f64(far)
            );
            r.error(&path.key("far"), message);
        }
    }
    if let (Some(eye), Some(target)) = (eye, target) {
        let view = sub(target, eye);
        if view == [0.0; 3] {
            let message = format!(
                "expected a target different from the eye, both are {}",
                format_vec(&eye)
            );
            r.error(&path.key("target"), message);
        } else if let Some(up) = up {
            if up == [0.0; 3] {
                r.error(
                    &path.key("up"),
                    "expected a non-zero up vector, got [0, 0, 0]",
                );
            } else if nearly_parallel(up, view) {
                let message = format!(
                    "expected an up vector not parallel to the view direction (target - eye = {}), got {}",
                    format_vec(&view),
                    format_vec(&up)
                );
                r.error(&path.key("up"), message);
            }
        }
    }
    Some(Camera {
        eye: eye.unwrap_or(d.eye),
        target: target.unwrap_or(d.target),
        up: up.unwrap_or(d.up),
        fov_y_deg: fov_y_deg.unwrap_or(d.fov_y_deg),
        near: near.unwrap_or(d.near),
        far: far.unwrap_or(d.far),
    })
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// True when the angle between two non-zero vectors is within ~1e-6 rad of 0 or π: a look-at
/// basis built from them (in f32 on the GPU) would be degenerate.
fn nearly_parallel(a: [f64; 3], b: [f64; 3]) -> bool {
    // Scale each by its largest component first so the products cannot overflow.
    let unit = |v: [f64; 3]| {
        let big = v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        let v = v.map(|x| x / big);
        let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        v.map(|x| x / len)
    };
    let (a, b) = (unit(a), unit(b));
    let cross = [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ];
    let sin = (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]).sqrt();
    sin.is_nan() || sin <= 1e-6
}

// ---- Lights --------------------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq)]
enum LightType {
    Directional,
    Point,
    Spot,
}

const LIGHT_TYPES: &[(&str, LightType)] = &[
    ("directional", LightType::Directional),
    ("point", LightType::Point),
    ("spot", LightType::Spot),
];
impl LightType {
    /// The keys of a light of this type: `type`, the type's own fields, `color` (read only: it
    /// stands for `diffuse` and `specular` together, which the model keeps) and the fields every
    /// light has.
    fn keys(self) -> &'static [&'static str] {
        static KEYS: LazyLock<[Vec<&'static str>; 3]> = LazyLock::new(|| {
            [LightType::Directional, LightType::Point, LightType::Spot].map(|ty| {
                let mut keys = vec![LightKind::TAG];
                keys.extend(LightKind::fields_of(ty.name()));
                keys.push("color");
                keys.extend(Light::FIELDS);
                keys
            })
        });
        let [directional, point, spot] = &*KEYS;
        match self {
            LightType::Directional => directional,
            LightType::Point => point,
            LightType::Spot => spot,
        }
    }

    fn name(self) -> &'static str {
        match self {
            LightType::Directional => "directional",
            LightType::Point => "point",
            LightType::Spot => "spot",
        }
    }
}

fn read_lights(r: &mut Reader, v: &Value, path: &Path) -> Option<Vec<Light>> {
    let items = r.array(v, path, "an array of lights")?;
    if items.len() > MAX_LIGHTS {
        r.error(
            path,
            format!("at most {MAX_LIGHTS} lights, got {}", items.len()),
        );
    }
    Some(
        items
            .iter()
            .enumerate()
            .map(|(i, v)| read_light(r, v, &path.index(i)))
            .collect(),
    )
}

fn read_light(r: &mut Reader, v: &Value, path: &Path) -> Light {
    let fallback = Light {
        diffuse: [1.0; 3],
        specular: [1.0; 3],
        kind: LightKind::Directional {
            direction: [0.0, 0.0, -1.0],
        },
    };
    let Some(m) = r.object(v, path, "a light") else {
        return fallback;
    };
    let types: Vec<&str> = LIGHT_TYPES.iter().map(|(n, _)| *n).collect();
    let ty = r.required(
        m,
        path,
        LightKind::TAG,
        &format!("one of: {}", list(&types)),
        |r, v, p| r.choice(v, p, "light type", LIGHT_TYPES),
    );
    match ty {
        Some(ty) => check_light_keys(r, m, path, ty),
        // Without a type only the fields no light has can be called unknown.
        None => {
            r.check_keys(m, path, LightType::Spot.keys(), "a light");
        }
    }

    let radiance = |r: &mut Reader, v: &Value, p: &Path| r.rgb(v, p, Bounds::Radiance);
    let color = r.optional(m, path, "color", radiance).unwrap_or([1.0; 3]);
    let diffuse = r.field(m, path, "diffuse", color, radiance);
    let specular = r.field(m, path, "specular", color, radiance);
    let position = |r: &mut Reader| r.required(m, path, "position", "[x, y, z]", Reader::vec3);
    let direction = |r: &mut Reader| {
        r.required(
            m,
            path,
            "direction",
            "[x, y, z], the direction the light travels",
            Reader::direction,
        )
    };
    let attenuation = |r: &mut Reader| {
        r.field(
            m,
            path,
            "attenuation",
            Attenuation::default(),
            read_attenuation,
        )
    };

    let kind = match ty {
        None => return fallback,
        Some(LightType::Directional) => LightKind::Directional {
            direction: direction(r).unwrap_or([0.0, 0.0, -1.0]),
        },
        Some(LightType::Point) => LightKind::Point {
            position: position(r).unwrap_or_default(),
            attenuation: attenuation(r),
        },
        Some(LightType::Spot) => LightKind::Spot {
            position: position(r).unwrap_or_default(),
            direction: direction(r).unwrap_or([0.0, 0.0, -1.0]),
            cutoff_deg: r.field(m, path, "cutoff_deg", 30.0, |r, v, p| {
                r.number(v, p, Bounds::Within(0.0, 90.0))
            }),
            exponent: r.field(m, path, "exponent", 0.0, |r, v, p| {
                r.number(v, p, Bounds::NON_NEGATIVE)
            }),
            attenuation: attenuation(r),
        },
    };
    Light {
        diffuse,
        specular,
        kind,
    }
}

/// Each light type takes only its own fields; a field of another type says whose it is.
fn check_light_keys(r: &mut Reader, m: &Map<String, Value>, path: &Path, ty: LightType) {
    let allowed = ty.keys();
    for key in m.keys().filter(|k| !allowed.contains(&k.as_str())) {
        let owners: Vec<&str> = [LightType::Directional, LightType::Point, LightType::Spot]
            .into_iter()
            .filter(|t| t.keys().contains(&key.as_str()))
            .map(LightType::name)
            .collect();
        let tail = if owners.is_empty() {
            super::reader::suggestion(key, allowed)
        } else {
            format!(
                " (only {} lights have it); a {} light has: {}",
                owners.join(" and "),
                ty.name(),
                list(allowed)
            )
        };
        r.error(
            &path.key(key),
            format!("unknown field `{key}` for a {} light{tail}", ty.name()),
        );
    }
}

fn read_attenuation(r: &mut Reader, v: &Value, path: &Path) -> Option<Attenuation> {
    let m = r.object(v, path, &shape("an attenuation", Attenuation::FIELDS))?;
    r.check_keys(m, path, Attenuation::FIELDS, "an attenuation");
    let before = r.error_count();
    let d = Attenuation::default();
    let coefficient = |r: &mut Reader, v: &Value, p: &Path| r.number(v, p, Bounds::NON_NEGATIVE);
    let a = Attenuation {
        constant: r.field(m, path, "constant", d.constant, coefficient),
        linear: r.field(m, path, "linear", d.linear, coefficient),
        quadratic: r.field(m, path, "quadratic", d.quadratic, coefficient),
    };
    if r.error_count() == before && a.constant == 0.0 && a.linear == 0.0 && a.quadratic == 0.0 {
        r.error(
            path,
            "expected at least one of constant, linear, quadratic > 0, got all 0 \
             (the light would be infinitely bright)",
        );
        return None;
    }
    Some(a)
}

// ---- Materials and textures ----------------------------------------------------------------

fn read_materials(r: &mut Reader, v: &Value, path: &Path) -> Option<BTreeMap<String, Material>> {
    let m = r.object(v, path, "a map from material name to material")?;
    if m.len() > MAX_MATERIALS {
        r.error(
            path,
            format!("at most {MAX_MATERIALS} materials, got {}", m.len()),
        );
    }
    let mut out = BTreeMap::new();
    for (name, v) in m {
        let p = path.key(name);
        let chars = name.chars().count();
        if chars == 0 || chars > MAX_NAME_CHARS {
            r.error(
                &p,
                format!(
                    "expected a material name of 1 to {MAX_NAME_CHARS} characters, got {chars}"
                ),
            );
        }
        // Inserted even when wrong, so objects naming it do not add a second, echoing error.
        out.insert(name.clone(), read_material(r, v, &p));
    }
    Some(out)
}

fn read_material(r: &mut Reader, v: &Value, path: &Path) -> Material {
    let Some(m) = r.object(v, path, "a material") else {
        return DEFAULT_MATERIAL;
    };
    r.check_keys(m, path, Material::FIELDS, "a material");
    let d = DEFAULT_MATERIAL;
    let unit = |r: &mut Reader, v: &Value, p: &Path| r.rgb(v, p, Bounds::UNIT);
    Material {
        ka: r.field(m, path, "ka", d.ka, unit),
        kd: r.field(m, path, "kd", d.kd, unit),
        ks: r.field(m, path, "ks", d.ks, unit),
        shininess: r.field(m, path, "shininess", d.shininess, |r, v, p| {
            r.number(v, p, Bounds::Within(0.0, MAX_SHININESS))
        }),
        reflectivity: r.field(m, path, "reflectivity", d.reflectivity, unit),
        diffuse_map: r.optional(m, path, "diffuse_map", read_texture),
        bump_map: r.optional(m, path, "bump_map", read_texture),
        bump_scale: r.field(m, path, "bump_scale", d.bump_scale, |r, v, p| {
            r.number(v, p, Bounds::Coordinate)
        }),
        normal_map: r.optional(m, path, "normal_map", read_texture),
        double_sided: r.field(m, path, "double_sided", d.double_sided, Reader::boolean),
        emission: r.field(m, path, "emission", d.emission, |r, v, p| {
            r.rgb(v, p, Bounds::Radiance)
        }),
        emission_map: r.optional(m, path, "emission_map", read_texture),
    }
}

const FILTERS: &[(&str, Filter)] = &[("linear", Filter::Linear), ("nearest", Filter::Nearest)];

fn read_texture(r: &mut Reader, v: &Value, path: &Path) -> Option<Texture> {
    let src = |r: &mut Reader, v: &Value, p: &Path| {
        let s = r.string(v, p, "a texture source")?;
        match check_texture_src(s) {
            Ok(()) => Some(s.to_owned()),
            Err(message) => {
                r.error(p, message);
                None
            }
        }
    };
    match v {
        Value::String(_) => src(r, v, path).map(Texture::new),
        Value::Object(m) => {
            r.check_keys(m, path, Texture::FIELDS, "a texture");
            let src = r.required(
                m,
                path,
                "src",
                "a texture source such as \"builtin:checker\"",
                src,
            );
            let filter = r.field(m, path, "filter", Filter::Linear, |r, v, p| {
                r.choice(v, p, "texture filter", FILTERS)
            });
            let mipmaps = r.field(m, path, "mipmaps", true, Reader::boolean);
            Some(Texture {
                src: src?,
                filter,
                mipmaps,
            })
        }
        other => {
            let keys: Vec<String> = Texture::FIELDS.iter().map(|k| format!("\"{k}\"")).collect();
            r.error(
                path,
                format!(
                    "expected a texture: a source string such as \"builtin:checker\" or \
                     {{{}}}, got {}",
                    keys.join(", "),
                    describe(other)
                ),
            );
            None
        }
    }
}

// ---- Objects -------------------------------------------------------------------------------

fn read_objects(
    r: &mut Reader,
    v: &Value,
    path: &Path,
    materials: Option<&BTreeMap<String, Material>>,
) -> Vec<Object> {
    let Some(items) = r.array(v, path, "an array of objects") else {
        return Vec::new();
    };
    if items.len() > MAX_OBJECTS {
        r.error(
            path,
            format!("at most {MAX_OBJECTS} objects, got {}", items.len()),
        );
    }
    let objects: Vec<Object> = items
        .iter()
        .enumerate()
        .map(|(i, v)| read_object(r, v, &path.index(i), materials))
        .collect();
    let triangles: u64 = objects
        .iter()
        .map(|o| o.mesh.triangle_count())
        .fold(0, u64::saturating_add);
    if triangles > MAX_TRIANGLES {
        r.error(
            path,
            format!(
                "the scene has {triangles} triangles; at most {MAX_TRIANGLES} are allowed in total \
                 (a sphere or torus makes 2·segments·rings, a plane 2·subdivisions², a cube 12)"
            ),
        );
    }
    objects
}

const SHADINGS: &[(&str, ShadingChoice)] = &[
    ("flat", ShadingChoice::Method(Shading::Flat)),
    ("gouraud", ShadingChoice::Method(Shading::Gouraud)),
    ("phong", ShadingChoice::Method(Shading::Phong)),
    ("auto", ShadingChoice::Auto),
];

fn read_object(
    r: &mut Reader,
    v: &Value,
    path: &Path,
    materials: Option<&BTreeMap<String, Material>>,
) -> Object {
    let fallback = Object {
        mesh: DEFAULT_SPHERE,
        material: MaterialRef::default(),
        transform: Transform::default(),
        shading: None,
    };
    let Some(m) = r.object(v, path, &shape("an object", Object::FIELDS)) else {
        return fallback;
    };
    r.check_keys(m, path, Object::FIELDS, "an object");
    let mesh = r
        .required(
            m,
            path,
            "mesh",
            "a mesh such as {\"sphere\": {}}",
            read_mesh,
        )
        .unwrap_or(DEFAULT_SPHERE);
    let material = r.field(m, path, "material", MaterialRef::default(), |r, v, p| {
        read_material_ref(r, v, p, materials)
    });
    let transform = r.field(m, path, "transform", Transform::default(), read_transform);
    check_reach(r, &mesh, &transform, path);
    let shading = r.optional(m, path, "shading", |r, v, p| {
        r.choice(v, p, "shading method", SHADINGS)
    });
    Object {
        mesh,
        material,
        transform,
        shading,
    }
}

/// Every point of a placed mesh stays within ±[`MAX_COORDINATE`] of the origin (its size times
/// its largest scale factor, plus its translation), so that no distance overflows f32 when it
/// is squared: each number can be in range and their product not.
fn check_reach(r: &mut Reader, mesh: &Mesh, transform: &Transform, path: &Path) {
    let Some(extent) = mesh.extent() else {
        return;
    };
    let scale = transform.scale.iter().fold(0.0f64, |m, s| m.max(s.abs()));
    let offset = transform
        .translate
        .iter()
        .map(|c| c * c)
        .sum::<f64>()
        .sqrt();
    let reach = offset + scale * extent;
    if reach > MAX_COORDINATE {
        r.error(
            &path.key("transform"),
            format!(
                "expected the placed mesh within {:e} of the origin, but its size ({}) times its \
                 scale ({}) plus its translation reaches {:e}: a squared distance that far \
                 overflows f32",
                MAX_COORDINATE,
                format_f64(extent),
                format_f64(scale),
                reach
            ),
        );
    }
}

fn read_material_ref(
    r: &mut Reader,
    v: &Value,
    path: &Path,
    materials: Option<&BTreeMap<String, Material>>,
) -> Option<MaterialRef> {
    match v {
        Value::Object(_) => Some(MaterialRef::Inline(read_material(r, v, path))),
        Value::String(name) => {
            let Some(materials) = materials else {
                return Some(MaterialRef::Named(name.clone()));
            };
            if materials.contains_key(name) {
                return Some(MaterialRef::Named(name.clone()));
            }
            let names: Vec<&str> = materials.keys().map(String::as_str).collect();
            let shown = truncate(name, 48);
            let message = match nearest(name, &names) {
                Some(near) => format!("unknown material `{shown}`; did you mean `{near}`?"),
                None if names.is_empty() => {
                    format!("unknown material `{shown}`; the scene's `materials` defines none")
                }
                None if names.len() <= 12 => {
                    format!(
                        "unknown material `{shown}`; `materials` defines: {}",
                        list(&names)
                    )
                }
                None => format!("unknown material `{shown}`; it is not a key of `materials`"),
            };
            r.error(path, message);
            None
        }
        other => {
            r.error(
                path,
                format!(
                    "expected a material name (a key of `materials`) or an inline material \
                     object, got {}",
                    describe(other)
                ),
            );
            None
        }
    }
}

const SEGMENTS_WHY: &str = "segment and ring counts are bounded";

fn read_mesh(r: &mut Reader, v: &Value, path: &Path) -> Option<Mesh> {
    let what = format!("a mesh: an object with one key of {}", list(Mesh::KINDS));
    let m = r.object(v, path, &what)?;
    r.check_keys(m, path, Mesh::KINDS, "a mesh");
    let kinds: Vec<&str> = Mesh::KINDS
        .iter()
        .copied()
        .filter(|k| m.contains_key(*k))
        .collect();
    if m.is_empty() {
        r.error(
            path,
            format!(
                "expected exactly one of {}, got an empty object",
                list(Mesh::KINDS)
            ),
        );
    }
    if kinds.len() > 1 {
        r.error(
            path,
            format!(
                "expected exactly one mesh kind, got {}: {}",
                kinds.len(),
                list(&kinds)
            ),
        );
    }
    // Every kind present is read, so its own mistakes are reported too.
    let meshes: Vec<Option<Mesh>> = kinds
        .iter()
        .filter_map(|kind| m.get(*kind).map(|v| (*kind, v)))
        .map(|(kind, v)| read_mesh_kind(r, kind, v, &path.key(kind)))
        .collect();
    match meshes.as_slice() {
        [one] => one.clone(),
        _ => None,
    }
}

fn read_mesh_kind(r: &mut Reader, kind: &str, v: &Value, path: &Path) -> Option<Mesh> {
    let segments = |r: &mut Reader, v: &Value, p: &Path| {
        r.integer(v, p, MIN_SEGMENTS, MAX_SEGMENTS, SEGMENTS_WHY)
    };
    let extent = Bounds::AboveAtMost(0.0, MAX_COORDINATE);
    let positive = |r: &mut Reader, v: &Value, p: &Path| r.number(v, p, extent);
    let keys = Mesh::fields_of(kind);
    match kind {
        "sphere" => {
            let m = r.object(v, path, &shape("a sphere", keys))?;
            r.check_keys(m, path, keys, "a sphere");
            let Mesh::Sphere {
                radius,
                segments: s,
                rings,
            } = DEFAULT_SPHERE
            else {
                return None;
            };
            Some(Mesh::Sphere {
                radius: r.field(m, path, "radius", radius, positive),
                segments: r.field(m, path, "segments", s, segments),
                rings: r.field(m, path, "rings", rings, segments),
            })
        }
        "plane" => {
            let m = r.object(v, path, &shape("a plane", keys))?;
            r.check_keys(m, path, keys, "a plane");
            let Mesh::Plane { size, subdivisions } = DEFAULT_PLANE else {
                return None;
            };
            Some(Mesh::Plane {
                size: r.field(m, path, "size", size, |r, v, p| {
                    r.numbers(v, p, "a size [sx, sz]", extent)
                }),
                subdivisions: r.field(m, path, "subdivisions", subdivisions, |r, v, p| {
                    r.integer(v, p, 1, MAX_SUBDIVISIONS, "subdivisions are bounded")
                }),
            })
        }
        "cube" => {
            let m = r.object(v, path, &shape("a cube", keys))?;
            r.check_keys(m, path, keys, "a cube");
            let Mesh::Cube { size } = DEFAULT_CUBE else {
                return None;
            };
            Some(Mesh::Cube {
                size: r.field(m, path, "size", size, positive),
            })
        }
        "torus" => {
            let m = r.object(v, path, &shape("a torus", keys))?;
            r.check_keys(m, path, keys, "a torus");
            let Mesh::Torus {
                major,
                minor,
                segments: s,
                rings,
            } = DEFAULT_TORUS
            else {
                return None;
            };
            let major_v = r.field_or(m, path, "major", major, positive);
            let minor_v = r.field_or(m, path, "minor", minor, positive);
            if let (Some(major), Some(minor)) = (major_v, minor_v) {
                if minor >= major {
                    r.error(
                        &path.key("minor"),
                        format!(
                            "expected minor < major ({}), got {} (the tube would pass through the axis)",
                            format_f64(major),
                            format_f64(minor)
                        ),
                    );
                }
            }
            Some(Mesh::Torus {
                major: major_v.unwrap_or(major),
                minor: minor_v.unwrap_or(minor),
                segments: r.field(m, path, "segments", s, segments),
                rings: r.field(m, path, "rings", rings, segments),
            })
        }
        "gltf" => {
            let src = r.string(v, path, "a glTF source such as \"asset:ID\"")?;
            match check_gltf_src(src) {
                Ok(()) => Some(Mesh::Gltf(src.to_owned())),
                Err(message) => {
                    r.error(path, message);
                    None
                }
            }
        }
        "triangles" => read_triangles(r, v, path).map(Mesh::Triangles),
        _ => None,
    }
}

fn read_triangles(r: &mut Reader, v: &Value, path: &Path) -> Option<TriangleMesh> {
    let m = r.object(v, path, &shape("a triangle mesh", TriangleMesh::FIELDS))?;
    r.check_keys(m, path, TriangleMesh::FIELDS, "a triangle mesh");
    let positions = r.required(m, path, "positions", "an array of [x, y, z]", |r, v, p| {
        let items = r.array(v, p, "an array of positions [x, y, z]")?;
        if items.len() < 3 {
            r.error(
                p,
                format!("expected at least 3 positions, got {}", items.len()),
            );
        }
        points::<3>(r, items, p, "a position [x, y, z]")
    });
    let count = positions.as_ref().map(Vec::len);
    let per_vertex = |what: &'static str, r: &mut Reader, items: &[Value], p: &Path| {
        if let Some(n) = count {
            if items.len() != n {
                r.error(
                    p,
                    format!(
                        "expected {n} {what} (one per position), got {}",
                        items.len()
                    ),
                );
            }
        }
    };
    let normals = r.optional(m, path, "normals", |r, v, p| {
        let items = r.array(v, p, "an array of normals [x, y, z]")?;
        per_vertex("normals", r, items, p);
        points::<3>(r, items, p, "a normal [x, y, z]")
    });
    let uvs = r.optional(m, path, "uvs", |r, v, p| {
        let items = r.array(v, p, "an array of uvs [u, v]")?;
        per_vertex("uvs", r, items, p);
        points::<2>(r, items, p, "a uv [u, v]")
    });
    let indices = r.optional(m, path, "indices", |r, v, p| {
        let items = r.array(v, p, "an array of vertex indices")?;
        if items.len() % 3 != 0 {
            r.error(
                p,
                format!(
                    "expected a multiple of 3 indices (three a triangle), got {}",
                    items.len()
                ),
            );
        }
        let max = u32::try_from(count?.checked_sub(1)?).ok()?;
        let why = format!("an index into positions, which has {} entries", count?);
        let mut out = Vec::with_capacity(items.len());
        let mut ok = true;
        for (i, item) in items.iter().enumerate() {
            match r.integer(item, &p.index(i), 0, max, &why) {
                Some(x) => out.push(x),
                None => ok = false,
            }
        }
        ok.then_some(out)
    });
    if let (None, Some(n)) = (m.get("indices").filter(|v| !v.is_null()), count) {
        if n >= 3 && n % 3 != 0 {
            r.error(
                &path.key("positions"),
                format!(
                    "expected a multiple of 3 positions (without indices every three make a \
                     triangle), got {n}"
                ),
            );
        }
    }
    Some(TriangleMesh {
        positions: positions?,
        normals,
        uvs,
        indices,
    })
}

/// An array of `N`-tuples of finite numbers, each error at its own index.
fn points<const N: usize>(
    r: &mut Reader,
    items: &[Value],
    path: &Path,
    what: &str,
) -> Option<Vec<[f64; N]>> {
    let mut out = Vec::with_capacity(items.len());
    let mut ok = true;
    for (i, item) in items.iter().enumerate() {
        match r.numbers::<N>(item, &path.index(i), what, Bounds::Coordinate) {
            Some(x) => out.push(x),
            None => ok = false,
        }
    }
    ok.then_some(out)
}

fn read_transform(r: &mut Reader, v: &Value, path: &Path) -> Option<Transform> {
    let m = r.object(v, path, &shape("a transform", Transform::FIELDS))?;
    r.check_keys(m, path, Transform::FIELDS, "a transform");
    let d = Transform::default();
    Some(Transform {
        translate: r.field(m, path, "translate", d.translate, Reader::vec3),
        rotate_deg: r.field(m, path, "rotate_deg", d.rotate_deg, |r, v, p| {
            r.numbers(v, p, "angles in degrees [rx, ry, rz]", Bounds::Finite)
        }),
        scale: r.field(m, path, "scale", d.scale, |r, v, p| match v {
            Value::Number(_) => r.number(v, p, Bounds::Coordinate).map(|s| [s; 3]),
            _ => r.numbers(
                v,
                p,
                "a scale: a number or [sx, sy, sz]",
                Bounds::Coordinate,
            ),
        }),
    })
}

// ---- Environment, render settings, shader --------------------------------------------------

const PROJECTIONS: &[(&str, Projection)] = &[
    ("equirect", Projection::Equirect),
    ("sphere", Projection::Sphere),
];

fn read_environment(r: &mut Reader, v: &Value, path: &Path) -> Option<Environment> {
    let what = shape("an environment", Environment::FIELDS) + " or null";
    let m = r.object(v, path, &what)?;
    r.check_keys(m, path, Environment::FIELDS, "`environment`");
    let map = r.required(
        m,
        path,
        "map",
        "a texture such as \"builtin:environment\"",
        read_texture,
    );
    let projection = r.field(m, path, "projection", Projection::Equirect, |r, v, p| {
        r.choice(v, p, "projection", PROJECTIONS)
    });
    let intensity = r.field(m, path, "intensity", 1.0, |r, v, p| {
        r.number(v, p, Bounds::Radiance)
    });
    let background = r.field(m, path, "background", false, Reader::boolean);
    Some(Environment {
        map: map?,
        projection,
        intensity,
        background,
    })
}

const SPECULARS: &[(&str, SpecularModel)] = &[
    ("phong", SpecularModel::Phong),
    ("blinn", SpecularModel::Blinn),
];
const ENCODINGS: &[(&str, Encoding)] = &[("srgb", Encoding::Srgb), ("linear", Encoding::Linear)];

fn read_render(r: &mut Reader, v: &Value, path: &Path) -> Option<RenderSettings> {
    let m = r.object(v, path, &shape("render settings", RenderSettings::FIELDS))?;
    r.check_keys(m, path, RenderSettings::FIELDS, "`render`");
    let d = RenderSettings::default();
    Some(RenderSettings {
        shading: r.field(m, path, "shading", d.shading, |r, v, p| {
            r.choice(v, p, "shading method", SHADINGS)
        }),
        specular: r.field(m, path, "specular", d.specular, |r, v, p| {
            r.choice(v, p, "specular model", SPECULARS)
        }),
        msaa: r.field(m, path, "msaa", d.msaa, |r, v, p| match v.as_f64() {
            Some(x) if x == 1.0 || x == 4.0 => Some(x as u32),
            _ => {
                r.error(
                    p,
                    format!("expected 1 or 4 (samples per pixel), got {}", describe(v)),
                );
                None
            }
        }),
        encoding: r.field(m, path, "encoding", d.encoding, |r, v, p| {
            r.choice(v, p, "encoding", ENCODINGS)
        }),
        // The mean FLIP of a frame lies in 0..=1; 0 would ask for an exact match no
        // rasteriser gives.
        error_budget: r.field(m, path, "error_budget", d.error_budget, |r, v, p| {
            r.number(v, p, Bounds::AboveAtMost(0.0, 1.0))
        }),
    })
}

fn read_shader(r: &mut Reader, v: &Value, path: &Path) -> Option<CustomShader> {
    let m = r.object(v, path, "a shader {\"wgsl\": source} or null")?;
    r.check_keys(m, path, CustomShader::FIELDS, "`shader`");
    let wgsl = r.required(m, path, "wgsl", "the WGSL source as a string", |r, v, p| {
        let s = r.string(v, p, "WGSL source")?;
        if s.is_empty() {
            r.error(p, "expected WGSL source, got an empty string (use `\"shader\": null` for the built-in shading)");
            return None;
        }
        if s.len() > MAX_SHADER_BYTES {
            r.error(p, format!("expected at most {MAX_SHADER_BYTES} bytes (256 KiB) of WGSL, got {}", s.len()));
            return None;
        }
        Some(s.to_owned())
    })?;
    Some(CustomShader { wgsl })
}

// ---- JSON text without duplicate keys ------------------------------------------------------

/// A `serde_json::Value` whose objects had no repeated key: `{"kd": …, "kd": …}` is an error
/// (serde_json's own `Value` keeps the last silently, which hides a mistake and makes two
/// different texts the same scene).
struct NoDuplicateKeys(Value);

impl<'de> Deserialize<'de> for NoDuplicateKeys {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(StrictVisitor).map(NoDuplicateKeys)
    }
}

struct StrictVisitor;

impl<'de> Visitor<'de> for StrictVisitor {
    type Value = Value;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("any JSON value")
    }
    fn visit_bool<E>(self, b: bool) -> Result<Value, E> {
        Ok(Value::Bool(b))
    }
    fn visit_i64<E>(self, i: i64) -> Result<Value, E> {
        Ok(Value::from(i))
    }
    fn visit_u64<E>(self, u: u64) -> Result<Value, E> {
        Ok(Value::from(u))
    }
    fn visit_f64<E>(self, x: f64) -> Result<Value, E> {
        Ok(serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number))
    }
    fn visit_str<E>(self, s: &str) -> Result<Value, E> {
        Ok(Value::String(s.to_owned()))
    }
    fn visit_string<E>(self, s: String) -> Result<Value, E> {
        Ok(Value::String(s))
    }
    fn visit_unit<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_none<E>(self) -> Result<Value, E> {
        Ok(Value::Null)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Value, A::Error> {
        let mut items = Vec::new();
        while let Some(NoDuplicateKeys(v)) = seq.next_element()? {
            items.push(v);
        }
        Ok(Value::Array(items))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut access: A) -> Result<Value, A::Error> {
        let mut map = Map::new();
        while let Some(key) = access.next_key::<String>()? {
            if map.contains_key(&key) {
                return Err(de::Error::custom(format!(
                    "duplicate key `{}`",
                    truncate(&key, 48)
                )));
            }
            let NoDuplicateKeys(v) = access.next_value()?;
            map.insert(key, v);
        }
        Ok(Value::Object(map))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::model::tests::same_keys;

    #[test]
    fn each_light_type_takes_the_keys_serde_writes_and_color() {
        let attenuation = Attenuation::default();
        let kinds = [
            LightKind::Directional {
                direction: [0.0, -1.0, 0.0],
            },
            LightKind::Point {
                position: [0.0; 3],
                attenuation,
            },
            LightKind::Spot {
                position: [0.0; 3],
                direction: [0.0, -1.0, 0.0],
                cutoff_deg: 30.0,
                exponent: 1.0,
                attenuation,
            },
        ];
        let types = [LightType::Directional, LightType::Point, LightType::Spot];
        let written = |kind: &LightKind| {
            serde_json::to_value(Light {
                diffuse: [1.0; 3],
                specular: [1.0; 3],
                kind: kind.clone(),
            })
            .expect("a light serialises")
        };
        for (kind, ty) in kinds.iter().zip(types) {
            assert_eq!(kind.type_name(), ty.name());
            assert!(LIGHT_TYPES.contains(&(ty.name(), ty)), "{}", ty.name());
            // `color` is read, never written: it stands for diffuse and specular together.
            let keys: Vec<&str> = ty
                .keys()
                .iter()
                .copied()
                .filter(|&k| k != "color")
                .collect();
            assert_eq!(keys.len() + 1, ty.keys().len(), "{}: color once", ty.name());
            assert_eq!(same_keys(&keys, &written(kind)), Ok(()), "{}", ty.name());
        }
        let names: Vec<&str> = LIGHT_TYPES.iter().map(|(name, _)| *name).collect();
        assert_eq!(names, LightKind::KINDS);
        // Negative control: a spot light's keys are not a point light's.
        let spot: Vec<&str> = LightType::Spot
            .keys()
            .iter()
            .copied()
            .filter(|&k| k != "color")
            .collect();
        assert!(same_keys(&spot, &written(&kinds[1])).is_err());
    }
}
