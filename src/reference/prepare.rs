//! Preparation: each object's part turned into what the tracer intersects — the exact shape
//! (sphere, plane, cube, torus) or a triangle mesh with its BVH and the GPU's vertex
//! attributes (uvs, per-corner tangents), its transforms, material and resolved maps.

use super::bvh;
use super::lookup::ObjectMaps;
use crate::mesh::parts::{Geometry, Part};
use crate::mesh::MeshData;
use crate::scene::{Material, Mesh, Object, Shading, TriangleMesh};
use crate::texture::TextureSet;
use glam::{DMat3, DMat4, DVec3};

pub(super) enum ExactGeometry {
    Sphere { radius: f64 },
    Plane { size: [f64; 2] },
    Cube { size: f64 },
    Torus { major: f64, minor: f64 },
    Triangles(TriangleGeometry),
}

impl ExactGeometry {
    /// The object-space box that every hit lies in (up to rounding), `None` when there is none
    /// (a non-finite size; such an object is then tested for every ray).
    pub(super) fn bounds(&self) -> Option<(DVec3, DVec3)> {
        let symmetric = |half: DVec3| (-half, half);
        let b = match self {
            ExactGeometry::Sphere { radius } => symmetric(DVec3::splat(radius.abs())),
            ExactGeometry::Plane { size } => {
                symmetric(0.5 * DVec3::new(size[0], 0.0, size[1]).abs())
            }
            ExactGeometry::Cube { size } => symmetric(DVec3::splat(0.5 * size.abs())),
            ExactGeometry::Torus { major, minor } => {
                let (outer, tube) = (major.abs() + minor.abs(), minor.abs());
                symmetric(DVec3::new(outer, tube, outer))
            }
            ExactGeometry::Triangles(mesh) => mesh.bvh.bounds()?,
        };
        (b.0.is_finite() && b.1.is_finite()).then_some(b)
    }
}

/// A triangle mesh: the BVH, and per vertex the uv, per corner (3 per triangle, in the order
/// the mesh lists them) the tangent (xyz, w) — what the GPU's vertex buffers hold.
pub(super) struct TriangleGeometry {
    pub(super) bvh: bvh::TriangleBvh,
    /// Object-space positions and normals per vertex (for Gouraud's per-vertex lighting).
    pub(super) positions: Vec<DVec3>,
    pub(super) normals: Vec<DVec3>,
    pub(super) uvs: Vec<[f64; 2]>,
    pub(super) corner_tangents: Vec<[f64; 4]>,
}

impl TriangleGeometry {
    /// The mesh with its BVH built over `triangles`, or `None` when no triangle is valid.
    fn new(
        positions: Vec<DVec3>,
        triangles: &[[u32; 3]],
        normals: Vec<DVec3>,
        uvs: Vec<[f64; 2]>,
        corner_tangents: Vec<[f64; 4]>,
    ) -> Option<Self> {
        let bvh = bvh::TriangleBvh::build(&positions, triangles, normals.clone());
        (bvh.triangle_count() > 0).then_some(TriangleGeometry {
            bvh,
            positions,
            normals,
            uvs,
            corner_tangents,
        })
    }
}

/// One part of an object (a primitive is one part; a glTF asset one per primitive), ready.
pub(super) struct PreparedObject {
    /// The index of the object in `scene.objects`.
    pub(super) id: u32,
    pub(super) geometry: ExactGeometry,
    pub(super) object_to_world: DMat4,
    pub(super) world_to_object: DMat4,
    pub(super) normal_matrix: DMat3,
    /// The camera's eye in object space (the same for every ray).
    pub(super) eye: DVec3,
    pub(super) material: Material,
    pub(super) maps: ObjectMaps,
    /// How it is shaded: always Phong for [`Methods::Exact`]; flat and Gouraud objects are
    /// triangle meshes here.
    pub(super) method: Shading,
}

/// An object's part ready to trace, or `None` if it can never be seen (a singular transform:
/// a zero scale flattens it to nothing; or a mesh with no valid triangle).
pub(super) fn prepare(
    object: &Object,
    part: Part,
    id: u32,
    eye: DVec3,
    textures: &TextureSet,
    method: Shading,
) -> Option<PreparedObject> {
    let object_to_world = object.transform.matrix();
    let det = DMat3::from_mat4(object_to_world).determinant();
    if !det.is_finite() || det.abs() < 1e-300 {
        return None;
    }
    let world_to_object = object_to_world.inverse();
    if !world_to_object.is_finite() {
        return None;
    }
    let geometry = match &part.geometry {
        // Flat and Gouraud as drawn: the very triangles the GPU draws.
        Geometry::Primitive { mesh, .. } if method != Shading::Phong => {
            ExactGeometry::Triangles(imported_geometry(&crate::mesh::build(mesh).ok()?)?)
        }
        Geometry::Primitive { mesh, .. } => match mesh {
            Mesh::Sphere { radius, .. } => ExactGeometry::Sphere { radius: *radius },
            Mesh::Plane { size, .. } => ExactGeometry::Plane { size: *size },
            Mesh::Cube { size } => ExactGeometry::Cube { size: *size },
            Mesh::Torus { major, minor, .. } => ExactGeometry::Torus {
                major: *major,
                minor: *minor,
            },
            Mesh::Triangles(mesh) => ExactGeometry::Triangles(triangle_geometry(mesh)?),
            Mesh::Gltf(_) => return None, // resolved into imported parts
        },
        Geometry::Imported { data, .. } => ExactGeometry::Triangles(imported_geometry(data)?),
    };
    let maps = ObjectMaps::of(&part.material, part.normal_scale, textures);
    Some(PreparedObject {
        id,
        geometry,
        object_to_world,
        world_to_object,
        normal_matrix: object.transform.normal_matrix(),
        eye: world_to_object.transform_point3(eye),
        material: part.material,
        maps,
        method,
    })
}

