//! The view overlay: lines drawn over a scene when the playground asks for them — each mesh's
//! edges (the wireframe), its vertex normals, and a marker for each light (a point light's
//! star, a spot light's cone, a directional light's arrow toward the scene). They are the
//! view's, not the scene's: no scene field asks for them and nothing the lab, the server or
//! Validate measures draws them (docs/playground.md#what-the-view-shows).
//!
//! The lines are built here on the CPU in world space, from the same tessellation the scene
//! pass draws ([`mesh::build`], or the imported data), and drawn by `shaders/overlay.wgsl` in
//! the scene pass after the objects, so they share its depth buffer and its multisampling:
//! edges and normals are depth-tested (pulled toward the eye by [`PULL`] of their distance, so
//! an edge is not lost in the surface it lies on), light markers are drawn over everything.

use crate::mesh::parts::{Geometry, Part};
use crate::mesh::{self, MeshData, MeshError};
use crate::scene::{LightKind, Scene};
use glam::{DMat3, DMat4, DVec3};
use std::borrow::Cow;

/// What the overlay draws; all off by default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct Overlay {
    /// Every triangle's edges.
    pub wireframe: bool,
    /// Every vertex's normal, as the mesh stores it (what Gouraud lights and Phong
    /// interpolates).
    pub normals: bool,
    /// A marker for each light.
    pub lights: bool,
}

impl Overlay {
    /// Whether anything is drawn.
    pub fn any(self) -> bool {
        self.wireframe || self.normals || self.lights
    }
}

/// One end of a line: where (world space) and its colour.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct LineVertex {
    pub position: [f32; 3],
    pub color: [f32; 3],
}

/// The colours. Each channel is 0 or 1, the same value in linear light and in sRGB, so the
/// colour is right whether the scene pass writes linear light (multisampled, encoded after the
/// resolve) or display values.
pub const WIREFRAME_COLOR: [f32; 3] = [0.0, 0.0, 0.0];
pub const NORMAL_COLOR: [f32; 3] = [0.0, 1.0, 1.0];
pub const LIGHT_COLOR: [f32; 3] = [1.0, 1.0, 0.0];

/// Depth-tested lines move this fraction of their distance toward the eye: an edge lies on its
/// triangles, and without the pull it would fight them for the depth test. At 0.3 % a back edge
/// of a sphere (a diameter further away) stays hidden at any distance.
pub const PULL: f64 = 0.003;
/// A vertex normal's drawn length, as a fraction of its object's bounding-box diagonal.
pub const NORMAL_LENGTH: f64 = 0.06;
/// A light marker's size, as a fraction of the scene's bounding-box diagonal.
pub const MARKER_SIZE: f64 = 0.04;
/// At most this many line vertices are drawn (24 bytes each: 48 MB); a finer mesh's overlay
/// is cut there (edges first, then normals), which a person sees as a part-drawn wireframe.
pub const MAX_LINE_VERTICES: usize = 1 << 21;

/// The overlay's lines: depth-tested ones (edges, normals) and ones drawn over everything
/// (light markers). Each pair of vertices is one line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Lines {
    pub tested: Vec<LineVertex>,
    pub on_top: Vec<LineVertex>,
}

fn f32x3(v: DVec3) -> [f32; 3] {
    v.as_vec3().to_array()
}

fn mesh_data(geometry: &Geometry) -> Result<Cow<'_, MeshData>, MeshError> {
    Ok(match geometry {
        Geometry::Primitive { mesh, .. } => Cow::Owned(mesh::build(mesh)?),
        Geometry::Imported { data, .. } => Cow::Borrowed(data),
    })
}

