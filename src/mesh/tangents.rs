//! MikkTSpace tangent frames, through `bevy_mikktspace` (a maintained, byte-compatible port of
//! Mikkelsen's reference code), in the project's convention: T along +u, B = w·(N × T) along
//! image up, as glTF defines it.
//!
//! The UV origin is the top-left texel (glTF's convention), so v grows downward in the image,
//! while MikkTSpace's bitangent follows +v of the coordinates it is given. It is therefore called
//! with v' = 1 − v: its bitangent then points along −v, image up, and its handedness sign is the
//! glTF TANGENT w as it stands.
//!
//! MikkTSpace answers per corner (a vertex of a triangle). Corners of one vertex can disagree
//! where a mirrored UV seam shares vertices between both halves; [`assign_mikktspace`] splits such
//! vertices so that each half keeps its own handedness, which a per-vertex w could not express.
//!
//! Nothing here panics on any input: out-of-range indices, non-finite values, degenerate
//! triangles and attribute arrays of different lengths all fall back to a valid frame.

use super::{uv_tangents, MeshData};
use std::collections::HashMap;

/// The most corners that may share one welded vertex (same position, normal and UV) before
/// MikkTSpace is bypassed. Its grouping step recurses once per triangle around a vertex, so a
/// hostile fan of millions of triangles would overflow the stack (measured natively: some 150
/// bytes a level, so a 1 MiB stack, wasm's, overflows near 7000); such meshes get UV-gradient
/// tangents ([`uv_tangents`]) instead.
pub const MAX_CORNERS_PER_VERTEX: usize = 1024;

/// MikkTSpace tangents, one per corner: entry `k` is the tangent (xyz unit, w = ±1) of vertex
/// `indices[k]` as a corner of triangle `k / 3`. Triangles with an index beyond any of the three
/// attribute arrays, and indices past the last whole triangle, get a frame perpendicular to
/// their normal (or +X) with w = 1.
pub fn mikktspace(
    positions: &[[f32; 3]],
    normals: &[[f32; 3]],
    uvs: &[[f32; 2]],
    indices: &[u32],
) -> Vec<[f32; 4]> {
    let vertices = positions.len().min(normals.len()).min(uvs.len());
    let finite3 = |a: &[f32; 3]| a.map(|x| if x.is_finite() { x } else { 0.0 });
    let positions: Vec<[f32; 3]> = positions[..vertices].iter().map(finite3).collect();
    let normals: Vec<[f32; 3]> = normals[..vertices].iter().map(finite3).collect();
    // v' = 1 − v: see the module comment.
    let uvs: Vec<[f32; 2]> = uvs[..vertices]
        .iter()
        .map(|&[u, v]| [u, 1.0 - v].map(|x| if x.is_finite() { x } else { 0.0 }))
        .collect();
    let faces: Vec<usize> = indices
        .chunks_exact(3)
        .enumerate()
        .filter(|(_, tri)| tri.iter().all(|&i| (i as usize) < vertices))
        .map(|(f, _)| f)
        .collect();

    let mut corners: Vec<Option<[f32; 4]>> = vec![None; indices.len()];
    if largest_fan(&positions, &normals, &uvs, indices, &faces) <= MAX_CORNERS_PER_VERTEX {
        let mut geometry = Corners {
            positions: &positions,
            normals: &normals,
            uvs: &uvs,
            indices,
            faces: &faces,
            out: &mut corners,
        };
        // The error type has no variants: generation cannot fail.
        let _ = bevy_mikktspace::generate_tangents(&mut geometry);
    } else {
        let kept: Vec<u32> = faces
            .iter()
            .flat_map(|&f| indices[3 * f..3 * f + 3].iter().copied())
            .collect();
        // `uv_tangents` takes glTF UVs (v down) and makes B point along −v itself.
        let flipped: Vec<[f32; 2]> = uvs.iter().map(|&[u, v]| [u, 1.0 - v]).collect();
        let per_vertex = uv_tangents(&positions, &normals, &flipped, &kept);
        for &f in &faces {
            for k in 3 * f..3 * f + 3 {
                corners[k] = Some(per_vertex[indices[k] as usize]);
            }
        }
    }

    corners
        .into_iter()
        .enumerate()
        .map(|(k, t)| {
            let normal = indices
                .get(k)
                .and_then(|&i| normals.get(i as usize))
                .copied()
                .unwrap_or([0.0, 0.0, 1.0]);
            match t {
                Some(t) if is_unit_frame(t) => [t[0], t[1], t[2], t[3].signum()],
                _ => fallback_tangent(normal),
            }
        })
        .collect()
}

