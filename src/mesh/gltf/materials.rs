//! Materials: the part of a glTF material the scene format maps, and the images of its textures
//! (embedded PNGs and JPEGs, checked by their headers).

use super::{count_of, invalid, unsupported, EmbeddedImage, GltfError, GltfMaterial, Importer};
use crate::scene::source::AssetSource;
use crate::texture::{image_size, ImageFormat, TextureError};
use gltf::json::extensions::texture::TextureTransform;

const TRANSFORM: &str = "KHR_texture_transform";

/// KHR_texture_transform as the affine map uv' = T · R · S · uv, rows of a 2 × 3 matrix:
/// T translates by `offset`, R = [[cos r, sin r], [−sin r, cos r]] rotates by `rotation`,
/// S scales by `scale` (the extension's own statement of it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform(pub [[f64; 3]; 2]);

/// Each material's `normalTexture.extensions.KHR_texture_transform` (as JSON, for the typed
/// `TextureTransform` to read), in material order: a second, narrow pass over the JSON that
/// keeps nothing else (serde skips every other field), instead of gltf-json's `extensions`
/// feature, which would carry every unknown extension of every object (and cost the browser's
/// download some 30 KB of deserialisers).
pub(super) fn normal_texture_transforms(
    json_bytes: &[u8],
) -> Result<Vec<Option<serde_json::Value>>, GltfError> {
    #[derive(serde::Deserialize)]
    struct Root {
        #[serde(default)]
        materials: Vec<Material>,
    }
    #[derive(serde::Deserialize)]
    struct Material {
        #[serde(rename = "normalTexture")]
        normal_texture: Option<Normal>,
    }
    #[derive(serde::Deserialize)]
    struct Normal {
        extensions: Option<Extensions>,
    }
    #[derive(serde::Deserialize)]
    struct Extensions {
        #[serde(rename = "KHR_texture_transform")]
        transform: Option<serde_json::Value>,
    }
    let root: Root =
        serde_json::from_slice(json_bytes).map_err(|e| GltfError::Json(e.to_string()))?;
    Ok(root
        .materials
        .into_iter()
        .map(|m| m.normal_texture.and_then(|n| n.extensions?.transform))
        .collect())
}

fn checked_transform(t: Option<&TextureTransform>, path: &str) -> Result<UvTransform, GltfError> {
    let transform = UvTransform::of(t);
    if transform.is_finite() {
        Ok(transform)
    } else {
        Err(invalid(
            format!("{path}.extensions.{TRANSFORM}"),
            "offset, rotation and scale must be finite",
        ))
    }
}