/// The lines `overlay` asks for in `scene`, whose objects' parts are `parts` (one list per
/// object, as [`crate::mesh::parts::load_parts`] gives them).
pub fn lines(scene: &Scene, parts: &[Vec<Part>], overlay: Overlay) -> Result<Lines, MeshError> {
    let mut out = Lines::default();
    let eye = DVec3::from(scene.camera.eye);
    let pull = |p: DVec3| p + (eye - p) * PULL;
    let push = |to: &mut Vec<LineVertex>, a: DVec3, b: DVec3, color: [f32; 3]| {
        if to.len() + 2 <= MAX_LINE_VERTICES {
            to.push(LineVertex {
                position: f32x3(a),
                color,
            });
            to.push(LineVertex {
                position: f32x3(b),
                color,
            });
        }
    };
    let bounds = crate::mesh::parts::world_bounds(scene, parts);
    if overlay.wireframe || overlay.normals {
        for ((object, parts), bound) in scene.objects.iter().zip(parts).zip(&bounds) {
            let m: DMat4 = object.transform.matrix();
            let nm: DMat3 = object.transform.normal_matrix();
            let length = bound.map_or(0.0, |[lo, hi]| (hi - lo).length() * NORMAL_LENGTH);
            for part in parts {
                let data = mesh_data(&part.geometry)?;
                let world: Vec<DVec3> = data
                    .positions
                    .iter()
                    .map(|p| m.transform_point3(DVec3::from(p.map(f64::from))))
                    .collect();
                if overlay.wireframe {
                    let mut edges: Vec<(u32, u32)> = data
                        .indices
                        .chunks_exact(3)
                        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
                        .map(|(a, b)| (a.min(b), a.max(b)))
                        .collect();
                    edges.sort_unstable();
                    edges.dedup();
                    for (a, b) in edges {
                        let (a, b) = (world[a as usize], world[b as usize]);
                        push(&mut out.tested, pull(a), pull(b), WIREFRAME_COLOR);
                    }
                }
                if overlay.normals {
                    for (p, n) in world.iter().zip(&data.normals) {
                        let n = (nm * DVec3::from(n.map(f64::from))).normalize_or_zero();
                        if n != DVec3::ZERO {
                            push(
                                &mut out.tested,
                                pull(*p),
                                pull(*p + n * length),
                                NORMAL_COLOR,
                            );
                        }
                    }
                }
            }
        }
    }
    if overlay.lights {
        // The scene's extent sizes the markers and aims the directional arrows: the objects'
        // bounds, or around the camera's target when there are none.
        let union = bounds
            .iter()
            .flatten()
            .fold(None, |acc: Option<[DVec3; 2]>, &[lo, hi]| {
                Some(acc.map_or([lo, hi], |[a, b]| [a.min(lo), b.max(hi)]))
            });
        let target = DVec3::from(scene.camera.target);
        let (center, diagonal) = match union {
            Some([lo, hi]) if (hi - lo).length() > 0.0 => ((lo + hi) * 0.5, (hi - lo).length()),
            _ => (target, (eye - target).length().max(1.0) * 0.5),
        };
        let size = diagonal * MARKER_SIZE;
        for light in &scene.lights {
            for (a, b) in light_marker(&light.kind, center, diagonal, size) {
                push(&mut out.on_top, a, b, LIGHT_COLOR);
            }
        }
    }
    Ok(out)
}

/// Two unit vectors perpendicular to `d` and to each other.
fn perpendiculars(d: DVec3) -> (DVec3, DVec3) {
    let u = d.any_orthonormal_vector();
    (u, d.cross(u))
}

/// A three-axis star of half-size `size` at `p`.
fn star(p: DVec3, size: f64) -> Vec<(DVec3, DVec3)> {
    [DVec3::X, DVec3::Y, DVec3::Z]
        .into_iter()
        .map(|axis| (p - axis * size, p + axis * size))
        .collect()
}

/// Sides of the cone a spot light's cutoff bounds, and the circle where they end.
const CONE_SIDES: usize = 8;
const CIRCLE_SEGMENTS: usize = 32;

