//! Meshes: the primitives (sphere, plane, cube, torus) and inline triangles tessellated into
//! indexed triangle lists with positions, normals, UVs and tangents (xyz + handedness w).
//!
//! Everything is in object space; the object's transform is applied by the renderer. Triangles
//! wind counter-clockwise seen from outside (the front face). Tangents point along +u; the
//! bitangent B = w·(N × T) points along image up (−v), as glTF defines it.

pub mod builtin;
pub mod gltf;
pub mod parts;
pub mod tangents;

use crate::scene::{Mesh, TriangleMesh};
use std::f64::consts::{PI, TAU};

/// The shortest and longest vertex normals [`MeshData::normals_never_vanish`] accepts.
pub const MIN_NORMAL_LENGTH: f64 = 1e-3;
pub const MAX_NORMAL_LENGTH: f64 = 1e3;

/// An indexed triangle list in object space.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub uvs: Vec<[f32; 2]>,
    pub tangents: Vec<[f32; 4]>,
    pub indices: Vec<u32>,
}

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// `build` tessellates primitives only: a glTF mesh is imported ([`parts::load_parts`]), never
    /// built here.
    #[error("a glTF mesh is imported, not tessellated: {0}")]
    GltfUnsupported(String),
}

impl MeshData {
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Whether no normal interpolated across a triangle can be too short to normalise: every
    /// vertex normal is between [`MIN_NORMAL_LENGTH`] and [`MAX_NORMAL_LENGTH`] long, and a triangle's three
    /// normals are pairwise at most 90° apart. Then Σ αᵢnᵢ (αᵢ ≥ 0, Σ αᵢ = 1) has
    /// |Σ αᵢnᵢ|² ≥ Σ αᵢ²|nᵢ|² ≥ MIN_NORMAL_LENGTH² / 3, so a per-fragment variant needs no fallback
    /// for it (`ShaderKey::normal_guard`; docs/performance.md#the-fragment-shaders-form). A
    /// degenerate index (out of range) answers false.
    pub fn normals_never_vanish(&self) -> bool {
        let normal = |i: u32| self.normals.get(i as usize).map(|v| v.map(f64::from));
        let long = |v: [f64; 3]| {
            let len_sq = dot(v, v);
            (MIN_NORMAL_LENGTH * MIN_NORMAL_LENGTH..=MAX_NORMAL_LENGTH * MAX_NORMAL_LENGTH)
                .contains(&len_sq)
        };
        self.normals.iter().all(|v| long(v.map(f64::from)))
            && self.indices.chunks_exact(3).all(|t| {
                let [Some(a), Some(b), Some(c)] = [t[0], t[1], t[2]].map(normal) else {
                    return false;
                };
                dot(a, b) >= 0.0 && dot(b, c) >= 0.0 && dot(a, c) >= 0.0
            })
    }

    fn push(&mut self, p: [f64; 3], n: [f64; 3], uv: [f64; 2], t: [f64; 4]) {
        self.positions.push(p.map(|x| x as f32));
        self.normals.push(n.map(|x| x as f32));
        self.uvs.push(uv.map(|x| x as f32));
        self.tangents.push(t.map(|x| x as f32));
    }

    /// Quads of a (cols+1)×(rows+1) vertex grid starting at `base`, row-major, two triangles
    /// each. `flip` reverses the winding.
    fn grid_indices(&mut self, base: u32, cols: u32, rows: u32, flip: bool) {
        let stride = cols + 1;
        for r in 0..rows {
            for c in 0..cols {
                let a = base + r * stride + c;
                let b = a + 1;
                let d = a + stride;
                let e = d + 1;
                if flip {
                    self.indices.extend_from_slice(&[a, b, d, b, e, d]);
                } else {
                    self.indices.extend_from_slice(&[a, d, b, b, d, e]);
                }
            }
        }
    }
}

/// Tessellates a scene mesh. The scene has already checked segment counts and triangle budgets.
pub fn build(mesh: &Mesh) -> Result<MeshData, MeshError> {
    Ok(match mesh {
        Mesh::Sphere {
            radius,
            segments,
            rings,
        } => sphere(*radius, *segments, *rings),
        Mesh::Plane { size, subdivisions } => plane(*size, *subdivisions),
        Mesh::Cube { size } => cube(*size),
        Mesh::Torus {
            major,
            minor,
            segments,
            rings,
        } => torus(*major, *minor, *segments, *rings),
        Mesh::Triangles(t) => triangles(t),
        Mesh::Gltf(src) => return Err(MeshError::GltfUnsupported(src.clone())),
    })
}

