//! Shader specialisation: a scene's pipeline contains only what the scene uses.
//!
//! `shaders/phong.wgsl` is the only WGSL source; [`ShaderKey::wgsl`] prepends a header of
//! `const` declarations (light count and types, specular model, shading method, sidedness,
//! output encoding). Constants fold in every backend, so a one-light scene's fragment shader
//! runs one iteration with one light type's code, not sixteen slots of branches.

use crate::scene::{Encoding, LightKind, Scene, Shading, SpecularModel, MAX_LIGHTS};

/// The one WGSL source, embedded for both targets.
pub const PHONG_WGSL: &str = include_str!("../../shaders/phong.wgsl");

/// Everything a pipeline is specialised on. Two objects with equal keys share a pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ShaderKey {
    pub light_count: u8,
    pub has_directional: bool,
    pub has_point: bool,
    pub has_spot: bool,
    pub specular: SpecularModel,
    pub shading: Shading,
    pub double_sided: bool,
    pub encoding: Encoding,
}

/// The scene-wide part of the key (lights, specular model, encoding).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct LightSet {
    pub count: u8,
    pub has_directional: bool,
    pub has_point: bool,
    pub has_spot: bool,
}

impl LightSet {
    pub fn of(scene: &Scene) -> Self {
        let has = |name: &str| scene.lights.iter().any(|l| l.kind.type_name() == name);
        Self {
            count: scene.lights.len() as u8,
            has_directional: has("directional"),
            has_point: has("point"),
            has_spot: has("spot"),
        }
    }

    /// The unspecialised shader: sixteen slots, every light type compiled in. Used only to
    /// measure what specialisation buys.
    pub fn general() -> Self {
        Self {
            count: MAX_LIGHTS as u8,
            has_directional: true,
            has_point: true,
            has_spot: true,
        }
    }

    /// Whether this set can draw the lights of `kind` (for the general shader's padding).
    pub fn covers(&self, kind: &LightKind) -> bool {
        match kind {
            LightKind::Directional { .. } => self.has_directional,
            LightKind::Point { .. } => self.has_point,
            LightKind::Spot { .. } => self.has_spot,
        }
    }
}

impl ShaderKey {
    pub fn new(lights: LightSet, scene: &Scene, shading: Shading, double_sided: bool) -> Self {
        Self {
            light_count: lights.count,
            has_directional: lights.has_directional,
            has_point: lights.has_point,
            has_spot: lights.has_spot,
            specular: scene.render.specular,
            shading,
            double_sided,
            encoding: scene.render.encoding,
        }
    }

    pub fn light_slots(&self) -> usize {
        (self.light_count as usize).max(1)
    }

    /// The specialised WGSL: the constant header, then the shared source.
    pub fn wgsl(&self) -> String {
        let shading = match self.shading {
            Shading::Flat => "SHADING_FLAT",
            Shading::Gouraud => "SHADING_GOURAUD",
            Shading::Phong => "SHADING_PHONG",
        };
        format!(
            "// specialised by shadelab: {self:?}\n\
             const LIGHT_COUNT: u32 = {count}u;\n\
             const LIGHT_SLOTS: u32 = {slots}u;\n\
             const HAS_DIRECTIONAL: bool = {dir};\n\
             const HAS_POINT: bool = {point};\n\
             const HAS_SPOT: bool = {spot};\n\
             const SPECULAR_BLINN: bool = {blinn};\n\
             const SHADING: u32 = {shading};\n\
             const DOUBLE_SIDED: bool = {double_sided};\n\
             const ENCODE_SRGB: bool = {srgb};\n\n{PHONG_WGSL}",
            count = self.light_count,
            slots = self.light_slots(),
            dir = self.has_directional,
            point = self.has_point,
            spot = self.has_spot,
            blinn = self.specular == SpecularModel::Blinn,
            double_sided = self.double_sided,
            srgb = self.encoding == Encoding::Srgb,
        )
    }

    /// Every key the specialiser can produce: light counts 0..=16, each non-empty subset of
    /// light types that the count can hold, both specular models, the three shading methods,
    /// both sidednesses and both encodings.
    pub fn all() -> Vec<ShaderKey> {
        let mut keys = Vec::new();
        for count in 0..=MAX_LIGHTS as u8 {
            for types in 0u8..8 {
                let n_types = types.count_ones() as u8;
                if (count == 0) != (types == 0) || n_types > count {
                    continue;
                }
                let lights = LightSet {
                    count,
                    has_directional: types & 1 != 0,
                    has_point: types & 2 != 0,
                    has_spot: types & 4 != 0,
                };
                for specular in [SpecularModel::Phong, SpecularModel::Blinn] {
                    for shading in Shading::ALL {
                        for double_sided in [false, true] {
                            for encoding in [Encoding::Srgb, Encoding::Linear] {
                                keys.push(ShaderKey {
                                    light_count: lights.count,
                                    has_directional: lights.has_directional,
                                    has_point: lights.has_point,
                                    has_spot: lights.has_spot,
                                    specular,
                                    shading,
                                    double_sided,
                                    encoding,
                                });
                            }
                        }
                    }
                }
            }
        }
        keys
    }
}