/// Fills `mesh.tangents` with MikkTSpace tangents (requires `mesh.uvs`). A vertex whose corners
/// get different tangents (the seam of mirrored UVs) is split: the disagreeing corners get a
/// copy of it with their own tangent. Vertices no triangle uses get a frame perpendicular to
/// their normal.
pub fn assign_mikktspace(mesh: &mut MeshData) {
    let corners = mikktspace(&mesh.positions, &mesh.normals, &mesh.uvs, &mesh.indices);
    let vertices = mesh.positions.len();
    let can_split = mesh.normals.len() == vertices && mesh.uvs.len() == vertices;
    let mut tangents: Vec<Option<[f32; 4]>> = vec![None; vertices];
    let mut copies: HashMap<(u32, [u32; 4]), u32> = HashMap::new();
    for (k, &t) in corners.iter().enumerate() {
        let v = mesh.indices[k] as usize;
        match tangents.get(v).copied() {
            None => continue, // out of range: nothing to attach the tangent to
            Some(None) => tangents[v] = Some(t),
            Some(Some(first)) if bits(first) == bits(t) => {}
            Some(Some(_)) if can_split => {
                let next = mesh.positions.len();
                let Ok(next_index) = u32::try_from(next) else {
                    continue; // no index left for a copy: keep the first tangent
                };
                let copy = *copies.entry((v as u32, bits(t))).or_insert_with(|| {
                    mesh.positions.push(mesh.positions[v]);
                    mesh.normals.push(mesh.normals[v]);
                    mesh.uvs.push(mesh.uvs[v]);
                    tangents.push(Some(t));
                    next_index
                });
                mesh.indices[k] = copy;
            }
            Some(Some(_)) => {}
        }
    }
    mesh.tangents = tangents
        .into_iter()
        .enumerate()
        .map(|(i, t)| {
            t.unwrap_or_else(|| fallback_tangent(mesh.normals.get(i).copied().unwrap_or([0.0; 3])))
        })
        .collect();
}

/// A unit tangent perpendicular to `normal` (+X for a zero or non-finite normal), w = 1.
pub fn fallback_tangent(normal: [f32; 3]) -> [f32; 4] {
    let n = normal.map(f64::from);
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if !(len > 1e-12) || !len.is_finite() {
        return [1.0, 0.0, 0.0, 1.0];
    }
    let n = n.map(|x| x / len);
    // Cross with the axis least aligned with n.
    let axis = if n[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let t = [
        axis[1] * n[2] - axis[2] * n[1],
        axis[2] * n[0] - axis[0] * n[2],
        axis[0] * n[1] - axis[1] * n[0],
    ];
    let l = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
    [(t[0] / l) as f32, (t[1] / l) as f32, (t[2] / l) as f32, 1.0]
}

fn is_unit_frame(t: [f32; 4]) -> bool {
    let len2 = t[0] * t[0] + t[1] * t[1] + t[2] * t[2];
    t.iter().all(|x| x.is_finite()) && (len2 - 1.0).abs() < 1e-3 && t[3] != 0.0
}

fn bits(t: [f32; 4]) -> [u32; 4] {
    t.map(f32::to_bits)
}

/// The most corners (of the triangles in `faces`) that share one vertex as MikkTSpace welds
/// them: identical position, normal and UV (−0 and +0 alike, as its comparisons treat them).
fn largest_fan(
    positions: &[[f32; 3]],
    normals: &[[f32; 3]],
    uvs: &[[f32; 2]],
    indices: &[u32],
    faces: &[usize],
) -> usize {
    let canonical = |x: f32| (x + 0.0).to_bits();
    let mut fans: HashMap<[u32; 8], usize> = HashMap::new();
    let mut largest = 0;
    for &f in faces {
        for &i in &indices[3 * f..3 * f + 3] {
            let i = i as usize;
            let (p, n, uv) = (positions[i], normals[i], uvs[i]);
            let key = [p[0], p[1], p[2], n[0], n[1], n[2], uv[0], uv[1]].map(canonical);
            let count = fans.entry(key).or_insert(0);
            *count += 1;
            largest = largest.max(*count);
        }
    }
    largest
}

/// The `bevy_mikktspace` view of an indexed triangle list; results go to `out`, per corner of
/// the original `indices`.
struct Corners<'a> {
    positions: &'a [[f32; 3]],
    normals: &'a [[f32; 3]],
    uvs: &'a [[f32; 2]],
    indices: &'a [u32],
    /// The triangles (numbers into `indices` / 3) whose three indices are in range.
    faces: &'a [usize],
    out: &'a mut [Option<[f32; 4]>],
}

