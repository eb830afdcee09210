//! Map lookups ready for the tracer: the environment (E along a direction) and a material's
//! maps resolved to mip chains (diffuse, emission, and the bump or normal map that perturbs the
//! shading normal), with λ of a chain for the uv steps to the neighbouring pixels.

use crate::scene::{Filter, Material, Projection};
use crate::texture::{
    env_direction_to_uv, lod, sample_level, Address, ColorSpace, MipChain, TextureSet,
};
use glam::{DMat3, DVec3};
use std::sync::Arc;

/// The scene's environment, ready to look up: E(R) = intensity · the map's level 0, bilinear,
/// repeat in u and clamped in v (equirect) or clamped in both (sphere).
pub(super) struct EnvironmentLookup {
    pub(super) chain: Arc<MipChain>,
    pub(super) projection: Projection,
    pub(super) intensity: f64,
    pub(super) background: bool,
    pub(super) world_to_view: DMat3,
}

impl EnvironmentLookup {
    /// intensity · E in world direction `r` (any length), linear RGB.
    pub(super) fn radiance(&self, r: DVec3) -> DVec3 {
        let Some(level) = self.chain.levels.first() else {
            return DVec3::ZERO;
        };
        let uv = env_direction_to_uv(r.to_array(), self.projection, self.world_to_view);
        let address = match self.projection {
            Projection::Equirect => [Address::Repeat, Address::ClampToEdge],
            Projection::Sphere => [Address::ClampToEdge, Address::ClampToEdge],
        };
        let [red, green, blue, _] =
            sample_level(level, self.chain.space, Filter::Linear, address, uv);
        self.intensity * DVec3::new(red, green, blue)
    }
}

/// A material's maps, resolved: the chains to sample and how.
#[derive(Default)]
pub(super) struct ObjectMaps {
    pub(super) diffuse: Option<(Arc<MipChain>, Filter)>,
    /// The emission map, when k_e ≠ 0 (a map times zero emits nothing).
    pub(super) emission: Option<(Arc<MipChain>, Filter)>,
    pub(super) surface: SurfacePerturbation,
}

/// What perturbs the shading normal. A material with both maps uses the normal map, as the
/// GPU does (the scene warns).
#[derive(Default)]
pub(super) enum SurfacePerturbation {
    #[default]
    None,
    Bump {
        chain: Arc<MipChain>,
        filter: Filter,
        scale: f64,
    },
    Normal {
        chain: Arc<MipChain>,
        filter: Filter,
        xy_scale: f64,
    },
}

impl ObjectMaps {
    pub(super) fn of(material: &Material, normal_scale: f64, textures: &TextureSet) -> Self {
        let chain = |tex: &crate::scene::Texture, space| textures.get(tex, space).cloned();
        let diffuse = material
            .diffuse_map
            .as_ref()
            .and_then(|tex| chain(tex, ColorSpace::Srgb).map(|c| (c, tex.filter)));
        let normal = material.normal_map.as_ref().and_then(|tex| {
            chain(tex, ColorSpace::Linear).map(|c| SurfacePerturbation::Normal {
                chain: c,
                filter: tex.filter,
                xy_scale: normal_scale,
            })
        });
        let bump = || {
            material.bump_map.as_ref().and_then(|tex| {
                chain(tex, ColorSpace::Linear).map(|c| SurfacePerturbation::Bump {
                    chain: c,
                    filter: tex.filter,
                    scale: material.bump_scale,
                })
            })
        };
        let emission = material
            .emission_map
            .as_ref()
            .filter(|_| material.emission != [0.0; 3])
            .and_then(|tex| chain(tex, ColorSpace::Srgb).map(|c| (c, tex.filter)));
        Self {
            diffuse,
            emission,
            surface: normal.or_else(bump).unwrap_or_default(),
        }
    }

    pub(super) fn any(&self) -> bool {
        self.diffuse.is_some()
            || self.emission.is_some()
            || !matches!(self.surface, SurfacePerturbation::None)
    }

    /// Whether λ is needed: only the diffuse and emission maps have mip levels to choose from
    /// (bump and normal maps are sampled at level 0).
    pub(super) fn needs_lod(&self) -> bool {
        self.diffuse.is_some() || self.emission.is_some()
    }
}

/// λ of a chain for the uv steps to the neighbouring pixels.
pub(super) fn chain_lod(chain: &MipChain, steps: [[f64; 2]; 2]) -> f64 {
    match chain.levels.first() {
        Some(level) => lod(steps[0], steps[1], level.width, level.height),
        None => 0.0,
    }
}

pub(super) const REPEAT: [Address; 2] = [Address::Repeat, Address::Repeat];