/// UV sphere: u = φ/2π with φ the azimuth from +X toward −Z, v = θ/π with θ from +Y.
pub fn sphere(radius: f64, segments: u32, rings: u32) -> MeshData {
    let mut m = MeshData::default();
    for j in 0..=rings {
        let v = j as f64 / rings as f64;
        let (st, ct) = (v * PI).sin_cos();
        for i in 0..=segments {
            let u = i as f64 / segments as f64;
            let (sp, cp) = (u * TAU).sin_cos();
            let n = [st * cp, ct, -st * sp];
            // dP/dφ without the sin θ factor, so it stays defined at the poles.
            let t = [-sp, 0.0, -cp, 1.0];
            m.push(n.map(|x| x * radius), n, [u, v], t);
        }
    }
    // Row j is higher (+Y) than row j+1; column i+1 is further round toward −Z.
    m.grid_indices(0, segments, rings, false);
    m
}

/// XZ plane at y = 0 facing +Y, centred; u along +X, v along +Z.
pub fn plane(size: [f64; 2], subdivisions: u32) -> MeshData {
    let mut m = MeshData::default();
    let n = subdivisions;
    for j in 0..=n {
        let v = j as f64 / n as f64;
        for i in 0..=n {
            let u = i as f64 / n as f64;
            let p = [(u - 0.5) * size[0], 0.0, (v - 0.5) * size[1]];
            m.push(p, [0.0, 1.0, 0.0], [u, v], [1.0, 0.0, 0.0, 1.0]);
        }
    }
    m.grid_indices(0, n, n, false);
    m
}

/// Cube of edge `size`, centred, four vertices a face so each face has its own normal.
pub fn cube(size: f64) -> MeshData {
    let h = size / 2.0;
    let mut m = MeshData::default();
    // (normal, tangent = +u direction, bitangent = image-up direction); N × T = B for all six.
    let faces: [([f64; 3], [f64; 3]); 6] = [
        ([1.0, 0.0, 0.0], [0.0, 0.0, -1.0]),
        ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ([0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),
        ([0.0, -1.0, 0.0], [1.0, 0.0, 0.0]),
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
        ([0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]),
    ];
    for (n, t) in faces {
        let b = cross(n, t);
        let base = m.positions.len() as u32;
        for (u, v) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
            // v grows downward in the image, i.e. against B.
            let p = [0, 1, 2].map(|k| (n[k] + (2.0 * u - 1.0) * t[k] - (2.0 * v - 1.0) * b[k]) * h);
            m.push(p, n, [u, v], [t[0], t[1], t[2], 1.0]);
        }
        m.grid_indices(base, 1, 1, false);
    }
    m
}

/// Torus around the Y axis: φ (u) around Y from +X toward −Z, θ (v) around the tube.
pub fn torus(major: f64, minor: f64, segments: u32, rings: u32) -> MeshData {
    let mut m = MeshData::default();
    for j in 0..=rings {
        let v = j as f64 / rings as f64;
        let (st, ct) = (v * TAU).sin_cos();
        for i in 0..=segments {
            let u = i as f64 / segments as f64;
            let (sp, cp) = (u * TAU).sin_cos();
            let n = [ct * cp, st, -ct * sp];
            let ring = major + minor * ct;
            let p = [ring * cp, minor * st, -ring * sp];
            let t = [-sp, 0.0, -cp];
            // Image up is −v, i.e. −dP/dθ; the handedness makes B = w (N × T) point there.
            let dp_dv = [-st * cp, ct, st * sp];
            let w = if dot(cross(n, t), dp_dv) > 0.0 {
                -1.0
            } else {
                1.0
            };
            m.push(p, n, [u, v], [t[0], t[1], t[2], w]);
        }
    }
    // Row j+1 is further round the tube (toward +Y at the outer equator): that winds inward
    // unless flipped.
    m.grid_indices(0, segments, rings, true);
    m
}

