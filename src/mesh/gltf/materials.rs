//! Materials: the part of a glTF material the scene format maps, and the images of its textures
//! (embedded PNGs and JPEGs, checked by their headers).

use super::{count_of, invalid, unsupported, EmbeddedImage, GltfError, GltfMaterial, Importer};
use crate::scene::source::AssetSource;
use crate::texture::{image_size, ImageFormat, TextureError};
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
        let base_color_texture = match &pbr.base_color_texture {
            Some(info) => Some(self.texture(
                info.index.value(),
                info.tex_coord,
                &format!("{here}.pbrMetallicRoughness.baseColorTexture"),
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
                let image = self.texture(
                    info.index.value(),
                    info.tex_coord,
                    &format!("{here}.normalTexture"),
                )?;
                (Some(image), scale)
            }
            None => (None, 1.0),
        };
        let material = GltfMaterial {
            base_color,
            base_color_texture,
            normal_texture,
            normal_scale,
            double_sided: m.double_sided,
        };
        self.materials.insert(index, material.clone());
        Ok(material)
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
        let claimed = mime.map(|m| {
            [ImageFormat::Png, ImageFormat::Jpeg]
                .into_iter()
                .find(|f| m.eq_ignore_ascii_case(f.mime()))
                .ok_or(m)
        });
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