/// One light's marker as lines: a point light's star at its position; a spot light's star and
/// its cutoff cone, reaching as far as the scene's centre; a directional light's arrow,
/// travelling the light's direction and ending just outside the scene.
fn light_marker(kind: &LightKind, center: DVec3, diagonal: f64, size: f64) -> Vec<(DVec3, DVec3)> {
    match kind {
        LightKind::Point { position, .. } => star(DVec3::from(*position), size),
        LightKind::Spot {
            position,
            direction,
            cutoff_deg,
            ..
        } => {
            let p = DVec3::from(*position);
            let mut lines = star(p, size);
            let d = DVec3::from(*direction).normalize_or_zero();
            if d == DVec3::ZERO {
                return lines;
            }
            let reach = (center - p).length().max(diagonal * 0.5);
            // A cutoff of 90° or more is a hemisphere: drawn as a flat disc of radius `reach`.
            let angle = cutoff_deg.to_radians().min(std::f64::consts::FRAC_PI_2);
            let (u, v) = perpendiculars(d);
            let rim = |t: f64| {
                let r = u * t.cos() + v * t.sin();
                p + (d * angle.cos() + r * angle.sin()) * reach
            };
            let tau = std::f64::consts::TAU;
            for i in 0..CONE_SIDES {
                lines.push((p, rim(tau * i as f64 / CONE_SIDES as f64)));
            }
            for i in 0..CIRCLE_SEGMENTS {
                let t0 = tau * i as f64 / CIRCLE_SEGMENTS as f64;
                let t1 = tau * (i + 1) as f64 / CIRCLE_SEGMENTS as f64;
                lines.push((rim(t0), rim(t1)));
            }
            lines
        }
        LightKind::Directional { direction } => {
            let d = DVec3::from(*direction).normalize_or_zero();
            if d == DVec3::ZERO {
                return Vec::new();
            }
            let head = center - d * (diagonal * 0.6);
            let tail = center - d * (diagonal * 1.1);
            let (u, v) = perpendiculars(d);
            let barb = size * 1.5;
            let mut lines = vec![(tail, head)];
            for side in [u, -u, v, -v] {
                lines.push((head, head - d * barb * 2.0 + side * barb));
            }
            lines
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::parts::Loaded;
    use crate::texture::{NoAssets, TextureLimits};

    fn scene(json: &str) -> (Scene, Vec<Vec<Part>>) {
        let scene = crate::scene::parse_scene(json).expect("scene");
        let parts = Loaded::new(&scene, &NoAssets, &TextureLimits::default())
            .expect("resolved")
            .parts;
        (scene, parts)
    }

    const ONE_CUBE: &str = r#"{
        "camera": {"eye": [0, 0, 5], "target": [0, 0, 0]},
        "lights": [
            {"type": "point", "position": [2, 0, 0]},
            {"type": "spot", "position": [0, 3, 0], "direction": [0, -1, 0], "cutoff_deg": 30},
            {"type": "directional", "direction": [0, 0, -1]}
        ],
        "objects": [{"mesh": {"cube": {}}}]
    }"#;

    #[test]
    fn a_cube_has_five_edges_a_face_and_a_normal_a_vertex() {
        let (scene, parts) = scene(ONE_CUBE);
        let wire = lines(
            &scene,
            &parts,
            Overlay {
                wireframe: true,
                ..Overlay::default()
            },
        )
        .expect("lines");
        // 12 cube edges + 6 face diagonals, each face's vertices its own (for its normal):
        // 6 faces × 5 edges = 30 lines, none shared between faces.
        assert_eq!(wire.tested.len(), 2 * 30);
        assert!(wire.on_top.is_empty());
        assert!(wire.tested.iter().all(|v| v.color == WIREFRAME_COLOR));
        let normals = lines(
            &scene,
            &parts,
            Overlay {
                normals: true,
                ..Overlay::default()
            },
        )
        .expect("lines");
        assert_eq!(normals.tested.len(), 2 * 24);
        // Each normal starts at a vertex (pulled toward the eye) and points out of its face.
        for pair in normals.tested.chunks_exact(2) {
            let (a, b) = (
                DVec3::from(pair[0].position.map(f64::from)),
                DVec3::from(pair[1].position.map(f64::from)),
            );
            assert!((b - a).length() > 0.05, "{a} → {b}");
            assert!(a.length() < b.length(), "{a} → {b} points inward");
        }
        // The control: nothing asked, nothing drawn.
        assert_eq!(
            lines(&scene, &parts, Overlay::default()).expect("lines"),
            Lines::default()
        );
    }

    #[test]
    fn each_light_has_its_marker_where_it_is() {
        let (scene, parts) = scene(ONE_CUBE);
        let l = lines(
            &scene,
            &parts,
            Overlay {
                lights: true,
                ..Overlay::default()
            },
        )
        .expect("lines");
        let ends: Vec<DVec3> = l
            .on_top
            .iter()
            .map(|v| DVec3::from(v.position.map(f64::from)))
            .collect();
        let near = |p: DVec3, r: f64| ends.iter().filter(|e| (**e - p).length() < r).count();
        // The point light's star and the spot's: 6 ends each within the marker's size.
        let size = DVec3::splat(1.0).length() * 2.0 * MARKER_SIZE;
        assert!(near(DVec3::new(2.0, 0.0, 0.0), size * 1.01) >= 6);
        // The spot's cone: 8 sides from its position, 30° off straight down.
        let apex = DVec3::new(0.0, 3.0, 0.0);
        let sides: Vec<&[DVec3]> = ends
            .chunks_exact(2)
            .filter(|p| (p[0] - apex).length() < 1e-6 && (p[1] - p[0]).length() > size * 2.0)
            .collect();
        assert_eq!(sides.len(), CONE_SIDES);
        for s in sides {
            let cos = (s[1] - s[0]).normalize().dot(-DVec3::Y);
            assert!((cos - 30f64.to_radians().cos()).abs() < 1e-6, "{cos}");
        }
        // The directional light's arrow points along −z and ends before the scene (z > 1).
        assert!(ends
            .iter()
            .any(|e| e.z > 1.0 && e.x.abs() < 1e-9 && e.y.abs() < 1e-9));
        // The control: no lights, no markers.
        let mut dark = scene.clone();
        dark.lights.clear();
        assert!(lines(
            &dark,
            &parts,
            Overlay {
                lights: true,
                ..Overlay::default()
            }
        )
        .expect("lines")
        .on_top
        .is_empty());
    }
}