/// Inline triangles: unindexed positions become one triangle every three; missing normals are
/// area-weighted vertex normals. With UVs, tangents are MikkTSpace's (which may split a vertex
/// on a mirrored-UV seam, see [`tangents::assign_mikktspace`]); without, UVs are zero and
/// tangents are any unit vector perpendicular to the normal.
pub fn triangles(t: &TriangleMesh) -> MeshData {
    let positions: Vec<[f32; 3]> = t.positions.iter().map(|p| p.map(|x| x as f32)).collect();
    let indices: Vec<u32> = match &t.indices {
        Some(i) => i.clone(),
        None => (0..positions.len() as u32).collect(),
    };
    let normals = match &t.normals {
        Some(n) => n.iter().map(|p| p.map(|x| x as f32)).collect(),
        None => vertex_normals(&positions, &indices),
    };
    let uvs: Vec<[f32; 2]> = match &t.uvs {
        Some(uv) => uv.iter().map(|p| p.map(|x| x as f32)).collect(),
        None => vec![[0.0, 0.0]; positions.len()],
    };
    let mut mesh = MeshData {
        positions,
        normals,
        uvs,
        tangents: Vec::new(),
        indices,
    };
    if t.uvs.is_some() {
        tangents::assign_mikktspace(&mut mesh);
    } else {
        mesh.tangents = uv_tangents(&mesh.positions, &mesh.normals, &mesh.uvs, &mesh.indices);
    }
    mesh
}

/// The same triangles with every corner its own vertex and the normal of its triangle: flat
/// normals, which glTF asks for when a primitive has no NORMAL. Positions and UVs are copied
/// corner by corner; tangents are left empty (generate them afterwards). A degenerate
/// triangle's corners get a zero normal, which the renderers guard.
pub fn flat_faces(m: &MeshData) -> MeshData {
    let mut out = MeshData {
        positions: Vec::with_capacity(m.indices.len()),
        normals: Vec::with_capacity(m.indices.len()),
        uvs: Vec::with_capacity(m.indices.len()),
        tangents: Vec::new(),
        indices: (0..m.indices.len() as u32).collect(),
    };
    for tri in m.indices.chunks_exact(3) {
        let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| m.positions[i as usize].map(f64::from));
        let n = normalize_or_zero(cross(sub(b, a), sub(c, a))).map(|x| x as f32);
        for &i in tri {
            out.positions.push(m.positions[i as usize]);
            out.uvs.push(m.uvs[i as usize]);
            out.normals.push(n);
        }
    }
    out
}

/// Area-weighted vertex normals (the unnormalised face cross products summed). A vertex of
/// only degenerate triangles keeps a zero normal, which the renderers guard.
pub fn vertex_normals(positions: &[[f32; 3]], indices: &[u32]) -> Vec<[f32; 3]> {
    let mut acc = vec![[0.0f64; 3]; positions.len()];
    for tri in indices.chunks_exact(3) {
        let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| positions[i as usize].map(f64::from));
        let n = cross(sub(b, a), sub(c, a));
        for &i in tri {
            let s = &mut acc[i as usize];
            for k in 0..3 {
                s[k] += n[k];
            }
        }
    }
    acc.into_iter()
        .map(|n| normalize_or_zero(n).map(|x| x as f32))
        .collect()
}

/// Per-vertex tangents from UV gradients (Lengyel's method), Gram–Schmidt against the normal,
/// with the handedness that makes B = w (N × T) point along image up (−v).
pub fn uv_tangents(
    positions: &[[f32; 3]],
    normals: &[[f32; 3]],
    uvs: &[[f32; 2]],
    indices: &[u32],
) -> Vec<[f32; 4]> {
    let mut tan = vec![[0.0f64; 3]; positions.len()];
    let mut up = vec![[0.0f64; 3]; positions.len()];
    for tri in indices.chunks_exact(3) {
        let [i0, i1, i2] = [tri[0], tri[1], tri[2]].map(|i| i as usize);
        let [p0, p1, p2] = [i0, i1, i2].map(|i| positions[i].map(f64::from));
        let [w0, w1, w2] = [i0, i1, i2].map(|i| uvs[i].map(f64::from));
        let (e1, e2) = (sub(p1, p0), sub(p2, p0));
        let (du1, dv1, du2, dv2) = (w1[0] - w0[0], w1[1] - w0[1], w2[0] - w0[0], w2[1] - w0[1]);
        let det = du1 * dv2 - du2 * dv1;
        if det.abs() < 1e-20 {
            continue;
        }
        let r = 1.0 / det;
        let dpdu = [0, 1, 2].map(|k| (e1[k] * dv2 - e2[k] * dv1) * r);
        let dpdv = [0, 1, 2].map(|k| (e2[k] * du1 - e1[k] * du2) * r);
        for i in [i0, i1, i2] {
            for k in 0..3 {
                tan[i][k] += dpdu[k];
                up[i][k] -= dpdv[k];
            }
        }
    }
    (0..positions.len())
        .map(|i| {
            let n = normals[i].map(f64::from);
            let t = sub(tan[i], scale(n, dot(n, tan[i])));
            let t = if dot(t, t) > 1e-24 {
                normalize_or_zero(t)
            } else {
                any_perpendicular(n)
            };
            let w = if dot(cross(n, t), up[i]) < 0.0 {
                -1.0
            } else {
                1.0
            };
            [t[0] as f32, t[1] as f32, t[2] as f32, w]
        })
        .collect()
}