impl Corners<'_> {
    fn vertex(&self, face: usize, vert: usize) -> usize {
        self.indices[3 * self.faces[face] + vert] as usize
    }
}

impl bevy_mikktspace::Geometry for Corners<'_> {
    fn num_faces(&self) -> usize {
        self.faces.len()
    }
    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }
    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.positions[self.vertex(face, vert)]
    }
    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.normals[self.vertex(face, vert)]
    }
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        self.uvs[self.vertex(face, vert)]
    }
    fn set_tangent(
        &mut self,
        tangent_space: Option<bevy_mikktspace::TangentSpace>,
        face: usize,
        vert: usize,
    ) {
        if let Some(slot) = self.out.get_mut(3 * self.faces[face] + vert) {
            *slot = tangent_space.map(|t| t.tangent_encoded());
        }
    }
}

/// `t` with unit xyz and w = ±1 (glTF requires both; a zero tangent gets one perpendicular to
/// the normal).
pub fn unit_tangent(t: [f32; 4], normal: [f32; 3]) -> [f32; 4] {
    let v = glam::DVec3::new(t[0].into(), t[1].into(), t[2].into()).normalize_or_zero();
    if v == glam::DVec3::ZERO {
        let f = fallback_tangent(normal);
        return [f[0], f[1], f[2], if t[3] < 0.0 { -1.0 } else { 1.0 }];
    }
    [
        v.x as f32,
        v.y as f32,
        v.z as f32,
        if t[3] < 0.0 { -1.0 } else { 1.0 },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    }
    fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }
    fn xyz(t: [f32; 4]) -> [f64; 3] {
        [t[0], t[1], t[2]].map(f64::from)
    }

    /// A unit quad in the XY plane facing +Z, u along +X, v growing toward −Y (image rows run
    /// down the screen): T must be +X and B = w N × T must be +Y (image up).
    #[test]
    fn bitangent_points_along_image_up() {
        let positions = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ];
        let normals = [[0.0, 0.0, 1.0]; 4];
        let uvs = [[0.0, 1.0], [1.0, 1.0], [0.0, 0.0], [1.0, 0.0]];
        let indices = [0, 1, 2, 2, 1, 3];
        for t in mikktspace(&positions, &normals, &uvs, &indices) {
            assert!(dot(xyz(t), [1.0, 0.0, 0.0]) > 0.999, "T = {t:?}");
            let b = cross([0.0, 0.0, 1.0], xyz(t)).map(|x| x * f64::from(t[3]));
            assert!(dot(b, [0.0, 1.0, 0.0]) > 0.999, "B = {b:?} for {t:?}");
        }
        // The same quad with v growing upward instead: B still along image up, now −Y.
        let uvs_up = uvs.map(|[u, v]| [u, 1.0 - v]);
        for t in mikktspace(&positions, &normals, &uvs_up, &indices) {
            let b = cross([0.0, 0.0, 1.0], xyz(t)).map(|x| x * f64::from(t[3]));
            assert!(dot(b, [0.0, -1.0, 0.0]) > 0.999, "B = {b:?} for {t:?}");
        }
    }

    #[test]
    fn hostile_input_falls_back_without_panicking() {
        let nan = f32::NAN;
        let positions = [[0.0, 0.0, 0.0], [nan, 1.0, 0.0], [1.0, 1.0, f32::INFINITY]];
        let normals = [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]; // one short
        let uvs = [[0.0, 0.0]; 3];
        let indices = [0, 1, 2, 0, 1, 7, 1, 1, 1, 0];
        let out = mikktspace(&positions, &normals, &uvs, &indices);
        assert_eq!(out.len(), indices.len());
        assert!(out.iter().all(|t| is_unit_frame(*t)), "{out:?}");
        assert!(mikktspace(&[], &[], &[], &[]).is_empty());
        assert!(mikktspace(&[], &[], &[], &[0, 1, 2])
            .iter()
            .all(|t| is_unit_frame(*t)));

        let mut mesh = MeshData {
            positions: positions.to_vec(),
            normals: vec![[0.0, 0.0, 1.0]; 3],
            uvs: uvs.to_vec(),
            tangents: vec![],
            indices: indices.to_vec(),
        };
        assign_mikktspace(&mut mesh);
        assert_eq!(mesh.tangents.len(), mesh.positions.len());
    }

    /// A vertex shared by more triangles than MikkTSpace's recursion can take goes to the
    /// UV-gradient fallback, still with valid frames; run on a small stack to prove that the
    /// limit itself is safe. (Without the limit, the 200 000-triangle fan overflows even 1 MiB.)
    #[test]
    fn huge_fans_do_not_overflow_the_stack() {
        let fan = |triangles: usize| {
            let mut positions = vec![[0.0f32, 0.0, 0.0]];
            let mut uvs = vec![[0.5f32, 0.5]];
            let mut indices = vec![];
            for i in 0..=triangles {
                let a = i as f32 / triangles as f32 * std::f32::consts::TAU;
                positions.push([a.cos(), a.sin(), 0.0]);
                uvs.push([0.5 + 0.5 * a.cos(), 0.5 - 0.5 * a.sin()]);
            }
            for i in 0..triangles as u32 {
                indices.extend_from_slice(&[0, i + 1, i + 2]);
            }
            let normals = vec![[0.0f32, 0.0, 1.0]; positions.len()];
            (positions, normals, uvs, indices)
        };
        for triangles in [MAX_CORNERS_PER_VERTEX, 200_000] {
            let (p, n, uv, i) = fan(triangles);
            let out = std::thread::Builder::new()
                // A quarter of wasm32's default stack: the limit keeps a wide margin.
                .stack_size(256 << 10)
                .spawn(move || mikktspace(&p, &n, &uv, &i))
                .expect("spawn")
                .join()
                .expect("no stack overflow");
            for t in out {
                assert!(dot(xyz(t), [1.0, 0.0, 0.0]) > 0.99, "T = {t:?}");
                let b = cross([0.0, 0.0, 1.0], xyz(t)).map(|x| x * f64::from(t[3]));
                assert!(dot(b, [0.0, 1.0, 0.0]) > 0.99, "B = {b:?}");
            }
        }
    }

    /// Random soup with shared, duplicated and degenerate vertices: never a panic, always a
    /// valid frame.
    #[test]
    fn random_meshes_always_get_valid_frames() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move |n: u64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state % n
        };
        for _ in 0..200 {
            let vertices = 1 + next(12) as usize;
            let q = |x: u64| x as f32 / 4.0 - 0.5; // coarse values: many exact duplicates
            let positions: Vec<[f32; 3]> = (0..vertices)
                .map(|_| [q(next(5)), q(next(5)), q(next(5))])
                .collect();
            let normals: Vec<[f32; 3]> = (0..vertices)
                .map(|_| [q(next(5)), q(next(5)), q(next(5))])
                .collect();
            let uvs: Vec<[f32; 2]> = (0..vertices).map(|_| [q(next(5)), q(next(5))]).collect();
            let indices: Vec<u32> = (0..3 * (1 + next(20)))
                .map(|_| next(vertices as u64 + 1) as u32)
                .collect();
            let out = mikktspace(&positions, &normals, &uvs, &indices);
            assert_eq!(out.len(), indices.len());
            assert!(out.iter().all(|t| is_unit_frame(*t)), "{out:?}");
        }
    }
}
