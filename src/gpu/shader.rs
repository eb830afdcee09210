//! Shader specialisation: a scene's pipeline contains only what the scene uses.
//!
//! `shaders/phong.wgsl` is the only WGSL source; [`ShaderKey::wgsl`] prepends a header of
//! `const` declarations (light count and types, specular model, shading method, sidedness,
//! output encoding, and which maps the object's material uses). Constants fold in every backend, so a one-light scene's fragment shader
//! runs one iteration with one light type's code, not sixteen slots of branches.

use crate::scene::{
    Attenuation, Encoding, LightKind, Material, Projection, Scene, Shading, SpecularModel,
    MAX_LIGHTS,
};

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
    pub output: Output,
    pub diffuse_map: bool,
    /// k_e multiplied by an sRGB map (the emission itself is a uniform, added always).
    pub emission_map: bool,
    pub surface: SurfaceMap,
    /// The environment's projection when the material reflects it (k_r ≠ 0 and an
    /// environment exists).
    pub reflection: Option<Projection>,
    /// Whether the interpolated normal is normalised with its guard: the face normal when it
    /// is too short (`safe_normalize`). True unless the renderer knows the object's normals
    /// cannot vanish ([`ShaderKey::without_normal_guard`]); only smooth (`phong`) shading
    /// reads it.
    pub normal_guard: bool,
    /// Whether some point or spot light's 1/(ad² + bd + c) is not the constant 1 (a = b = 0,
    /// c = 1, the scene's default). When none is, the factor is 1 exactly and the shader does
    /// not compute it (`HAS_ATTENUATION`; docs/performance.md#the-attenuation-factor).
    pub attenuated: bool,
}

/// What the fragment shader writes: the scene's encoding of the clamped linear result, or
/// (the NaN/Inf check's float target) the linear result unclamped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Output {
    /// Clamped to [0, 1], then the sRGB transfer function (`render.encoding: "srgb"`).
    Srgb,
    /// Clamped to [0, 1] and written as is: `"linear"`, and every multisampled scene's scene
    /// pass, whose samples the hardware averages in linear light before the encode pass.
    Linear,
    /// The linear result before the clamp, so a NaN or an Inf reaches the float target.
    Unclamped,
}

impl From<Encoding> for Output {
    fn from(encoding: Encoding) -> Self {
        match encoding {
            Encoding::Srgb => Output::Srgb,
            Encoding::Linear => Output::Linear,
        }
    }
}

/// What perturbs the shading normal. A material with both maps uses the normal map (the scene
/// warns); gouraud shading uses neither (it has no per-fragment normal; the scene warns).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SurfaceMap {
    None,
    Bump,
    Normal,
}

impl SurfaceMap {
    pub const ALL: [SurfaceMap; 3] = [SurfaceMap::None, SurfaceMap::Bump, SurfaceMap::Normal];

    pub fn of(material: &Material, shading: Shading) -> Self {
        if shading == Shading::Gouraud {
            SurfaceMap::None
        } else if material.normal_map.is_some() {
            SurfaceMap::Normal
        } else if material.bump_map.is_some() {
            SurfaceMap::Bump
        } else {
            SurfaceMap::None
        }
    }
}

/// The scene-wide part of the key (lights, specular model, encoding).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct LightSet {
    pub count: u8,
    pub has_directional: bool,
    pub has_point: bool,
    pub has_spot: bool,
    /// Some point or spot light attenuates: its (quadratic, linear, constant) is not
    /// (0, 0, 1), so its factor is not 1 ([`ShaderKey::attenuated`]).
    pub attenuated: bool,
}

