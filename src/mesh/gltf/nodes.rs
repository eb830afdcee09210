//! The node graph: the default scene's (mesh, world matrix) instances, walked without recursion
//! and refused unless the nodes form trees; a node's local matrix; a primitive baked into world
//! space.

use super::{count, invalid, GltfError, Importer};
use crate::mesh::tangents::unit_tangent;
use crate::mesh::MeshData;
use glam::{DMat3, DMat4, DQuat, DVec3};
use gltf::json;

impl Importer<'_> {
    /// Every (mesh, world matrix, node) of the default scene, walking the hierarchy with an
    /// explicit stack (a deep chain must not overflow the call stack) and refusing a node
    /// reached twice (a cycle, or a node with two parents: the nodes must form trees).
    #[allow(clippy::type_complexity)]
    pub(super) fn instances(&mut self) -> Result<Vec<(usize, DMat4, Option<usize>)>, GltfError> {
        let root = self.root;
        let nodes = &root.nodes;
        let roots: Vec<(usize, String)> = match root.scene.map(|s| s.value()).or(
            // No default scene named: the first one, as viewers do.
            (!root.scenes.is_empty()).then_some(0),
        ) {
            Some(s) => {
                let scene = root.scenes.get(s).ok_or_else(|| {
                    invalid(
                        "scene",
                        format!(
                            "names scene {s}, but the asset has {}",
                            count(root.scenes.len(), "scene", "scenes")
                        ),
                    )
                })?;
                scene
                    .nodes
                    .iter()
                    .enumerate()
                    .map(|(i, n)| (n.value(), format!("scenes[{s}].nodes[{i}]")))
                    .collect()
            }
            None if nodes.is_empty() => {
                if !root.meshes.is_empty() {
                    self.warnings.push(
                        "the asset has no nodes; each mesh is drawn once, untransformed".into(),
                    );
                }
                return Ok((0..root.meshes.len())
                    .map(|m| (m, DMat4::IDENTITY, None))
                    .collect());
            }
            None => {
                let mut is_child = vec![false; nodes.len()];
                for node in nodes {
                    for child in node.children.iter().flatten() {
                        if let Some(c) = is_child.get_mut(child.value()) {
                            *c = true;
                        }
                    }
                }
                (0..nodes.len())
                    .filter(|&n| !is_child[n])
                    .map(|n| (n, format!("nodes[{n}]")))
                    .collect()
            }
        };

        let mut visited = vec![false; nodes.len()];
        let mut out = Vec::new();
        let mut stack: Vec<(usize, DMat4, String)> = roots
            .into_iter()
            .rev()
            .map(|(n, path)| (n, DMat4::IDENTITY, path))
            .collect();
        while let Some((n, parent, path)) = stack.pop() {
            let Some(node) = nodes.get(n) else {
                return Err(invalid(
                    path,
                    format!(
                        "names node {n}, but the asset has {}",
                        count(nodes.len(), "node", "nodes")
                    ),
                ));
            };
            if std::mem::replace(&mut visited[n], true) {
                return Err(invalid(
                    path,
                    format!(
                        "reaches nodes[{n}] a second time; the node hierarchy must be a set of \
                         trees (no cycles, one parent a node)"
                    ),
                ));
            }
            let world = parent * local_matrix(node, n)?;
            if !world.is_finite() {
                return Err(invalid(
                    format!("nodes[{n}]"),
                    "its world transform overflows (non-finite)",
                ));
            }
            if let Some(mesh) = node.mesh {
                if node.skin.is_some() {
                    self.warnings.push(format!(
                        "nodes[{n}]: the skin is ignored; the mesh is drawn unposed, with the \
                         node's transform"
                    ));
                }
                out.push((mesh.value(), world, Some(n)));
            }
            for (i, child) in node
                .children
                .as_deref()
                .unwrap_or_default()
                .iter()
                .enumerate()
                .rev()
            {
                stack.push((child.value(), world, format!("nodes[{n}].children[{i}]")));
            }
        }
        Ok(out)
    }
}

fn local_matrix(node: &json::Node, index: usize) -> Result<DMat4, GltfError> {
    let m = match node.matrix {
        Some(m) => DMat4::from_cols_array(&m.map(f64::from)),
        None => {
            let t = node.translation.unwrap_or([0.0; 3]).map(f64::from);
            let s = node.scale.unwrap_or([1.0; 3]).map(f64::from);
            let r = node
                .rotation
                .map_or([0.0, 0.0, 0.0, 1.0], |q| q.0)
                .map(f64::from);
            let q = DQuat::from_array(r);
            let len = q.length();
            if !(len > 1e-6) || !len.is_finite() {
                return Err(invalid(
                    format!("nodes[{index}].rotation"),
                    format!("{r:?} is not a rotation quaternion (it has no length)"),
                ));
            }
            DMat4::from_scale_rotation_translation(DVec3::from(s), q / len, DVec3::from(t))
        }
    };
    if m.is_finite() {
        Ok(m)
    } else {
        Err(invalid(
            format!("nodes[{index}]"),
            "its transform is not finite",
        ))
    }
}

/// The object-space primitive placed by `world`.
pub(super) fn bake(object: &MeshData, world: &DMat4) -> MeshData {
    let linear = DMat3::from_mat4(*world);
    let normal_matrix = linear.inverse().transpose();
    let mirrored = linear.determinant() < 0.0;
    let f32x3 = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32];
    let f64x3 = |a: [f32; 3]| DVec3::from(a.map(f64::from));
    let normals: Vec<[f32; 3]> = object
        .normals
        .iter()
        .map(|&n| f32x3((normal_matrix * f64x3(n)).normalize_or_zero()))
        .collect();
    let tangents = object
        .tangents
        .iter()
        .zip(&normals)
        .map(|(t, &n)| {
            let w = if mirrored { -t[3] } else { t[3] };
            unit_tangent(
                {
                    let v = f32x3(linear * f64x3([t[0], t[1], t[2]]));
                    [v[0], v[1], v[2], w]
                },
                n,
            )
        })
        .collect();
    let mut indices = object.indices.clone();
    if mirrored {
        // A mirroring transform turns the winding clockwise; swap to keep fronts CCW.
        for tri in indices.chunks_exact_mut(3) {
            tri.swap(1, 2);
        }
    }
    MeshData {
        positions: object
            .positions
            .iter()
            .map(|&p| f32x3(world.transform_point3(f64x3(p))))
            .collect(),
        normals,
        uvs: object.uvs.clone(),
        tangents,
        indices,
    }
}