/// An imported (glTF) primitive: its vertex buffers as the GPU draws them (f32 positions,
/// normals, uvs and MikkTSpace tangents, already split at mirrored seams).
pub(super) fn imported_geometry(data: &MeshData) -> Option<TriangleGeometry> {
    let f64s = |p: &[f32; 3]| DVec3::from(p.map(f64::from));
    let positions: Vec<DVec3> = data.positions.iter().map(f64s).collect();
    let triangles: Vec<[u32; 3]> = data
        .indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .collect();
    let normals: Vec<DVec3> = data.normals.iter().map(f64s).collect();
    let uvs: Vec<[f64; 2]> = if data.uvs.len() == positions.len() {
        data.uvs.iter().map(|uv| uv.map(f64::from)).collect()
    } else {
        vec![[0.0; 2]; positions.len()]
    };
    let fallback = [1.0, 0.0, 0.0, 1.0];
    let corner_tangents = triangles
        .iter()
        .flat_map(|t| {
            t.map(|i| {
                data.tangents
                    .get(i as usize)
                    .map_or(fallback, |tan| tan.map(f64::from))
            })
        })
        .collect();
    TriangleGeometry::new(positions, &triangles, normals, uvs, corner_tangents)
}

pub(super) fn triangle_geometry(mesh: &TriangleMesh) -> Option<TriangleGeometry> {
    let positions: Vec<DVec3> = mesh.positions.iter().map(|&p| DVec3::from(p)).collect();
    let triangles: Vec<[u32; 3]> = match &mesh.indices {
        Some(indices) => indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect(),
        None => (0..positions.len() as u32 / 3)
            .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
            .collect(),
    };
    let normals: Vec<DVec3> = match &mesh.normals {
        Some(normals) if normals.len() == positions.len() => {
            normals.iter().map(|&n| DVec3::from(n)).collect()
        }
        // Area-weighted, by the one function the GPU's meshes use too (in f32: the normals are
        // a property of the mesh the user gave, and 1e-7 of them is far below 8 bits). Only
        // triangles with every index in range take part, so that it cannot index out of bounds.
        _ => {
            let in_range = |i: u32| (i as usize) < positions.len();
            let indices: Vec<u32> = triangles
                .iter()
                .filter(|t| t.iter().all(|&i| in_range(i)))
                .flatten()
                .copied()
                .collect();
            let positions_f32: Vec<[f32; 3]> =
                mesh.positions.iter().map(|p| p.map(|x| x as f32)).collect();
            crate::mesh::vertex_normals(&positions_f32, &indices)
                .into_iter()
                .map(|n| DVec3::from(n.map(f64::from)))
                .collect()
        }
    };
    let uvs: Vec<[f64; 2]> = match &mesh.uvs {
        Some(uvs) if uvs.len() == positions.len() => uvs.clone(),
        _ => vec![[0.0; 2]; positions.len()],
    };
    let corner_tangents = corner_tangents(mesh, &normals, &triangles);
    TriangleGeometry::new(positions, &triangles, normals, uvs, corner_tangents)
}

/// The tangent (xyz, w) of each triangle corner, from the one definition the GPU's meshes use
/// (`crate::mesh::triangles`: MikkTSpace when the mesh has uvs, else UV gradients; in f32 as
/// they are), with only in-range triangles taking part.
pub(super) fn corner_tangents(
    mesh: &TriangleMesh,
    normals: &[DVec3],
    triangles: &[[u32; 3]],
) -> Vec<[f64; 4]> {
    let n = mesh.positions.len();
    let in_range = |t: &[u32; 3]| t.iter().all(|&i| (i as usize) < n);
    let indices: Vec<u32> = triangles
        .iter()
        .filter(|t| in_range(t))
        .flatten()
        .copied()
        .collect();
    let f32s = |v: &[f64; 3]| v.map(|x| x as f32);
    let positions: Vec<[f32; 3]> = mesh.positions.iter().map(f32s).collect();
    let normals: Vec<[f32; 3]> = normals.iter().map(|v| f32s(&v.to_array())).collect();
    let uvs: Vec<[f32; 2]> = match &mesh.uvs {
        Some(uvs) if uvs.len() == n => uvs.iter().map(|p| p.map(|x| x as f32)).collect(),
        _ => vec![[0.0; 2]; n],
    };
    let fallback = [1.0, 0.0, 0.0, 1.0];
    if mesh.uvs.is_some() {
        // Per corner already, in the mesh's own triangle order (out-of-range ones get a
        // fallback frame), exactly what `crate::mesh::triangles` assigns.
        let flat: Vec<u32> = triangles.iter().flatten().copied().collect();
        let corners = crate::mesh::tangents::mikktspace(&positions, &normals, &uvs, &flat);
        return (0..flat.len())
            .map(|k| corners.get(k).map_or(fallback, |t| t.map(f64::from)))
            .collect();
    }
    let per_vertex = crate::mesh::uv_tangents(&positions, &normals, &uvs, &indices);
    triangles
        .iter()
        .flat_map(|t| {
            let ok = in_range(t);
            t.map(|i| match per_vertex.get(i as usize) {
                Some(tan) if ok => tan.map(f64::from),
                _ => fallback,
            })
        })
        .collect()
}