impl LightSet {
    pub fn of(scene: &Scene) -> Self {
        let has = |name: &str| scene.lights.iter().any(|l| l.kind.type_name() == name);
        let attenuates = |kind: &LightKind| match kind {
            LightKind::Directional { .. } => false,
            LightKind::Point { attenuation, .. } | LightKind::Spot { attenuation, .. } => {
                *attenuation != Attenuation::default()
            }
        };
        Self {
            count: scene.lights.len() as u8,
            has_directional: has("directional"),
            has_point: has("point"),
            has_spot: has("spot"),
            attenuated: scene.lights.iter().any(|l| attenuates(&l.kind)),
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
            attenuated: true,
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
    pub fn new(lights: LightSet, scene: &Scene, shading: Shading, material: &Material) -> Self {
        let reflects = material.reflectivity.iter().any(|&k| k != 0.0);
        Self {
            light_count: lights.count,
            has_directional: lights.has_directional,
            has_point: lights.has_point,
            has_spot: lights.has_spot,
            specular: scene.render.specular,
            shading,
            double_sided: material.double_sided,
            output: scene.render.encoding.into(),
            diffuse_map: material.diffuse_map.is_some(),
            emission_map: material.emission_map.is_some() && material.emission != [0.0; 3],
            surface: SurfaceMap::of(material, shading),
            reflection: scene
                .environment
                .as_ref()
                .filter(|_| reflects)
                .map(|e| e.projection),
            normal_guard: true,
            attenuated: lights.attenuated,
        }
    }

    /// This variant for an object whose interpolated normals can always be normalised as they
    /// are: smooth shading, one sample per pixel (so every fragment interpolates inside its
    /// triangle), a mesh whose normals never vanish ([`crate::mesh::MeshData::normals_never_vanish`])
    /// and a normal matrix that keeps them in f32's range ([`normals_stay_in_range`]). Then the
    /// face normal, computed only as the guard's fallback, is not computed at all
    /// (docs/performance.md#the-fragment-shaders-form). Any other key is returned as it is.
    pub fn without_normal_guard(
        self,
        samples: u32,
        mesh_normals_never_vanish: bool,
        normal_matrix: glam::DMat3,
    ) -> Self {
        let unguarded = self.shading == Shading::Phong
            && samples == 1
            && mesh_normals_never_vanish
            && normals_stay_in_range(normal_matrix);
        Self {
            normal_guard: self.normal_guard && !unguarded,
            ..self
        }
    }

    /// The variant that draws the environment behind the scene (only its background entry
    /// points are used; lights and maps play no part).
    pub fn background(scene: &Scene, projection: Projection) -> Self {
        Self {
            light_count: 0,
            has_directional: false,
            has_point: false,
            has_spot: false,
            specular: SpecularModel::Phong,
            shading: Shading::Phong,
            double_sided: false,
            output: scene.render.encoding.into(),
            diffuse_map: false,
            emission_map: false,
            surface: SurfaceMap::None,
            reflection: Some(projection),
            normal_guard: true,
            attenuated: false,
        }
    }

    /// The built-in shader's fragment entry point for this variant: `fs_lit` when the variant
    /// shades per fragment with no map (it reads only the position and normal, so the other
    /// varyings are not interpolated; docs/performance.md#the-fragment-shaders-form), else
    /// `fs_main`. A custom shader always uses its `fs_main`.
    pub fn fragment_entry(&self) -> &'static str {
        let needs_uv = self.diffuse_map || self.emission_map || self.surface != SurfaceMap::None;
        if self.shading == Shading::Gouraud || needs_uv {
            "fs_main"
        } else {
            "fs_lit"
        }
    }

    pub fn light_slots(&self) -> usize {
        (self.light_count as usize).max(1)
    }

    /// The specialised WGSL: the constant header, then the shared source.
    pub fn wgsl(&self) -> String {
        self.wgsl_with(PHONG_WGSL)
    }

    /// The constant header, then `source` (the built-in shader or the user's own).
    pub fn wgsl_with(&self, source: &str) -> String {
        format!("{}{source}", self.header())
    }

    /// The `const` declarations this variant is specialised on.
    pub fn header(&self) -> String {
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
             const ENCODE_SRGB: bool = {srgb};\n\
             const CLAMP_OUTPUT: bool = {clamp};\n\
             const HAS_DIFFUSE_MAP: bool = {diffuse};\n\
             const HAS_EMISSION_MAP: bool = {emission};\n\
             const SURFACE_MAP: u32 = {surface};\n\
             const REFLECTION: u32 = {reflection};\n\
             const NORMAL_GUARD: bool = {normal_guard};\n\
             const HAS_ATTENUATION: bool = {attenuated};\n\n",
            count = self.light_count,
            slots = self.light_slots(),
            dir = self.has_directional,
            point = self.has_point,
            spot = self.has_spot,
            blinn = self.specular == SpecularModel::Blinn,
            double_sided = self.double_sided,
            srgb = self.output == Output::Srgb,
            clamp = self.output != Output::Unclamped,
            diffuse = self.diffuse_map,
            emission = self.emission_map,
            surface = match self.surface {
                SurfaceMap::None => "SURFACE_NONE",
                SurfaceMap::Bump => "SURFACE_BUMP",
                SurfaceMap::Normal => "SURFACE_NORMAL",
            },
            reflection = match self.reflection {
                None => "REFLECT_NONE",
                Some(Projection::Equirect) => "REFLECT_EQUIRECT",
                Some(Projection::Sphere) => "REFLECT_SPHERE",
            },
            normal_guard = self.normal_guard,
            attenuated = self.attenuated,
        )
    }

