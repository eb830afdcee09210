//! Every texture a scene uses, loaded, decoded and mip-mapped once per render.

use super::{
    load, mip_chain, AssetLookup, ColorSpace, Level, MipChain, TextureError, TextureLimits,
};
use crate::scene::{Material, MaterialRef, Scene, SceneError, Texture};
use std::collections::HashMap;
use std::sync::Arc;

/// The mip chains of a scene's textures, by source, then by (mipmaps, colour space): what a
/// chain depends on (the filter only changes how it is sampled). A texture used in two colour
/// spaces (say, as a diffuse map and as a bump map) has two chains; a source used twice is
/// decoded once.
#[derive(Clone, Debug, Default)]
pub struct TextureSet {
    chains: HashMap<String, Vec<(bool, ColorSpace, Arc<MipChain>)>>,
}

impl TextureSet {
    /// The chain for `tex` read in `space`, if the scene uses it so ([`load_textures`] loads
    /// diffuse maps and environments as sRGB, bump and normal maps as linear). Allocation-free.
    pub fn get(&self, tex: &Texture, space: ColorSpace) -> Option<&Arc<MipChain>> {
        self.chains
            .get(tex.src.as_str())?
            .iter()
            .find(|(mipmaps, s, _)| *mipmaps == tex.mipmaps && *s == space)
            .map(|(_, _, chain)| chain)
    }

    /// Adds (or replaces) the chain for `tex` in the chain's colour space; for textures that
    /// come from elsewhere than a scene's `Tex` fields (such as a glTF file's images).
    pub fn insert(&mut self, tex: &Texture, chain: MipChain) {
        let space = chain.space;
        let entries = self.chains.entry(tex.src.clone()).or_default();
        entries.retain(|(mipmaps, s, _)| !(*mipmaps == tex.mipmaps && *s == space));
        entries.push((tex.mipmaps, space, Arc::new(chain)));
    }

    /// How many chains the set holds.
    pub fn len(&self) -> usize {
        self.chains.values().map(Vec::len).sum()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every chain with its source, mipmaps flag and colour space (in no particular order).
    pub fn iter(&self) -> impl Iterator<Item = (&str, bool, ColorSpace, &Arc<MipChain>)> {
        self.chains.iter().flat_map(|(src, entries)| {
            entries
                .iter()
                .map(move |(mipmaps, space, chain)| (src.as_str(), *mipmaps, *space, chain))
        })
    }
}

/// The colour space each material map is read in.
pub fn material_maps(material: &Material) -> [(&'static str, Option<&Texture>, ColorSpace); 4] {
    [
        (
            "diffuse_map",
            material.diffuse_map.as_ref(),
            ColorSpace::Srgb,
        ),
        ("bump_map", material.bump_map.as_ref(), ColorSpace::Linear),
        (
            "normal_map",
            material.normal_map.as_ref(),
            ColorSpace::Linear,
        ),
        (
            "emission_map",
            material.emission_map.as_ref(),
            ColorSpace::Srgb,
        ),
    ]
}

/// Loads every texture `scene` names — the maps of every named material and of every inline
/// one, and the environment — under `limits`. All failures are reported together, each at the
/// JSON path of the texture (`materials.brick.diffuse_map`, `objects[2].material.normal_map`,
/// `environment.map`).
pub fn load_textures(
    scene: &Scene,
    assets: &dyn AssetLookup,
    limits: &TextureLimits,
) -> Result<TextureSet, Vec<SceneError>> {
    let mut uses: Vec<(String, &Texture, ColorSpace)> = Vec::new();
    for (name, material) in &scene.materials {
        let base = format!("materials{}", key_path(name));
        for (field, tex, space) in material_maps(material) {
            if let Some(tex) = tex {
                uses.push((format!("{base}.{field}"), tex, space));
            }
        }
    }
    for (i, object) in scene.objects.iter().enumerate() {
        if let MaterialRef::Inline(material) = &object.material {
            for (field, tex, space) in material_maps(material) {
                if let Some(tex) = tex {
                    uses.push((format!("objects[{i}].material.{field}"), tex, space));
                }
            }
        }
    }
    if let Some(env) = &scene.environment {
        uses.push(("environment.map".into(), &env.map, ColorSpace::Srgb));
    }

    let mut decoded: HashMap<&str, Result<Arc<Level>, TextureError>> = HashMap::new();
    let mut set = TextureSet::default();
    let mut errors = Vec::new();
    for (path, tex, space) in uses {
        let level = decoded
            .entry(tex.src.as_str())
            .or_insert_with(|| load(&tex.src, assets, limits).map(Arc::new));
        match level {
            Ok(level) => {
                if set.get(tex, space).is_none() {
                    set.insert(tex, mip_chain(Level::clone(level), space, tex.mipmaps));
                }
            }
            Err(e) => errors.push(SceneError {
                path,
                message: e.to_string(),
            }),
        }
    }
    if errors.is_empty() {
        Ok(set)
    } else {
        Err(errors)
    }
}

/// A material name as a path segment: `.name` for plain keys, `["my shiny"]` otherwise (the
/// scene parser's convention).
fn key_path(name: &str) -> String {
    let plain = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if plain {
        format!(".{name}")
    } else {
        let quoted = serde_json::to_string(name).unwrap_or_else(|_| "\"?\"".into());
        format!("[{quoted}]")
    }
}
