//! Every texture a scene uses, loaded and mip-mapped once.

use super::{AssetLookup, ColorSpace, MipChain, TextureLimits};
use crate::scene::{Scene, SceneError, Texture};
use std::collections::HashMap;
use std::sync::Arc;

/// The mip chains of a scene's textures, keyed by source, mipmaps and colour space.
#[derive(Clone, Debug, Default)]
pub struct TextureSet {
    chains: HashMap<(String, bool, ColorSpace), Arc<MipChain>>,
}

impl TextureSet {
    /// The chain for `tex` read in `space`, if the scene uses it so.
    pub fn get(&self, tex: &Texture, space: ColorSpace) -> Option<&Arc<MipChain>> {
        self.chains.get(&(tex.src.clone(), tex.mipmaps, space))
    }
}

/// Loads every texture of `scene`; errors name the JSON path of each failing texture.
pub fn resolve_scene(
    scene: &Scene,
    assets: &dyn AssetLookup,
    limits: &TextureLimits,
) -> Result<TextureSet, Vec<SceneError>> {
    let _ = (scene, assets, limits);
    todo!()
}