fn any_perpendicular(n: [f64; 3]) -> [f64; 3] {
    let axis = if n[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let t = normalize_or_zero(cross(axis, n));
    if dot(t, t) > 0.0 {
        t
    } else {
        [1.0, 0.0, 0.0]
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    a.map(|x| x * s)
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn normalize_or_zero(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt();
    if l > 1e-30 {
        a.map(|x| x / l)
    } else {
        [0.0; 3]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::model::{DEFAULT_CUBE, DEFAULT_PLANE, DEFAULT_SPHERE, DEFAULT_TORUS};

    fn f(a: [f32; 3]) -> [f64; 3] {
        a.map(f64::from)
    }

    /// Every triangle winds counter-clockwise seen from outside: its face normal agrees with
    /// the vertex normals; every tangent is unit, perpendicular to N, and B = w N×T is image up.
    fn check_mesh(m: &MeshData, name: &str) {
        assert!(!m.indices.is_empty(), "{name}: no triangles");
        let mut agree = 0;
        let mut total = 0;
        for tri in m.indices.chunks_exact(3) {
            let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| f(m.positions[i as usize]));
            let face = cross(sub(b, a), sub(c, a));
            if dot(face, face) < 1e-20 {
                continue; // pole triangles of the UV sphere are degenerate by construction
            }
            let n = f(m.normals[tri[0] as usize]);
            total += 1;
            if dot(face, n) > 0.0 {
                agree += 1;
            }
        }
        assert_eq!(
            agree,
            total,
            "{name}: {} of {total} triangles wind inward",
            total - agree
        );
        for (i, t) in m.tangents.iter().enumerate() {
            let n = f(m.normals[i]);
            let tv = [t[0], t[1], t[2]].map(f64::from);
            assert!(
                (dot(tv, tv) - 1.0).abs() < 1e-5,
                "{name}: tangent {i} not unit"
            );
            assert!(
                dot(tv, n).abs() < 1e-5,
                "{name}: tangent {i} not perpendicular"
            );
            assert!(t[3] == 1.0 || t[3] == -1.0, "{name}: handedness {}", t[3]);
        }
    }

    #[test]
    fn primitives_wind_outward_with_valid_tangent_frames() {
        for (mesh, name) in [
            (DEFAULT_SPHERE, "sphere"),
            (DEFAULT_PLANE, "plane"),
            (DEFAULT_CUBE, "cube"),
            (DEFAULT_TORUS, "torus"),
        ] {
            let m = build(&mesh).unwrap();
            assert_eq!(m.triangle_count() as u64, mesh.triangle_count(), "{name}");
            check_mesh(&m, name);
        }
    }

    /// B = w·(N × T) must point along −v (image up): check with finite differences of v.
    #[test]
    fn bitangent_points_against_v_on_every_primitive() {
        for mesh in [DEFAULT_SPHERE, DEFAULT_PLANE, DEFAULT_CUBE, DEFAULT_TORUS] {
            let m = build(&mesh).unwrap();
            for tri in m.indices.chunks_exact(3) {
                let [i0, i1, i2] = [tri[0], tri[1], tri[2]].map(|i| i as usize);
                let [p0, p1, p2] = [i0, i1, i2].map(|i| f(m.positions[i]));
                let [w0, w1, w2] = [i0, i1, i2].map(|i| m.uvs[i].map(f64::from));
                let (e1, e2) = (sub(p1, p0), sub(p2, p0));
                let (du1, dv1, du2, dv2) =
                    (w1[0] - w0[0], w1[1] - w0[1], w2[0] - w0[0], w2[1] - w0[1]);
                let det = du1 * dv2 - du2 * dv1;
                if det.abs() < 1e-12 || dot(cross(e1, e2), cross(e1, e2)) < 1e-16 {
                    continue;
                }
                let dpdv = [0, 1, 2].map(|k| (e2[k] * du1 - e1[k] * du2) / det);
                let t = m.tangents[i0];
                let b = scale(
                    cross(f(m.normals[i0]), [t[0], t[1], t[2]].map(f64::from)),
                    t[3] as f64,
                );
                assert!(dot(b, dpdv) < 0.0, "{mesh:?}: B along +v at vertex {i0}");
            }
        }
    }

    #[test]
    fn interpolated_normals_never_vanish_on_the_primitives_and_do_on_opposed_or_zero_normals() {
        for mesh in [DEFAULT_SPHERE, DEFAULT_PLANE, DEFAULT_CUBE, DEFAULT_TORUS] {
            let m = build(&mesh).unwrap();
            assert!(m.normals_never_vanish(), "{mesh:?}");
            // The bound it promises, at a grid of barycentric points of every triangle.
            for tri in m.indices.chunks_exact(3) {
                let n = [tri[0], tri[1], tri[2]].map(|i| f(m.normals[i as usize]));
                for (a, b) in [(0.0, 0.0), (0.5, 0.5), (1.0 / 3.0, 1.0 / 3.0), (0.9, 0.05)] {
                    let c = 1.0 - a - b;
                    let v = [0, 1, 2].map(|k| a * n[0][k] + b * n[1][k] + c * n[2][k]);
                    let bound = MIN_NORMAL_LENGTH * MIN_NORMAL_LENGTH / 3.0;
                    assert!(dot(v, v) >= bound, "{mesh:?}: {v:?}");
                }
            }
        }
        // The controls: a triangle whose normals face apart interpolates to zero between
        // them; a zero normal; a normal too long; an index past the normals.
        let z = [0.0, 0.0, 1.0];
        let tri = |normals: Vec<[f32; 3]>, indices: Vec<u32>| MeshData {
            positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            uvs: vec![[0.0; 2]; 3],
            tangents: vec![[1.0, 0.0, 0.0, 1.0]; 3],
            normals,
            indices,
        };
        assert!(tri(vec![z; 3], vec![0, 1, 2]).normals_never_vanish());
        let opposed = tri(vec![z, [0.0, 0.0, -1.0], z], vec![0, 1, 2]);
        let midpoint = [0, 1, 2].map(|k| 0.5 * (opposed.normals[0][k] + opposed.normals[1][k]));
        assert_eq!(midpoint, [0.0; 3]);
        assert!(!opposed.normals_never_vanish());
        assert!(!tri(vec![z, [0.0; 3], z], vec![0, 1, 2]).normals_never_vanish());
        assert!(!tri(vec![z, [0.0, 0.0, 1e4], z], vec![0, 1, 2]).normals_never_vanish());
        assert!(!tri(vec![z; 3], vec![0, 1, 3]).normals_never_vanish());
    }

    #[test]
    fn sphere_uv_convention() {
        let m = sphere(1.0, 4, 2);
        // Equator row (j = 1), column 1: φ = 90°, which is −Z.
        let p = m.positions[5 + 1];
        assert!((p[2] + 1.0).abs() < 1e-6 && p[0].abs() < 1e-6, "{p:?}");
        assert_eq!(m.uvs[5 + 1], [0.25, 0.5]);
        // Top row is +Y at v = 0.
        assert!((m.positions[0][1] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn degenerate_triangles_and_missing_normals() {
        let t = TriangleMesh {
            positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
            normals: None,
            uvs: None,
            indices: None,
        };
        let m = triangles(&t);
        assert_eq!(
            m.normals,
            vec![[0.0; 3]; 3],
            "a degenerate triangle gives zero normals"
        );
        assert!(m.tangents.iter().all(|t| t.iter().all(|x| x.is_finite())));
    }
}