impl UvTransform {
    pub const IDENTITY: UvTransform = UvTransform([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);

    fn of(t: Option<&TextureTransform>) -> Self {
        let Some(t) = t else {
            return Self::IDENTITY;
        };
        let [ox, oy] = t.offset.0.map(f64::from);
        let [sx, sy] = t.scale.0.map(f64::from);
        let (sin, cos) = f64::from(t.rotation.0).sin_cos();
        UvTransform([[cos * sx, sin * sy, ox], [-sin * sx, cos * sy, oy]])
    }

    pub fn apply(&self, uv: [f32; 2]) -> [f32; 2] {
        let [u, v] = uv.map(f64::from);
        let [a, b] = self.0;
        [
            (a[0] * u + a[1] * v + a[2]) as f32,
            (b[0] * u + b[1] * v + b[2]) as f32,
        ]
    }

    fn is_identity(&self) -> bool {
        self.same_as(&Self::IDENTITY)
    }

    fn same_as(&self, other: &Self) -> bool {
        self.0
            .iter()
            .flatten()
            .zip(other.0.iter().flatten())
            .all(|(a, b)| (a - b).abs() <= 1e-9)
    }

    fn is_finite(&self) -> bool {
        self.0.iter().flatten().all(|x| x.is_finite())
    }
}
use std::borrow::Cow;
use std::sync::Arc;

impl Importer<'_> {
    pub(super) fn material(&mut self, index: usize, path: &str) -> Result<GltfMaterial, GltfError> {
        if let Some(m) = self.materials.get(&index) {
            return Ok(m.clone());
        }
        let root = self.root;
        let m = root.materials.get(index).ok_or_else(|| {
            invalid(
                path,
                format!(
                    "names material {index}, but the asset has {}",
                    count_of(root.materials.len(), "material")
                ),
            )
        })?;
        let here = format!("materials[{index}]");
        let pbr = &m.pbr_metallic_roughness;
        let factor = pbr.base_color_factor.0.map(f64::from);
        let base_color = factor.map(|x| x.clamp(0.0, 1.0));
        if factor != base_color {
            self.warn_once(format!(
                "{here}.pbrMetallicRoughness.baseColorFactor: {factor:?} is clamped to [0, 1]"
            ));
        }
        // Each texture with its KHR_texture_transform, if any.
        let mut transforms: Vec<(String, UvTransform)> = Vec::new();
        let base_color_texture = match &pbr.base_color_texture {
            Some(info) => Some(self.texture_info(
                info,
                &format!("{here}.pbrMetallicRoughness.baseColorTexture"),
                &mut transforms,
            )?),
            None => None,
        };
        let (normal_texture, normal_scale) = match &m.normal_texture {
            Some(info) => {
                let scale = f64::from(info.scale);
                if !scale.is_finite() {
                    return Err(invalid(
                        format!("{here}.normalTexture.scale"),
                        "is not finite",
                    ));
                }
                let at = format!("{here}.normalTexture");
                // gltf-json types this extension on textureInfo only; a normalTexture's was
                // read apart from the JSON (`normal_texture_transforms`).
                let raw = self.normal_transforms.get(index).and_then(Option::as_ref);
                let transform = match raw {
                    Some(value) => Some(
                        serde_json::from_value::<TextureTransform>(value.clone()).map_err(|e| {
                            invalid(format!("{at}.extensions.{TRANSFORM}"), e.to_string())
                        })?,
                    ),
                    None => None,
                };
                let tex_coord =
                    self.transform_tex_coord(transform.as_ref(), info.tex_coord, &at)?;
                transforms.push((at.clone(), checked_transform(transform.as_ref(), &at)?));
                let image = self.texture(info.index.value(), tex_coord, &at)?;
                (Some(image), scale)
            }
            None => (None, 1.0),
        };
        let strength = match m
            .extensions
            .as_ref()
            .and_then(|e| e.emissive_strength.as_ref())
        {
            Some(s) => {
                let s = f64::from(s.emissive_strength.0);
                if !(s.is_finite() && s >= 0.0) {
                    return Err(invalid(
                        format!(
                            "{here}.extensions.KHR_materials_emissive_strength.emissiveStrength"
                        ),
                        format!("is {s}; expected a finite number ≥ 0"),
                    ));
                }
                s
            }
            None => 1.0,
        };
        let factor = m.emissive_factor.0.map(f64::from);
        if factor.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
            return Err(invalid(
                format!("{here}.emissiveFactor"),
                format!("is {factor:?}; expected three finite numbers ≥ 0"),
            ));
        }
        let emissive = factor.map(|x| x * strength);
        let emissive_texture = match &m.emissive_texture {
            Some(info) if emissive != [0.0; 3] => Some(self.texture_info(
                info,
                &format!("{here}.emissiveTexture"),
                &mut transforms,
            )?),
            // A texture times a zero factor emits nothing: not decoded at all.
            _ => None,
        };
        let unlit = m.extensions.as_ref().is_some_and(|e| e.unlit.is_some());
        // One UV transform per primitive: the vertices' UVs carry it (an affine map of the UVs
        // commutes with interpolation, so baking it is exact). Textures that disagree take the
        // first one's, with a warning.
        let uv_transform = transforms.first().map(|(_, t)| *t);
        if let Some((first, t)) = transforms.first() {
            for (other, u) in &transforms[1..] {
                if !u.same_as(t) {
                    self.warn_once(format!(
                        "{other}: its KHR_texture_transform differs from {first}'s; every \
                         texture of the material uses {first}'s"
                    ));
                }
            }
        }
        let material = GltfMaterial {
            base_color,
            base_color_texture,
            normal_texture,
            normal_scale,
            double_sided: m.double_sided,
            emissive,
            emissive_texture,
            unlit,
            uv_transform: uv_transform.filter(|t| !t.is_identity()),
        };
        self.materials.insert(index, material.clone());
        Ok(material)
    }

    /// A textureInfo's image, with its KHR_texture_transform pushed onto `transforms`.
    fn texture_info(
        &mut self,
        info: &gltf::json::texture::Info,
        at: &str,
        transforms: &mut Vec<(String, UvTransform)>,
    ) -> Result<EmbeddedImage, GltfError> {
        let transform = info
            .extensions
            .as_ref()
            .and_then(|e| e.texture_transform.as_ref());
        let tex_coord = self.transform_tex_coord(transform, info.tex_coord, at)?;
        transforms.push((at.to_string(), checked_transform(transform, at)?));
        self.texture(info.index.value(), tex_coord, at)
    }

    /// The texCoord a texture reads: KHR_texture_transform's override if it has one, else the
    /// textureInfo's; only TEXCOORD_0 is supported.
    fn transform_tex_coord(
        &self,
        transform: Option<&TextureTransform>,
        tex_coord: u32,
        path: &str,
    ) -> Result<u32, GltfError> {
        match transform.and_then(|t| t.tex_coord) {
            Some(0) | None => Ok(tex_coord),
            Some(n) => Err(unsupported(
                format!("{path}.extensions.{TRANSFORM}.texCoord"),
                format!("is {n}; only TEXCOORD_0 is supported"),
            )),
        }
    }

    fn texture(
        &mut self,
        index: usize,
        tex_coord: u32,
        path: &str,
    ) -> Result<EmbeddedImage, GltfError> {
        if tex_coord != 0 {
            return Err(unsupported(
                format!("{path}.texCoord"),
                format!("is {tex_coord}; only TEXCOORD_0 is supported"),
            ));
        }
        let root = self.root;
        let texture = root.textures.get(index).ok_or_else(|| {
            invalid(
                format!("{path}.index"),
                format!(
                    "names texture {index}, but the asset has {}",
                    count_of(root.textures.len(), "texture")
                ),
            )
        })?;
        self.image(texture.source.value(), &format!("textures[{index}].source"))
    }

    fn image(&mut self, index: usize, path: &str) -> Result<EmbeddedImage, GltfError> {
        if let Some(image) = self.images.get(&index) {
            return Ok(image.clone());
        }
        let root = self.root;
        let image = root.images.get(index).ok_or_else(|| {
            invalid(
                path,
                format!(
                    "names image {index}, but the asset has {}",
                    count_of(root.images.len(), "image")
                ),
            )
        })?;
        let here = format!("images[{index}]");
        let (bytes, mime): (Cow<[u8]>, Option<&str>) = match (&image.uri, image.buffer_view) {
            (Some(uri), _) => {
                let Some(AssetSource::Data { mime, base64 }) = AssetSource::parse(uri) else {
                    return Err(invalid(
                        format!("{here}.uri"),
                        "expected a base64 data URI (`data:image/png;base64,…`)",
                    ));
                };
                let bytes = AssetSource::Data { mime, base64 }.decode().ok_or_else(|| {
                    invalid(
                        format!("{here}.uri"),
                        "the data URI's payload is not valid base64",
                    )
                })?;
                (Cow::Owned(bytes), Some(mime))
            }
            (None, Some(view)) => {
                let (bytes, _) = self.view_bytes(view.value(), &format!("{here}.bufferView"))?;
                (
                    Cow::Borrowed(bytes),
                    image.mime_type.as_ref().map(|m| m.0.as_str()),
                )
            }
            (None, None) => {
                return Err(invalid(here, "has neither a uri nor a bufferView"));
            }
        };
        let claimed = mime.map(|m| ImageFormat::from_mime(m).ok_or(m));
        if let Some(Err(other)) = claimed {
            return Err(unsupported(
                here,
                format!("only PNG and JPEG images are supported (this one is {other})"),
            ));
        }
        let (format, width, height) = image_size(&bytes).map_err(|e| match e {
            TextureError::NotAnImage => unsupported(
                &here,
                "is neither a PNG nor a JPEG image (no signature of either); only PNG and JPEG \
                 images are supported",
            ),
            other => invalid(&here, other.to_string()),
        })?;
        let mismatch = claimed.and_then(Result::ok).filter(|c| *c != format);
        let max = self.limits.max_image_side;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(invalid(
                here,
                format!(
                    "the {} is {width}×{height}; each side must be in 1..={max}",
                    format.name()
                ),
            ));
        }
        let image = EmbeddedImage {
            bytes: Arc::from(bytes.into_owned()),
            format,
            width,
            height,
        };
        if let Some(claimed) = mismatch {
            self.warn_once(format!(
                "{here}: the mimeType says {} but the bytes are a {}; decoded as {}",
                claimed.mime(),
                format.name(),
                format.name()
            ));
        }
        self.images.insert(index, image.clone());
        Ok(image)
    }
}