    /// Every key the specialiser can produce: light counts 0..=16, each non-empty subset of
    /// light types that the count can hold, both specular models, the three shading methods,
    /// both sidednesses, both encodings, with and without a diffuse map, each surface map
    /// (none under gouraud) and each reflection; with and without an emission map; under
    /// smooth shading, with and without the normal's guard; and where a point or spot light
    /// can be, with and without the attenuation factor.
    pub fn all() -> Vec<ShaderKey> {
        let mut keys = Vec::new();
        for count in 0..=MAX_LIGHTS as u8 {
            for types in 0u8..8 {
                let n_types = types.count_ones() as u8;
                if (count == 0) != (types == 0) || n_types > count {
                    continue;
                }
                for specular in [SpecularModel::Phong, SpecularModel::Blinn] {
                    for shading in Shading::ALL {
                        for double_sided in [false, true] {
                            for output in [Output::Srgb, Output::Linear] {
                                for diffuse_map in [false, true] {
                                    for surface in SurfaceMap::ALL {
                                        if shading == Shading::Gouraud
                                            && surface != SurfaceMap::None
                                        {
                                            continue;
                                        }
                                        for reflection in [
                                            None,
                                            Some(Projection::Equirect),
                                            Some(Projection::Sphere),
                                        ] {
                                            for (emission_map, normal_guard) in [
                                                (false, true),
                                                (true, true),
                                                (false, false),
                                                (true, false),
                                            ] {
                                                if !normal_guard && shading != Shading::Phong {
                                                    continue;
                                                }
                                                // Only point and spot lights attenuate.
                                                let attenuations: &[bool] = if types & 6 != 0 {
                                                    &[false, true]
                                                } else {
                                                    &[false]
                                                };
                                                for &attenuated in attenuations {
                                                    keys.push(ShaderKey {
                                                        light_count: count,
                                                        has_directional: types & 1 != 0,
                                                        has_point: types & 2 != 0,
                                                        has_spot: types & 4 != 0,
                                                        specular,
                                                        shading,
                                                        double_sided,
                                                        output,
                                                        diffuse_map,
                                                        emission_map,
                                                        surface,
                                                        reflection,
                                                        normal_guard,
                                                        attenuated,
                                                    });
                                                }
                                            }
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        keys
    }
}

/// Whether `normal_matrix` (the object's, as the renderer uploads it) keeps a normal between
/// [`crate::mesh::MIN_NORMAL_LENGTH`] / √3 and [`crate::mesh::MAX_NORMAL_LENGTH`] long far from
/// f32's limits: |N n| ≥ σ_min(N) |n|, with σ_min ≥ |det N| / ‖N‖_F², and |N n| ≤ ‖N‖_F |n|.
/// A singular transform (its normal matrix is zero) answers false.
pub fn normals_stay_in_range(normal_matrix: glam::DMat3) -> bool {
    use crate::mesh::{MAX_NORMAL_LENGTH, MIN_NORMAL_LENGTH};
    let cols = normal_matrix.to_cols_array();
    let frobenius_sq: f64 = cols.iter().map(|x| x * x).sum();
    let sigma_min = normal_matrix.determinant().abs() / frobenius_sq;
    let shortest_sq = sigma_min * sigma_min * MIN_NORMAL_LENGTH * MIN_NORMAL_LENGTH / 3.0;
    let longest_sq = frobenius_sq * MAX_NORMAL_LENGTH * MAX_NORMAL_LENGTH;
    // 1e-20 is 1e4 times the shader's MIN_VECTOR_LENGTH_SQ; 1e30 is far under f32's 3.4e38.
    shortest_sq.is_finite() && shortest_sq >= 1e-20 && longest_sq <= 1e30
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DMat3, DVec3};

    #[test]
    fn normals_stay_in_range_under_ordinary_transforms_and_not_under_extreme_ones() {
        let scaled = |s: f64| DMat3::from_diagonal(DVec3::splat(s)).inverse().transpose();
        for (m, what) in [
            (DMat3::IDENTITY, "identity"),
            (scaled(1e-3), "scale 1e-3"),
            (scaled(1e3), "scale 1e3"),
            (DMat3::from_diagonal(DVec3::new(-1.0, 1.0, 1.0)), "a mirror"),
            (
                DMat3::from_rotation_y(0.7) * scaled(2.0),
                "rotated and scaled",
            ),
        ] {
            assert!(normals_stay_in_range(m), "{what}");
        }
        // The controls: a singular transform (its normal matrix is zero), scales so large or
        // small that a normal leaves f32's comfortable range, and a strong squash.
        for (m, what) in [
            (DMat3::ZERO, "singular"),
            (scaled(1e8), "scale 1e8"),
            (scaled(1e-13), "scale 1e-13"),
            (
                DMat3::from_diagonal(DVec3::new(1.0, 1e-9, 1.0)),
                "a 1e-9 squash",
            ),
        ] {
            assert!(!normals_stay_in_range(m), "{what}");
        }
    }
}
