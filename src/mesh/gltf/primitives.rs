//! Mesh primitives: the triangle and vertex budget from the accessors' counts before anything is
//! read, then the attributes and indices into an object-space triangle list with normals and
//! tangents.

use super::nodes::bake;
use super::{invalid, GltfError, GltfMaterial, GltfPrimitive, Importer};
use crate::mesh::tangents::{assign_mikktspace, fallback_tangent, unit_tangent};
use crate::mesh::{flat_faces, MeshData};
use glam::DMat4;
use gltf::json;
use gltf::json::accessor::ComponentType;
use gltf::json::mesh::{Mode, Semantic};
use gltf::json::validation::Checked;
use std::rc::Rc;

impl Importer<'_> {
    /// One primitive under one world matrix; `None` for a primitive that is skipped.
    pub(super) fn primitive(
        &mut self,
        mesh: usize,
        index: usize,
        world: &DMat4,
    ) -> Result<Option<GltfPrimitive>, GltfError> {
        self.visited_primitives += 1;
        if self.visited_primitives > self.limits.max_primitives {
            return Err(GltfError::Limit(format!(
                "the asset draws more than {} primitives (counting each node that uses a mesh); \
                 at most {} are allowed",
                self.limits.max_primitives, self.limits.max_primitives
            )));
        }
        let root = self.root;
        let prim = &root.meshes[mesh].primitives[index];
        let path = format!("meshes[{mesh}].primitives[{index}]");
        let mode = match prim.mode {
            Checked::Valid(m @ (Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan)) => m,
            Checked::Valid(other) => {
                self.warn_once(format!(
                    "{path}: mode {other:?} is not drawn (only triangles are); skipped"
                ));
                return Ok(None);
            }
            Checked::Invalid => {
                return Err(invalid(
                    format!("{path}.mode"),
                    "is not a glTF primitive mode (0 to 6)",
                ))
            }
        };

        // Budget first, from the accessors' counts, before anything is read or allocated.
        let position = attribute(prim, Semantic::Positions)
            .ok_or_else(|| invalid(format!("{path}.attributes"), "has no POSITION"))?;
        let vertex_count = self
            .accessor(position, &format!("{path}.attributes.POSITION"))?
            .count
            .0;
        let corner_count = match prim.indices {
            Some(i) => {
                self.accessor(i.value(), &format!("{path}.indices"))?
                    .count
                    .0
            }
            None => vertex_count,
        };
        let triangles = match mode {
            Mode::Triangles if corner_count % 3 != 0 => {
                let what = if prim.indices.is_some() {
                    "indices"
                } else {
                    "vertices (no indices)"
                };
                return Err(invalid(
                    path,
                    format!(
                        "has {corner_count} {what}, which is not a multiple of 3 (mode TRIANGLES)"
                    ),
                ));
            }
            Mode::Triangles => corner_count / 3,
            _ => corner_count.saturating_sub(2),
        };
        if triangles == 0 {
            self.warn_once(format!("{path}: no triangles; skipped"));
            return Ok(None);
        }
        self.triangles = self.triangles.saturating_add(triangles);
        if self.triangles > self.limits.max_triangles {
            return Err(GltfError::Limit(format!(
                "the asset has more than {max} triangles (counting each node that uses a mesh); \
                 at most {max} are allowed (the scene's triangle budget)",
                max = self.limits.max_triangles
            )));
        }
        if vertex_count > self.limits.max_vertices {
            return Err(self.vertex_limit());
        }

        let material = match prim.material {
            Some(m) => self.material(m.value(), &format!("{path}.material"))?,
            None => GltfMaterial::default(),
        };
        let object = match self.object_meshes.get(&(mesh, index)) {
            Some(m) => m.clone(),
            None => {
                let m = Rc::new(self.decode(mesh, index, mode, material.uv_transform, &path)?);
                self.object_meshes.insert((mesh, index), m.clone());
                m
            }
        };
        self.vertices = self.vertices.saturating_add(object.positions.len() as u64);
        if self.vertices > self.limits.max_vertices {
            return Err(self.vertex_limit());
        }
        Ok(Some(GltfPrimitive {
            mesh: bake(&object, world),
            material,
        }))
    }

    fn vertex_limit(&self) -> GltfError {
        GltfError::Limit(format!(
            "the asset has more than {max} vertices (counting each node that uses a mesh); at \
             most {max} are allowed",
            max = self.limits.max_vertices
        ))
    }

    /// Reads a primitive's attributes and indices into an object-space triangle list with
    /// normals (area-weighted when absent) and tangents (the file's, else MikkTSpace).
    fn decode(
        &mut self,
        mesh: usize,
        index: usize,
        mode: Mode,
        uv_transform: Option<super::UvTransform>,
        path: &str,
    ) -> Result<MeshData, GltfError> {
        let root = self.root;
        let prim = &root.meshes[mesh].primitives[index];
        let max = self.limits.max_vertices;
        let attr_path = |name: &str| format!("{path}.attributes.{name}");
        let float = |c: ComponentType, normalized: bool| c == ComponentType::F32 && !normalized;

        let position = attribute(prim, Semantic::Positions).unwrap_or_default();
        let positions: Vec<[f32; 3]> =
            self.read_floats(position, &attr_path("POSITION"), "VEC3 FLOAT", float, max)?;
        let vertices = positions.len();
        let per_vertex = |name: &str, len: usize| -> Result<(), GltfError> {
            if len == vertices {
                Ok(())
            } else {
                Err(invalid(
                    attr_path(name),
                    format!("has {len} elements, but POSITION has {vertices}"),
                ))
            }
        };
        let normals = match attribute(prim, Semantic::Normals) {
            Some(a) => {
                let n: Vec<[f32; 3]> =
                    self.read_floats(a, &attr_path("NORMAL"), "VEC3 FLOAT", float, max)?;
                per_vertex("NORMAL", n.len())?;
                Some(n)
            }
            None => None,
        };
        let uvs = match attribute(prim, Semantic::TexCoords(0)) {
            Some(a) => {
                let uv_types = |c: ComponentType, normalized: bool| {
                    float(c, normalized)
                        || (normalized && matches!(c, ComponentType::U8 | ComponentType::U16))
                };
                let uv: Vec<[f32; 2]> = self.read_floats(
                    a,
                    &attr_path("TEXCOORD_0"),
                    "VEC2 FLOAT, or VEC2 normalized UNSIGNED_BYTE or UNSIGNED_SHORT",
                    uv_types,
                    max,
                )?;
                per_vertex("TEXCOORD_0", uv.len())?;
                // KHR_texture_transform, baked in before the tangents are derived from them.
                Some(match uv_transform {
                    Some(t) => uv.into_iter().map(|uv| t.apply(uv)).collect(),
                    None => uv,
                })
            }
            None => None,
        };
        let tangents = match attribute(prim, Semantic::Tangents) {
            Some(a) => {
                let t: Vec<[f32; 4]> =
                    self.read_floats(a, &attr_path("TANGENT"), "VEC4 FLOAT", float, max)?;
                per_vertex("TANGENT", t.len())?;
                Some(t)
            }
            None => None,
        };

        let corners = match prim.indices {
            Some(i) => {
                let indices_path = format!("{path}.indices");
                let indices = self.read_indices(i.value(), &indices_path)?;
                if let Some((k, &bad)) = indices
                    .iter()
                    .enumerate()
                    .find(|&(_, &v)| v as usize >= vertices)
                {
                    return Err(invalid(
                        indices_path,
                        format!(
                            "index {bad} (element {k}) is out of range: the primitive has \
                             {vertices} vertices"
                        ),
                    ));
                }
                indices
            }
            None => {
                let n = u32::try_from(vertices).map_err(|_| self.vertex_limit())?;
                (0..n).collect()
            }
        };
        let indices = triangle_list(&corners, mode);

        let normals_given = normals.is_some();
        let mut m = MeshData {
            uvs: uvs.clone().unwrap_or_else(|| vec![[0.0, 0.0]; vertices]),
            positions,
            normals: normals.unwrap_or_default(),
            tangents: Vec::new(),
            indices,
        };
        if !normals_given {
            // glTF: "When normals are not specified, client implementations MUST calculate
            // flat normals" — every triangle its own corners, with its face normal.
            m = flat_faces(&m);
        }
        match (tangents, uvs) {
            // glTF: without normals, supplied tangents are ignored (they belong to the normals
            // the file did not give).
            (Some(t), _) if normals_given => {
                m.tangents = t
                    .iter()
                    .zip(&m.normals)
                    .map(|(t, &n)| unit_tangent(*t, n))
                    .collect();
            }
            (t, Some(_)) => {
                if t.is_some() {
                    self.warn_once(format!(
                        "{path}: TANGENT without NORMAL is ignored (as glTF requires); tangents \
                         are generated"
                    ));
                }
                assign_mikktspace(&mut m);
            }
            (_, None) => m.tangents = m.normals.iter().map(|&n| fallback_tangent(n)).collect(),
        }
        Ok(m)
    }
}

fn attribute(prim: &json::mesh::Primitive, semantic: Semantic) -> Option<usize> {
    prim.attributes
        .get(&Checked::Valid(semantic))
        .map(|a| a.value())
}

/// The primitive's corners as a triangle list, by glTF's rules for strips and fans.
fn triangle_list(corners: &[u32], mode: Mode) -> Vec<u32> {
    match mode {
        Mode::TriangleStrip => (0..corners.len().saturating_sub(2))
            .flat_map(|i| {
                // p_i = {v_i, v_{i+(1+i%2)}, v_{i+(2−i%2)}}: every other triangle swaps two
                // vertices so that all keep the first one's winding.
                [corners[i], corners[i + 1 + i % 2], corners[i + 2 - i % 2]]
            })
            .collect(),
        Mode::TriangleFan => (0..corners.len().saturating_sub(2))
            .flat_map(|i| [corners[i + 1], corners[i + 2], corners[0]])
            .collect(),
        _ => corners.to_vec(),
    }
}
