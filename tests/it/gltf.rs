//! glTF import: round trips of procedural meshes written by hand (serde_json + little-endian
//! buffers) as `.gltf` and `.glb`, node hierarchies, index types, MikkTSpace on mirrored UVs,
//! materials, and hostile assets (each must give its stated error, never a panic).

use base64::Engine as _;
use glam::{DMat4, DQuat, DVec3};
use serde_json::{json, Value};
use shadelab::mesh::gltf::{import, GltfError, GltfLimits, GltfModel};
use shadelab::mesh::{cube, sphere, MeshData};

const FLOAT: u32 = 5126;
const UNSIGNED_BYTE: u32 = 5121;
const UNSIGNED_SHORT: u32 = 5123;
const UNSIGNED_INT: u32 = 5125;

// ---------------------------------------------------------------------------------------------
// Writing assets

/// A glTF under construction: one binary buffer, its views and accessors.
#[derive(Default)]
struct Writer {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Writer {
    fn view(&mut self, bytes: &[u8], stride: Option<usize>) -> usize {
        while self.bin.len() % 4 != 0 {
            self.bin.push(0);
        }
        let mut v = json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
        if let Some(s) = stride {
            v["byteStride"] = json!(s);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    fn floats<const N: usize>(&mut self, data: &[[f32; N]], ty: &str) -> usize {
        let bytes: Vec<u8> = data
            .iter()
            .flatten()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let view = self.view(&bytes, None);
        self.accessor(
            json!({"bufferView": view, "componentType": FLOAT, "count": data.len(), "type": ty}),
        )
    }

    fn indices(&mut self, indices: &[u32], component: u32) -> usize {
        let bytes: Vec<u8> = match component {
            UNSIGNED_BYTE => indices.iter().map(|&i| u8::try_from(i).unwrap()).collect(),
            UNSIGNED_SHORT => indices
                .iter()
                .flat_map(|&i| u16::try_from(i).unwrap().to_le_bytes())
                .collect(),
            _ => indices.iter().flat_map(|i| i.to_le_bytes()).collect(),
        };
        let view = self.view(&bytes, None);
        self.accessor(json!({"bufferView": view, "componentType": component, "count": indices.len(), "type": "SCALAR"}))
    }

    fn accessor(&mut self, a: Value) -> usize {
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    /// The document with `rest` (meshes, nodes, …) merged in; buffer 0 has no uri yet.
    fn doc(&self, rest: Value) -> Value {
        let mut doc = json!({
            "asset": {"version": "2.0", "generator": "shadelab tests"},
            "buffers": [{"byteLength": self.bin.len()}],
            "bufferViews": self.views,
            "accessors": self.accessors,
        });
        for (k, v) in rest.as_object().unwrap() {
            doc[k] = v.clone();
        }
        doc
    }

    fn gltf(&self, rest: Value) -> Vec<u8> {
        let mut doc = self.doc(rest);
        doc["buffers"][0]["uri"] = json!(format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&self.bin)
        ));
        serde_json::to_vec(&doc).unwrap()
    }

    fn glb(&self, rest: Value) -> Vec<u8> {
        glb(
            &serde_json::to_vec(&self.doc(rest)).unwrap(),
            Some(&self.bin),
        )
    }
}

fn glb(json: &[u8], bin: Option<&[u8]>) -> Vec<u8> {
    let mut json = json.to_vec();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let mut out = b"glTF".to_vec();
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes()); // total length, patched below
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    if let Some(bin) = bin {
        let mut bin = bin.to_vec();
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
    }
    let total = out.len() as u32;
    out[8..12].copy_from_slice(&total.to_le_bytes());
    out
}

#[derive(Clone, Copy)]
struct Options {
    normals: bool,
    tangents: bool,
    uvs: bool,
    /// Index component type; `None` writes the triangles unindexed.
    index_type: Option<u32>,
}

const FULL: Options = Options {
    normals: true,
    tangents: true,
    uvs: true,
    index_type: Some(UNSIGNED_INT),
};

/// A mesh's attributes as accessors; returns the primitive JSON.
fn write_primitive(w: &mut Writer, m: &MeshData, o: Options) -> Value {
    let expand = |i: usize| -> usize {
        if o.index_type.is_some() {
            i
        } else {
            m.indices[i] as usize
        }
    };
    let order: Vec<usize> = if o.index_type.is_some() {
        (0..m.positions.len()).collect()
    } else {
        (0..m.indices.len()).map(expand).collect()
    };
    let pick = |v: &[[f32; 3]]| order.iter().map(|&i| v[i]).collect::<Vec<_>>();
    let mut attributes = json!({"POSITION": w.floats(&pick(&m.positions), "VEC3")});
    if o.normals {
        attributes["NORMAL"] = json!(w.floats(&pick(&m.normals), "VEC3"));
    }
    if o.uvs {
        let uvs: Vec<[f32; 2]> = order.iter().map(|&i| m.uvs[i]).collect();
        attributes["TEXCOORD_0"] = json!(w.floats(&uvs, "VEC2"));
    }
    if o.tangents {
        let t: Vec<[f32; 4]> = order.iter().map(|&i| m.tangents[i]).collect();
        attributes["TANGENT"] = json!(w.floats(&t, "VEC4"));
    }
    let mut prim = json!({"attributes": attributes});
    if let Some(ty) = o.index_type {
        prim["indices"] = json!(w.indices(&m.indices, ty));
    }
    prim
}

/// One mesh under one untransformed node.
fn single(m: &MeshData, o: Options) -> (Writer, Value) {
    let mut w = Writer::default();
    let prim = write_primitive(&mut w, m, o);
    let rest = json!({
        "meshes": [{"primitives": [prim]}],
        "nodes": [{"mesh": 0}],
        "scenes": [{"nodes": [0]}],
        "scene": 0,
    });
    (w, rest)
}

fn ok(bytes: &[u8]) -> GltfModel {
    match import(bytes, &GltfLimits::default()) {
        Ok(m) => m,
        Err(e) => panic!("import failed: {e}"),
    }
}

fn err(bytes: &[u8]) -> String {
    err_with(bytes, &GltfLimits::default())
}

fn err_with(bytes: &[u8], limits: &GltfLimits) -> String {
    match import(bytes, limits) {
        Ok(m) => panic!(
            "expected an error, imported {} primitives",
            m.primitives.len()
        ),
        Err(e) => e.to_string(),
    }
}

fn assert_contains(message: &str, parts: &[&str]) {
    for p in parts {
        assert!(message.contains(p), "`{message}` does not mention `{p}`");
    }
}

// ---------------------------------------------------------------------------------------------
// Geometry helpers

/// The unit normal of triangle `tri` of `m`, by its winding; zero for a degenerate triangle
/// (as the UV sphere has at its poles).
fn face_normal(m: &MeshData, tri: &[u32]) -> DVec3 {
    let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| v3(m.positions[i as usize]));
    (b - a).cross(c - a).normalize_or_zero()
}

fn v3(a: [f32; 3]) -> DVec3 {
    DVec3::from(a.map(f64::from))
}

fn tangent(t: [f32; 4]) -> DVec3 {
    DVec3::new(t[0].into(), t[1].into(), t[2].into())
}

/// B = w·(N × T).
fn bitangent(m: &MeshData, i: usize) -> DVec3 {
    v3(m.normals[i]).cross(tangent(m.tangents[i])) * f64::from(m.tangents[i][3])
}

/// dP/du and dP/dv of a triangle, if its UV map is not degenerate.
fn uv_gradients(m: &MeshData, tri: &[u32]) -> Option<(DVec3, DVec3)> {
    let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| i as usize);
    let (e1, e2) = (
        v3(m.positions[b]) - v3(m.positions[a]),
        v3(m.positions[c]) - v3(m.positions[a]),
    );
    let uv = |i: usize| m.uvs[i].map(f64::from);
    let (du1, dv1) = (uv(b)[0] - uv(a)[0], uv(b)[1] - uv(a)[1]);
    let (du2, dv2) = (uv(c)[0] - uv(a)[0], uv(c)[1] - uv(a)[1]);
    let det = du1 * dv2 - du2 * dv1;
    if det.abs() < 1e-12 || e1.cross(e2).length() < 1e-12 {
        return None;
    }
    Some(((e1 * dv2 - e2 * dv1) / det, (e2 * du1 - e1 * du2) / det))
}

/// Every corner's tangent follows +u and its bitangent image up (−v), within `cos` of the
/// triangle's own UV directions.
fn assert_frames_follow_uvs(m: &MeshData, cos: f64, name: &str) {
    for tri in m.indices.chunks_exact(3) {
        let Some((dpdu, dpdv)) = uv_gradients(m, tri) else {
            continue;
        };
        for &i in tri {
            let i = i as usize;
            let n = v3(m.normals[i]);
            // Compare in the vertex's tangent plane.
            let along_u = (dpdu - n * n.dot(dpdu)).normalize();
            let up = (-dpdv - n * n.dot(-dpdv)).normalize();
            let t = tangent(m.tangents[i]);
            assert!(
                t.dot(along_u) > cos,
                "{name}: vertex {i}: T {t} vs +u {along_u}"
            );
            assert!(
                bitangent(m, i).dot(up) > cos,
                "{name}: vertex {i}: B {} vs image up {up} (w {})",
                bitangent(m, i),
                m.tangents[i][3]
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Round trips

/// What import must give back from `m` written with options `o`: the same triangles (corner by
/// corner: positions, UVs), the same normals when written (flat ones otherwise: each corner its
/// triangle's face normal), and the same tangents when written (MikkTSpace ones in the same direction and
/// handedness otherwise, except at the sphere's poles, where the analytic frame is a limit).
fn check_round_trip(m: &MeshData, got: &MeshData, o: Options, name: &str) {
    assert_eq!(got.indices.len(), m.indices.len(), "{name}: corner count");
    // f32 → f32 round trip: exact, save the identity node's f64 transform (also exact).
    const EPS: f64 = 1e-6;
    for (k, (&gi, &mi)) in got.indices.iter().zip(&m.indices).enumerate() {
        let (g, w) = (gi as usize, mi as usize);
        assert!(
            (v3(got.positions[g]) - v3(m.positions[w])).length() < EPS,
            "{name}: corner {k} position"
        );
        if o.uvs {
            assert_eq!(got.uvs[g], m.uvs[w], "{name}: corner {k} uv");
        }
        // The UV sphere's pole vertices, where the analytic frame is only a limit.
        let pole = m.positions[w][0].abs() < 1e-6 && m.positions[w][2].abs() < 1e-6;
        let (gn, wn) = (v3(got.normals[g]), v3(m.normals[w]));
        // The sphere's pole triangles are slivers (area ~1e-17: its pole vertices differ by
        // rounding), which cover no pixel and whose face normal is rounding noise.
        let tri = &got.indices[k / 3 * 3..k / 3 * 3 + 3];
        let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| v3(got.positions[i as usize]));
        let sliver = (b - a).cross(c - a).length() < 1e-9;
        if o.normals {
            assert!(
                (gn - wn).length() < EPS,
                "{name}: corner {k} normal {gn} vs {wn}"
            );
        } else {
            let face = face_normal(got, tri);
            assert!(
                (gn - face).length() < EPS,
                "{name}: corner {k} normal {gn}, its triangle's face normal {face}"
            );
            // Facets of a 32×16 sphere: within half a facet (≈8°) of the analytic normal; a
            // cube's faces are flat: exact.
            if !sliver {
                assert!(gn.dot(wn) > 0.985, "{name}: corner {k} normal {gn} vs {wn}");
            }
        }
        let (gt, wt) = (got.tangents[g], m.tangents[w]);
        if o.tangents && o.normals {
            assert!(
                (tangent(gt) - tangent(wt)).length() < EPS && gt[3] == wt[3],
                "{name}: corner {k} tangent {gt:?} vs {wt:?}"
            );
        } else if o.uvs && !pole && (o.normals || !sliver) {
            // MikkTSpace averages the faces' dP/du: within a few degrees of the analytic
            // direction on a 32-segment sphere, exact on the cube. With flat normals each facet
            // keeps its own dP/du, up to one segment (11.25°) from the corner's analytic
            // tangent; a sliver's corners, split off, have no meaningful frame at all.
            let cos = if o.normals { 0.99 } else { 0.975 };
            assert!(
                tangent(gt).dot(tangent(wt)) > cos && gt[3] == wt[3],
                "{name}: corner {k} tangent {gt:?} vs analytic {wt:?}"
            );
        }
    }
}

#[test]
fn sphere_and_cube_round_trip_as_gltf_and_glb() {
    let meshes = [("sphere", sphere(1.0, 32, 16)), ("cube", cube(1.5))];
    let variants = [
        ("all attributes", FULL),
        (
            "no TANGENT",
            Options {
                tangents: false,
                ..FULL
            },
        ),
        (
            "no NORMAL nor TANGENT",
            Options {
                normals: false,
                tangents: false,
                ..FULL
            },
        ),
        // TANGENT without NORMAL is ignored, as glTF requires: generated again.
        (
            "TANGENT without NORMAL",
            Options {
                normals: false,
                ..FULL
            },
        ),
    ];
    for (mesh_name, m) in &meshes {
        for (variant, o) in variants {
            let (w, rest) = single(m, o);
            for (container, bytes) in [("gltf", w.gltf(rest.clone())), ("glb", w.glb(rest.clone()))]
            {
                let name = format!("{mesh_name} .{container} {variant}");
                let model = ok(&bytes);
                assert_eq!(model.primitives.len(), 1, "{name}");
                let got = &model.primitives[0].mesh;
                check_round_trip(m, got, o, &name);
                assert_frames_follow_uvs(got, 0.95, &name);
                if o.tangents && o.normals {
                    assert_eq!(got, m, "{name}: everything supplied comes back as it was");
                }
            }
        }
    }
}

/// The comparison itself can fail: a mesh whose tangents were flipped does not pass.
#[test]
fn round_trip_check_catches_flipped_handedness() {
    let m = cube(1.0);
    let (w, rest) = single(
        &m,
        Options {
            tangents: false,
            ..FULL
        },
    );
    let mut got = ok(&w.glb(rest)).primitives.remove(0).mesh;
    for t in &mut got.tangents {
        t[3] = -t[3];
    }
    let result = std::panic::catch_unwind(|| {
        check_round_trip(
            &m,
            &got,
            Options {
                tangents: false,
                ..FULL
            },
            "flipped",
        )
    });
    assert!(
        result.is_err(),
        "a flipped handedness passed the round-trip check"
    );
    let result = std::panic::catch_unwind(|| assert_frames_follow_uvs(&got, 0.95, "flipped"));
    assert!(
        result.is_err(),
        "a flipped handedness passed the image-up check"
    );
}

// ---------------------------------------------------------------------------------------------
// Node hierarchy

#[test]
fn child_under_rotated_and_scaled_parent() {
    let m = cube(1.0);
    let mut w = Writer::default();
    let prim = write_primitive(&mut w, &m, FULL);
    let q = DQuat::from_rotation_y(30f64.to_radians()) * DQuat::from_rotation_x(20f64.to_radians());
    let parent = DMat4::from_scale_rotation_translation(
        DVec3::new(2.0, 0.5, 1.0),
        q,
        DVec3::new(0.0, 3.0, 0.0),
    );
    let child = DMat4::from_translation(DVec3::new(1.0, 0.0, -2.0));
    let expected = parent * child;
    let qa = q.as_quat().to_array();
    let trs = json!({
        "meshes": [{"primitives": [prim]}],
        "nodes": [
            {"children": [1], "rotation": qa, "scale": [2.0, 0.5, 1.0], "translation": [0.0, 3.0, 0.0]},
            {"mesh": 0, "translation": [1.0, 0.0, -2.0]}
        ],
        "scenes": [{"nodes": [0]}],
    });
    // The same parent as a column-major matrix.
    let mut matrix = trs.clone();
    matrix["nodes"][0] = json!({"children": [1], "matrix": parent.as_mat4().to_cols_array()});
    for (name, rest) in [("TRS", trs), ("matrix", matrix)] {
        let got = ok(&w.gltf(rest)).primitives.remove(0).mesh;
        let normal_matrix = glam::DMat3::from_mat4(expected).inverse().transpose();
        for i in 0..m.positions.len() {
            let p = expected.transform_point3(v3(m.positions[i]));
            assert!(
                (v3(got.positions[i]) - p).length() < 1e-5,
                "{name}: vertex {i}: {:?} vs {p}",
                got.positions[i]
            );
            let n = (normal_matrix * v3(m.normals[i])).normalize();
            assert!(
                (v3(got.normals[i]) - n).length() < 1e-5,
                "{name}: normal {i}"
            );
            let t = expected
                .transform_vector3(tangent(m.tangents[i]))
                .normalize();
            assert!(
                (tangent(got.tangents[i]) - t).length() < 1e-5,
                "{name}: tangent {i}"
            );
            assert_eq!(got.tangents[i][3], 1.0, "{name}: no mirroring, w kept");
            assert!(
                tangent(got.tangents[i]).dot(v3(got.normals[i])).abs() < 1e-5,
                "{name}: T ⊥ N"
            );
        }
    }
}

#[test]
fn mirrored_node_flips_handedness_and_keeps_normals_outward() {
    let m = sphere(1.0, 16, 8);
    for o in [
        FULL,
        Options {
            tangents: false,
            ..FULL
        },
    ] {
        let mut w = Writer::default();
        let prim = write_primitive(&mut w, &m, o);
        let rest = json!({
            "meshes": [{"primitives": [prim]}],
            "nodes": [{"mesh": 0, "scale": [-1.0, 1.0, 1.0]}],
        });
        let model = ok(&w.gltf(rest));
        let got = &model.primitives[0].mesh;
        let mirror = DVec3::new(-1.0, 1.0, 1.0);
        let mut flipped = 0;
        for i in 0..got.positions.len() {
            let p = v3(got.positions[i]);
            assert!(v3(got.normals[i]).dot(p) > 0.9, "normal {i} points inward");
            if got.tangents[i][3] == -1.0 {
                flipped += 1;
            }
        }
        // The original vertices come first, in order (split copies are appended). B in the
        // world is the mirrored object-space B: image up stays image up.
        for i in 0..m.positions.len() {
            let p = v3(m.positions[i]);
            if !o.tangents && p.x.abs() < 1e-6 && p.z.abs() < 1e-6 {
                continue; // MikkTSpace at the poles: see the round trip
            }
            let expected = bitangent(&m, i) * mirror;
            assert!(
                bitangent(got, i).dot(expected) > 0.9,
                "B {i}: {} vs {expected}",
                bitangent(got, i)
            );
        }
        assert_eq!(flipped, got.positions.len(), "every w flips under a mirror");
        // Triangles still wind counter-clockwise seen from outside.
        for tri in got.indices.chunks_exact(3) {
            let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| v3(got.positions[i as usize]));
            let face = (b - a).cross(c - a);
            if face.length() > 1e-9 {
                assert!(
                    face.dot(a) > 0.0,
                    "a triangle winds inward after the mirror"
                );
            }
        }
        assert_frames_follow_uvs(got, 0.9, "mirrored sphere");
    }
}

#[test]
fn default_scene_and_root_nodes() {
    let m = cube(1.0);
    let mut w = Writer::default();
    let prim = write_primitive(&mut w, &m, FULL);
    // No scene: every root node (0 and 2; 1 is 0's child): three instances.
    let rest = json!({
        "meshes": [{"primitives": [prim]}],
        "nodes": [{"mesh": 0, "children": [1]}, {"mesh": 0, "translation": [5, 0, 0]}, {"mesh": 0, "translation": [0, 5, 0]}],
    });
    assert_eq!(ok(&w.gltf(rest.clone())).primitives.len(), 3);
    // Scene 1 is the default: only node 2.
    let mut scenes = rest;
    scenes["scenes"] = json!([{"nodes": [0]}, {"nodes": [2]}]);
    scenes["scene"] = json!(1);
    let model = ok(&w.gltf(scenes));
    assert_eq!(model.primitives.len(), 1);
    assert!((model.primitives[0].mesh.positions[0][1] - (m.positions[0][1] + 5.0)).abs() < 1e-6);
}

// ---------------------------------------------------------------------------------------------
// Index types, strips and fans

#[test]
fn u8_u16_u32_and_unindexed_triangles_agree() {
    let m = cube(2.0);
    let reference = ok(&single(&m, FULL).0.glb(single(&m, FULL).1))
        .primitives
        .remove(0)
        .mesh;
    for index_type in [
        Some(UNSIGNED_BYTE),
        Some(UNSIGNED_SHORT),
        Some(UNSIGNED_INT),
        None,
    ] {
        let o = Options { index_type, ..FULL };
        let (w, rest) = single(&m, o);
        let got = ok(&w.glb(rest)).primitives.remove(0).mesh;
        assert_eq!(got.triangle_count(), m.triangle_count(), "{index_type:?}");
        for (k, (&g, &r)) in got.indices.iter().zip(&reference.indices).enumerate() {
            assert_eq!(
                got.positions[g as usize], reference.positions[r as usize],
                "{index_type:?}: corner {k}"
            );
            assert_eq!(
                got.tangents[g as usize], reference.tangents[r as usize],
                "{index_type:?}: corner {k}"
            );
        }
    }
}

#[test]
fn strips_and_fans_become_counter_clockwise_triangles() {
    // A unit square facing +Z as a strip (0 1 2 3 zig-zag) and as a fan around corner 0.
    let p = [
        [0.0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
    ];
    for (mode, order) in [(5, [0u32, 1, 2, 3]), (6, [0, 1, 3, 2])] {
        let mut w = Writer::default();
        let pos = w.floats(&p, "VEC3");
        let idx = w.indices(&order, UNSIGNED_SHORT);
        let rest = json!({"meshes": [{"primitives": [{"attributes": {"POSITION": pos}, "indices": idx, "mode": mode}]}], "nodes": [{"mesh": 0}]});
        let got = ok(&w.gltf(rest)).primitives.remove(0).mesh;
        assert_eq!(got.triangle_count(), 2, "mode {mode}");
        for tri in got.indices.chunks_exact(3) {
            let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| v3(got.positions[i as usize]));
            assert!(
                (b - a).cross(c - a).z > 0.0,
                "mode {mode}: {tri:?} winds clockwise"
            );
        }
        for n in &got.normals {
            assert_eq!(*n, [0.0, 0.0, 1.0], "mode {mode}: computed normals");
        }
    }
}

/// Whether every corner of `m` carries its own triangle's face normal.
fn flat(m: &MeshData) -> Result<(), String> {
    for (k, tri) in m.indices.chunks_exact(3).enumerate() {
        let face = face_normal(m, tri);
        for &i in tri {
            let n = v3(m.normals[i as usize]);
            if (n - face).length() > 1e-6 {
                return Err(format!(
                    "triangle {k}, vertex {i}: normal {n}, face normal {face}"
                ));
            }
        }
    }
    Ok(())
}

#[test]
fn a_primitive_without_normal_gets_flat_normals() {
    // Two triangles folded 90° along their shared edge A–B: one faces +Z, the other −Y.
    let p = [
        [0.0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, -1.0],
    ];
    let indices = [0u32, 1, 2, 0, 3, 1];
    for indexed in [true, false] {
        let mut w = Writer::default();
        let rest = if indexed {
            let pos = w.floats(&p, "VEC3");
            let idx = w.indices(&indices, UNSIGNED_SHORT);
            json!({"meshes": [{"primitives": [{"attributes": {"POSITION": pos}, "indices": idx}]}], "nodes": [{"mesh": 0}]})
        } else {
            let corners: Vec<[f32; 3]> = indices.iter().map(|&i| p[i as usize]).collect();
            let pos = w.floats(&corners, "VEC3");
            json!({"meshes": [{"primitives": [{"attributes": {"POSITION": pos}}]}], "nodes": [{"mesh": 0}]})
        };
        let got = ok(&w.glb(rest)).primitives.remove(0).mesh;
        assert_eq!(got.triangle_count(), 2);
        // The shared corners are split: six vertices, each with its own face's normal.
        assert_eq!(got.positions.len(), 6, "indexed {indexed}");
        flat(&got).unwrap_or_else(|e| panic!("indexed {indexed}: {e}"));
        let faces: Vec<[f32; 3]> = got
            .indices
            .iter()
            .map(|&i| got.normals[i as usize])
            .collect();
        assert_eq!(faces[0], [0.0, 0.0, 1.0]);
        assert_eq!(faces[3], [0.0, -1.0, 0.0]);
        assert_eq!(got.tangents.len(), 6, "tangents for every corner");
    }
    // The check can fail: smooth (area-weighted) normals on the welded mesh are not flat.
    let smooth = MeshData {
        normals: shadelab::mesh::vertex_normals(&p, &indices),
        positions: p.to_vec(),
        uvs: vec![[0.0; 2]; 4],
        tangents: Vec::new(),
        indices: indices.to_vec(),
    };
    assert!(flat(&smooth).is_err());
}

// ---------------------------------------------------------------------------------------------
// Mirrored UVs (the idea of Khronos' NormalTangentMirrorTest)

/// A 2×1 quad facing +Z: the left half maps u 0 → 1 left to right, the right half mirrors it
/// (u 1 → 0), sharing the middle column of vertices. MikkTSpace must give the halves opposite
/// handedness, with B along image up on both, which needs the shared vertices split.
#[test]
fn mirrored_uvs_get_opposite_handedness_and_image_up_bitangents() {
    let positions = [
        [-1.0f32, 0.5, 0.0],
        [0.0, 0.5, 0.0],
        [1.0, 0.5, 0.0],
        [-1.0, -0.5, 0.0],
        [0.0, -0.5, 0.0],
        [1.0, -0.5, 0.0],
    ];
    // v = 0 on the top row (image up is +Y); u mirrored about the middle column.
    let uvs = [
        [0.0f32, 0.0],
        [1.0, 0.0],
        [0.0, 0.0],
        [0.0, 1.0],
        [1.0, 1.0],
        [0.0, 1.0],
    ];
    let indices = [0u32, 3, 1, 1, 3, 4, 1, 4, 2, 2, 4, 5];
    let mut w = Writer::default();
    let pos = w.floats(&positions, "VEC3");
    let nrm = w.floats(&[[0.0f32, 0.0, 1.0]; 6], "VEC3");
    let uv = w.floats(&uvs, "VEC2");
    let idx = w.indices(&indices, UNSIGNED_BYTE);
    let rest = json!({
        "meshes": [{"primitives": [{"attributes": {"POSITION": pos, "NORMAL": nrm, "TEXCOORD_0": uv}, "indices": idx}]}],
        "nodes": [{"mesh": 0}],
    });
    let got = ok(&w.glb(rest)).primitives.remove(0).mesh;
    assert_eq!(
        got.positions.len(),
        8,
        "the two shared middle vertices are split"
    );

    let half_w = |tris: std::ops::Range<usize>| -> f32 {
        let ws: Vec<f32> = tris
            .flat_map(|t| got.indices[3 * t..3 * t + 3].to_vec())
            .map(|i| got.tangents[i as usize][3])
            .collect();
        assert!(
            ws.iter().all(|&x| x == ws[0]),
            "one handedness per half: {ws:?}"
        );
        ws[0]
    };
    let (left, right) = (half_w(0..2), half_w(2..4));
    assert_eq!(
        left, -right,
        "the mirrored half has the opposite handedness"
    );
    for tri in got.indices.chunks_exact(3) {
        for &i in tri {
            let b = bitangent(&got, i as usize);
            assert!(
                b.dot(DVec3::Y) > 0.999,
                "B {b} at vertex {i} is not image up (+Y)"
            );
        }
    }
    assert_frames_follow_uvs(&got, 0.999, "mirrored quad");
    // T follows +u: +X on the left, −X on the right.
    assert!(tangent(got.tangents[got.indices[0] as usize]).x > 0.999);
    assert!(tangent(got.tangents[got.indices[11] as usize]).x < -0.999);
}

// ---------------------------------------------------------------------------------------------
// Materials and images

fn png(width: u32, height: u32) -> Vec<u8> {
    let img = image::RgbaImage::from_pixel(width, height, image::Rgba([200, 100, 50, 255]));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

fn data_uri(mime: &str, bytes: &[u8]) -> String {
    format!(
        "data:{mime};base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    )
}

#[test]
fn materials_map_base_color_normal_texture_and_double_sided() {
    let m = cube(1.0);
    let mut w = Writer::default();
    let mut prim = write_primitive(&mut w, &m, FULL);
    prim["material"] = json!(0);
    let diffuse = png(4, 2);
    let diffuse_view = w.view(&diffuse, None);
    let normal = png(2, 2);
    let rest = json!({
        "meshes": [{"primitives": [prim.clone(), {"attributes": prim["attributes"], "indices": prim["indices"]}]}],
        "nodes": [{"mesh": 0}],
        "images": [
            {"bufferView": diffuse_view, "mimeType": "image/png"},
            {"uri": data_uri("image/png", &normal)}
        ],
        "textures": [{"source": 0}, {"source": 1}],
        "materials": [{
            "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.25, 1.0, 0.75], "baseColorTexture": {"index": 0}},
            "normalTexture": {"index": 1, "scale": 0.5},
            "doubleSided": true
        }],
    });
    for bytes in [w.gltf(rest.clone()), w.glb(rest)] {
        let model = ok(&bytes);
        let mat = &model.primitives[0].material;
        assert_eq!(mat.base_color, [0.5, 0.25, 1.0, 0.75]);
        let d = mat.base_color_texture.as_ref().expect("diffuse map");
        assert_eq!((&*d.bytes, d.width, d.height), (&diffuse[..], 4, 2));
        let n = mat.normal_texture.as_ref().expect("normal map");
        assert_eq!(&*n.bytes, &normal[..]);
        assert_eq!(mat.normal_scale, 0.5);
        assert!(mat.double_sided);
        // No material: glTF's default.
        let default = &model.primitives[1].material;
        assert_eq!(default.base_color, [1.0; 4]);
        assert!(default.base_color_texture.is_none() && default.normal_texture.is_none());
        assert!(!default.double_sided);
    }
}

#[test]
fn extensions_texture_transform_emission_and_unlit() {
    let m = cube(1.0);
    let with_material = |material: Value, used: &[&str], required: &[&str]| {
        let mut w = Writer::default();
        let mut prim = write_primitive(&mut w, &m, FULL);
        prim["material"] = json!(0);
        let rest = json!({
            "meshes": [{"primitives": [prim]}],
            "nodes": [{"mesh": 0}],
            "images": [{"uri": data_uri("image/png", &png(2, 2))}],
            "textures": [{"source": 0}],
            "materials": [material],
            "extensionsUsed": used,
            "extensionsRequired": required,
        });
        w.glb(rest)
    };
    // KHR_texture_transform, required: the UVs carry T · R · S (offset, rotation, scale).
    let (offset, rotation, scale) = ([0.25, -0.5], std::f64::consts::FRAC_PI_2, [2.0, 3.0]);
    let transform = json!({"offset": offset, "rotation": rotation, "scale": scale});
    let t = "KHR_texture_transform";
    let model = ok(&with_material(
        json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "extensions": {t: transform}}}}),
        &[t],
        &[t],
    ));
    assert!(model.warnings.is_empty(), "{:?}", model.warnings);
    let got = &model.primitives[0].mesh;
    let (sin, cos) = rotation.sin_cos();
    for (i, uv) in m.uvs.iter().enumerate() {
        let (u, v) = (f64::from(uv[0]) * scale[0], f64::from(uv[1]) * scale[1]);
        let want = [
            cos * u + sin * v + offset[0],
            -sin * u + cos * v + offset[1],
        ];
        let uv = got.uvs[i];
        assert!(
            (f64::from(uv[0]) - want[0]).abs() < 1e-5 && (f64::from(uv[1]) - want[1]).abs() < 1e-5,
            "vertex {i}: {uv:?} vs {want:?}"
        );
    }
    // Control: without the extension the UVs pass through.
    let plain = ok(&with_material(
        json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}),
        &[],
        &[],
    ));
    assert_eq!(plain.primitives[0].mesh.uvs, m.uvs);
    // Its texCoord override is held to TEXCOORD_0 like textureInfo's own.
    assert_contains(
        &err(&with_material(
            json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "extensions": {t: {"texCoord": 1}}}}}),
            &[t],
            &[],
        )),
        &[
            "baseColorTexture.extensions.KHR_texture_transform.texCoord",
            "only TEXCOORD_0",
        ],
    );
    // Two textures with different transforms: the first's, and a warning naming both.
    let two = ok(&with_material(
        json!({"pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "extensions": {t: {"scale": [2, 2]}}}},
               "normalTexture": {"index": 0, "extensions": {t: {"scale": [4, 4]}}}}),
        &[t],
        &[],
    ));
    assert_eq!(two.primitives[0].mesh.uvs[1][0], m.uvs[1][0] * 2.0);
    assert!(
        two.warnings
            .iter()
            .any(|w| w.contains("normalTexture") && w.contains("baseColorTexture")),
        "{:?}",
        two.warnings
    );

    // Emission: factor × KHR_materials_emissive_strength, and its texture.
    let s = "KHR_materials_emissive_strength";
    let model = ok(&with_material(
        json!({"emissiveFactor": [1.0, 0.5, 0.25], "emissiveTexture": {"index": 0},
               "extensions": {s: {"emissiveStrength": 4.0}}}),
        &[s],
        &[s],
    ));
    let mat = &model.primitives[0].material;
    assert_eq!(mat.emissive, [4.0, 2.0, 1.0]);
    assert!(mat.emissive_texture.is_some() && !mat.unlit);
    // A texture under a zero factor emits nothing and is not even kept.
    let dark = ok(&with_material(
        json!({"emissiveTexture": {"index": 0}}),
        &[],
        &[],
    ));
    assert_eq!(dark.primitives[0].material.emissive, [0.0; 3]);
    assert!(dark.primitives[0].material.emissive_texture.is_none());
    assert_contains(
        &err(&with_material(
            json!({"emissiveFactor": [1, 1, 1], "extensions": {s: {"emissiveStrength": -1}}}),
            &[s],
            &[],
        )),
        &["KHR_materials_emissive_strength.emissiveStrength", "≥ 0"],
    );

    // Unlit.
    let u = "KHR_materials_unlit";
    let model = ok(&with_material(
        json!({"pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.4, 0.6, 1.0]}, "extensions": {u: {}}}),
        &[u],
        &[u],
    ));
    assert!(model.primitives[0].material.unlit);

    // Required and unsupported: refused by name (all of them); used only: a warning each.
    let required = err(&with_material(
        json!({}),
        &["KHR_draco_mesh_compression", "EXT_meshopt_compression", t],
        &["KHR_draco_mesh_compression", "EXT_meshopt_compression", t],
    ));
    assert_contains(
        &required,
        &[
            "extensionsRequired",
            "`KHR_draco_mesh_compression`, `EXT_meshopt_compression`",
            "not supported",
        ],
    );
    assert!(!required.contains(t), "{required}");
    let used = ok(&with_material(
        json!({}),
        &["KHR_materials_clearcoat", u],
        &[],
    ));
    assert_eq!(
        used.warnings,
        vec!["the extension `KHR_materials_clearcoat` is not supported and is ignored".to_string()]
    );
}

// ---------------------------------------------------------------------------------------------
// Hostile assets

/// A small valid asset (a cube) as (writer, rest) to break in various ways.
fn cube_asset() -> (Writer, Value) {
    single(&cube(1.0), FULL)
}

#[test]
fn non_gltf_bytes_are_refused() {
    for bytes in [
        &b""[..],
        b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR",
        b"hello",
        b"[1, 2, 3]",
        b"{\"asset\": 5}",
    ] {
        let e = err(bytes);
        assert!(
            e.contains("not a glTF asset") || e.contains("not a glTF 2.0 document"),
            "{e}"
        );
    }
    assert_contains(&err(b"{}"), &["missing field `asset`"]);
    assert_contains(
        &err(br#"{"asset": {"version": "1.0"}}"#),
        &["glTF 1.0 is not supported; convert it to 2.0"],
    );
    // A glTF 1.0 document as 1.0 writers wrote it: collections keyed by name, `scene` a
    // string, shader programs; with and without its version.
    let v1 = br#"{"asset": {"version": "1.1"}, "scene": "defaultScene",
        "scenes": {"defaultScene": {"nodes": ["node_1"]}},
        "meshes": {"mesh_1": {"primitives": []}}, "programs": {"p": {}}}"#;
    assert_contains(&err(v1), &["glTF 1.0 is not supported; convert it to 2.0"]);
    let unversioned = br#"{"scene": "defaultScene", "meshes": {"mesh_1": {}}}"#;
    assert_contains(&err(unversioned), &["glTF 1.0 is not supported"]);
    // Control: a broken 2.0 document is still named as a JSON error, not as 1.0.
    let broken = br#"{"asset": {"version": "2.0"}, "meshes": {"mesh_1": {}}}"#;
    let message = err(broken);
    assert!(!message.contains("1.0"), "{message}");
    assert_contains(&message, &["not a glTF 2.0 document"]);
    assert_contains(
        &err(br#"{"asset": {"version": "2.0"}, "extensionsRequired": ["KHR_draco_mesh_compression"]}"#),
        &["KHR_draco_mesh_compression", "not supported"],
    );
    assert_contains(&err(br#"{"asset": {"version": "2.0"}}"#), &["no triangles"]);
}

#[test]
fn truncated_and_malformed_glb_is_refused_at_every_length() {
    let (w, rest) = cube_asset();
    let bytes = w.glb(rest);
    ok(&bytes);
    for len in 0..bytes.len() {
        let cut = &bytes[..len];
        assert!(
            import(cut, &GltfLimits::default()).is_err(),
            "truncated to {len} bytes imported"
        );
    }
    assert_contains(
        &err(&bytes[..bytes.len() - 10]),
        &["truncated", "the header says the file is"],
    );
    // A header whose length is smaller than the header itself (underflows a naive parser).
    let mut short = b"glTF".to_vec();
    short.extend_from_slice(&2u32.to_le_bytes());
    short.extend_from_slice(&4u32.to_le_bytes());
    assert_contains(&err(&short), &["malformed binary glTF"]);
    // A JSON chunk claiming more than there is, with a correct total length.
    let mut lying = bytes.clone();
    lying[12..16].copy_from_slice(&(u32::MAX - 3).to_le_bytes());
    assert_contains(&err(&lying), &["truncated", "JSON chunk claims"]);
    let mut v1 = bytes.clone();
    v1[4] = 1;
    assert_contains(&err(&v1), &["glTF 1.0 is not supported; convert it to 2.0"]);
    v1[4] = 3;
    assert_contains(&err(&v1), &["version 3"]);
    let mut no_json = bytes.clone();
    no_json[16..20].copy_from_slice(b"BIN\0");
    assert_contains(&err(&no_json), &["first chunk must be the JSON chunk"]);
    // A .glb whose buffer expects the BIN chunk that is missing.
    let (w, rest) = cube_asset();
    let json = serde_json::to_vec(&w.doc(rest)).unwrap();
    assert_contains(&err(&glb(&json, None)), &["buffers[0]", "has no uri"]);
}

#[test]
fn external_uris_are_refused() {
    let (w, rest) = cube_asset();
    let message = "external URIs are refused: the importer reads no file and fetches nothing";
    for uri in [
        "mesh.bin",
        "http://example.com/mesh.bin",
        "../../etc/passwd",
        "file:///etc/passwd",
    ] {
        let mut doc = w.doc(rest.clone());
        doc["buffers"][0]["uri"] = json!(uri);
        let e = err(&serde_json::to_vec(&doc).unwrap());
        assert_contains(&e, &["buffers[0]", message, uri]);
        // In a .glb too, even for a second buffer that nothing uses.
        let mut doc = w.doc(rest.clone());
        doc["buffers"] = json!([{"byteLength": w.bin.len()}, {"byteLength": 4, "uri": uri}]);
        let e = err(&glb(&serde_json::to_vec(&doc).unwrap(), Some(&w.bin)));
        assert_contains(&e, &["buffers[1]", message]);
    }
    let mut with_image = rest.clone();
    with_image["images"] =
        json!([{"uri": data_uri("image/png", &png(1, 1))}, {"uri": "textures/wood.png"}]);
    assert_contains(
        &err(&w.gltf(with_image)),
        &["images[1]", message, "textures/wood.png"],
    );
}

/// Sets `pointer` (a JSON pointer, added if missing) in the cube asset's document, as .gltf.
fn broken(pointer: &str, value: Value) -> Vec<u8> {
    let (w, rest) = cube_asset();
    let mut doc = serde_json::from_slice::<Value>(&w.gltf(rest)).unwrap();
    let (parent, key) = pointer.rsplit_once('/').unwrap();
    match doc
        .pointer_mut(parent)
        .unwrap_or_else(|| panic!("no {parent}"))
    {
        Value::Object(o) => {
            o.insert(key.to_owned(), value);
        }
        Value::Array(a) => a[key.parse::<usize>().unwrap()] = value,
        other => panic!("{parent} is {other}"),
    }
    serde_json::to_vec(&doc).unwrap()
}

#[test]
fn out_of_range_indices_are_refused() {
    let m = cube(1.0);
    let mut bad = m.clone();
    bad.indices[7] = 99;
    let (w, rest) = single(&bad, FULL);
    assert_contains(
        &err(&w.glb(rest)),
        &[
            "meshes[0].primitives[0].indices",
            "index 99 (element 7) is out of range",
            "24 vertices",
        ],
    );
    // References to objects that do not exist.
    assert_contains(
        &err(&broken("/meshes/0/primitives/0/indices", json!(40))),
        &["names accessor 40", "5 accessors"],
    );
    assert_contains(
        &err(&broken("/nodes/0/mesh", json!(3))),
        &["nodes[0].mesh", "names mesh 3"],
    );
    assert_contains(
        &err(&broken("/scenes/0/nodes/0", json!(9))),
        &["scenes[0].nodes[0]", "names node 9"],
    );
    assert_contains(
        &err(&broken("/accessors/0/bufferView", json!(77))),
        &["names buffer view 77"],
    );
    assert_contains(
        &err(&broken("/bufferViews/0/buffer", json!(2))),
        &["bufferViews[0].buffer", "names buffer 2"],
    );
    assert_contains(
        &err(&broken("/scene", json!(4))),
        &["scene", "names scene 4"],
    );
}

#[test]
fn accessors_past_their_view_or_buffer_are_refused() {
    // POSITION: 24 VEC3 FLOAT in a 288-byte view.
    assert_contains(
        &err(&broken("/accessors/0/count", json!(25))),
        &["accessors[0]", "25 elements of 12 bytes every 12 from byte 0 run past the end of bufferViews[0] (288 bytes)"],
    );
    assert_contains(
        &err(&broken("/accessors/0/byteOffset", json!(4))),
        &["from byte 4 run past the end of bufferViews[0]"],
    );
    assert_contains(
        &err(&broken("/bufferViews/0/byteLength", json!(100_000))),
        &["bufferViews[0]", "run past the end of buffers[0]"],
    );
    assert_contains(
        &err(&broken("/bufferViews/0/byteOffset", json!(u64::MAX))),
        &["bufferViews[0]", "run past the end of buffers[0]"],
    );
    assert_contains(
        &err(&broken("/buffers/0/byteLength", json!(1_000_000))),
        &["buffers[0]", "byteLength is 1000000"],
    );
    // A stride smaller than an element (VEC3 FLOAT is 12 bytes).
    assert_contains(
        &err(&broken("/bufferViews/0/byteStride", json!(8))),
        &[
            "bufferViews[0].byteStride",
            "is 8, smaller than one element",
        ],
    );
    // A stride that is large enough but walks off the end.
    assert_contains(
        &err(&broken("/bufferViews/0/byteStride", json!(16))),
        &["run past the end of bufferViews[0]"],
    );
    // No bufferView and not sparse: a would-be all-zero accessor.
    let (w, rest) = cube_asset();
    let mut doc = serde_json::from_slice::<Value>(&w.gltf(rest)).unwrap();
    doc["accessors"][0]
        .as_object_mut()
        .unwrap()
        .remove("bufferView");
    assert_contains(
        &err(&serde_json::to_vec(&doc).unwrap()),
        &["accessors[0]", "has no bufferView"],
    );
}

#[test]
fn huge_counts_are_refused_before_allocating() {
    for count in [u64::MAX, u64::MAX / 12 + 1, 1 << 40, 50_000_000] {
        // POSITION count: over the vertex limit, or past the view.
        let e = err(&broken("/accessors/0/count", json!(count)));
        assert!(
            e.contains("vertices") || e.contains("run past the end"),
            "{e}"
        );
        // Index count: over the triangle budget (a multiple of 3), or not a multiple of 3.
        let e = err(&broken("/accessors/4/count", json!(count - count % 3)));
        assert!(e.contains("triangles"), "{e}");
    }
    let e = err(&broken("/accessors/4/count", json!(13)));
    assert_contains(&e, &["13 indices", "not a multiple of 3"]);
    // The triangle budget is the caller's.
    let limits = GltfLimits {
        max_triangles: 11,
        ..GltfLimits::default()
    };
    let (w, rest) = cube_asset();
    assert_contains(
        &err_with(&w.glb(rest), &limits),
        &["more than 11 triangles"],
    );
    // A mesh instanced by many nodes counts every time.
    let (w, mut rest) = cube_asset();
    rest["nodes"] = json!(vec![json!({"mesh": 0}); 1000]);
    rest["scenes"] = json!([{"nodes": (0..1000).collect::<Vec<_>>()}]);
    let limits = GltfLimits {
        max_triangles: 12 * 999,
        ..GltfLimits::default()
    };
    assert_contains(
        &err_with(&w.glb(rest.clone()), &limits),
        &["more than 11988 triangles"],
    );
    let limits = GltfLimits {
        max_primitives: 100,
        ..GltfLimits::default()
    };
    assert_contains(
        &err_with(&w.glb(rest), &limits),
        &["more than 100 primitives"],
    );
    // A JSON document with too many values is refused before it is parsed.
    let limits = GltfLimits {
        max_json_values: 50,
        ..GltfLimits::default()
    };
    let (w, rest) = cube_asset();
    assert_contains(&err_with(&w.gltf(rest), &limits), &["more than 50 values"]);
    let limits = GltfLimits {
        max_bytes: 100,
        ..GltfLimits::default()
    };
    let (w, rest) = cube_asset();
    assert_contains(
        &err_with(&w.glb(rest), &limits),
        &["at most 100 are allowed"],
    );
}

#[test]
fn bad_component_and_element_types_are_refused() {
    assert_contains(
        &err(&broken("/accessors/0/componentType", json!(5130))),
        &["accessors[0].componentType", "is not a glTF component type"],
    );
    assert_contains(
        &err(&broken("/accessors/0/type", json!("VEC7"))),
        &["accessors[0].type", "is not a glTF accessor type"],
    );
    assert_contains(
        &err(&broken("/accessors/0/type", json!("VEC2"))),
        &[
            "meshes[0].primitives[0].attributes.POSITION",
            "expected VEC3 FLOAT; accessors[0] is VEC2 FLOAT",
        ],
    );
    assert_contains(
        &err(&broken("/accessors/0/componentType", json!(UNSIGNED_SHORT))),
        &["expected VEC3 FLOAT; accessors[0] is VEC3 UNSIGNED_SHORT"],
    );
    assert_contains(
        &err(&broken("/accessors/4/componentType", json!(FLOAT))),
        &[
            "meshes[0].primitives[0].indices",
            "expected SCALAR UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
        ],
    );
    assert_contains(
        &err(&broken("/accessors/3/type", json!("MAT2"))),
        &["attributes.TANGENT", "expected VEC4 FLOAT"],
    );
    assert_contains(
        &err(&broken("/meshes/0/primitives/0/mode", json!(9))),
        &["mode", "not a glTF primitive mode"],
    );
    assert_contains(
        &err(&broken(
            "/meshes/0/primitives/0/attributes",
            json!({"NORMAL": 1}),
        )),
        &["has no POSITION"],
    );
    assert_contains(
        &err(&broken("/accessors/1/count", json!(12))),
        &["attributes.NORMAL", "has 12 elements, but POSITION has 24"],
    );
    // Normalized 16-bit UVs are legal.
    let (mut w, mut rest) = cube_asset();
    let uv16: Vec<u8> = cube(1.0)
        .uvs
        .iter()
        .flatten()
        .flat_map(|&x| ((x * 65535.0) as u16).to_le_bytes())
        .collect();
    let view = w.view(&uv16, None);
    let acc = w.accessor(json!({"bufferView": view, "componentType": UNSIGNED_SHORT, "normalized": true, "count": 24, "type": "VEC2"}));
    rest["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(acc);
    let got = ok(&w.glb(rest)).primitives.remove(0).mesh;
    assert_eq!(got.uvs, cube(1.0).uvs);
}

#[test]
fn non_finite_values_hierarchy_cycles_and_images_are_refused() {
    let mut m = cube(1.0);
    m.positions[3][1] = f32::NAN;
    let (w, rest) = single(&m, FULL);
    assert_contains(
        &err(&w.glb(rest)),
        &["attributes.POSITION", "element 3 is not finite"],
    );

    let (w, mut rest) = cube_asset();
    rest["nodes"] = json!([{"mesh": 0, "children": [1]}, {"children": [0]}]);
    assert_contains(
        &err(&w.glb(rest.clone())),
        &["nodes[1].children[0]", "reaches nodes[0] a second time"],
    );
    rest["nodes"] = json!([{"mesh": 0, "rotation": [0, 0, 0, 0]}]);
    assert_contains(
        &err(&w.glb(rest.clone())),
        &["nodes[0].rotation", "not a rotation"],
    );

    // A deep chain of nodes does not overflow the stack.
    let depth = 50_000;
    let mut nodes: Vec<Value> = (0..depth).map(|i| json!({"children": [i + 1]})).collect();
    nodes.push(json!({"mesh": 0}));
    rest["nodes"] = json!(nodes);
    rest["scenes"] = json!([{"nodes": [0]}]);
    assert_eq!(ok(&w.glb(rest)).primitives.len(), 1);

    let jpeg = [0xFF, 0xD8, 0xFF, 0xE0, 0, 16, b'J', b'F', b'I', b'F', 0];
    let with_image = |image: Value, tex_coord: u32| {
        let (w, mut rest) = cube_asset();
        rest["meshes"][0]["primitives"][0]["material"] = json!(0);
        rest["images"] = json!([image]);
        rest["textures"] = json!([{"source": 0}]);
        rest["materials"] = json!([{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": tex_coord}}}]);
        w.gltf(rest)
    };
    assert_contains(
        &err(&with_image(
            json!({"uri": data_uri("image/jpeg", &jpeg)}),
            0,
        )),
        &["images[0]", "truncated or corrupt"],
    );
    assert_contains(
        &err(&with_image(
            json!({"uri": data_uri("image/webp", &jpeg)}),
            0,
        )),
        &["only PNG and JPEG images are supported (this one is image/webp)"],
    );
    assert_contains(
        &err(&with_image(
            json!({"uri": data_uri("image/png", b"GIF89a....")}),
            0,
        )),
        &["is neither a PNG nor a JPEG image"],
    );
    assert_contains(
        &err(&with_image(
            json!({"uri": data_uri("image/png", &png(1, 1))}),
            1,
        )),
        &["baseColorTexture.texCoord", "only TEXCOORD_0 is supported"],
    );
    let mut huge = png(1, 1);
    huge[16..20].copy_from_slice(&30000u32.to_be_bytes());
    huge[20..24].copy_from_slice(&30000u32.to_be_bytes());
    assert_contains(
        &err(&with_image(json!({"uri": data_uri("image/png", &huge)}), 0)),
        &["images[0]", "30000×30000"],
    );
    ok(&with_image(
        json!({"uri": data_uri("image/png", &png(3, 3))}),
        0,
    ));
}

#[test]
fn points_and_lines_are_skipped_with_a_warning() {
    let (w, mut rest) = cube_asset();
    let triangles = rest["meshes"][0]["primitives"][0].clone();
    let mut points = triangles.clone();
    points["mode"] = json!(0);
    rest["meshes"][0]["primitives"] = json!([points.clone(), triangles]);
    let model = ok(&w.glb(rest.clone()));
    assert_eq!(model.primitives.len(), 1);
    assert!(
        model
            .warnings
            .iter()
            .any(|w| w.contains("primitives[0]") && w.contains("not drawn")),
        "{:?}",
        model.warnings
    );
    rest["meshes"][0]["primitives"] = json!([points]);
    assert_contains(&err(&w.glb(rest)), &["no triangles", "not drawn"]);
}

/// Random byte flips and truncations of valid assets: import may fail, but never panics.
#[test]
fn mutated_assets_never_panic() {
    let m = sphere(1.0, 6, 4);
    let (w, rest) = single(
        &m,
        Options {
            tangents: false,
            ..FULL
        },
    );
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for original in [w.glb(rest.clone()), w.gltf(rest)] {
        ok(&original);
        for _ in 0..1500 {
            let mut bytes = original.clone();
            for _ in 0..1 + next() % 4 {
                let at = (next() % bytes.len() as u64) as usize;
                bytes[at] = match next() % 4 {
                    0 => 0,
                    1 => 0xFF,
                    2 => bytes[at].wrapping_add(1),
                    _ => next() as u8,
                };
            }
            let _ = import(&bytes, &GltfLimits::default());
        }
    }
}

#[test]
fn errors_are_typed() {
    assert!(matches!(
        import(b"glTF", &GltfLimits::default()),
        Err(GltfError::Glb(_))
    ));
    assert!(matches!(
        import(
            &broken("/buffers/0/uri", json!("a.bin")),
            &GltfLimits::default()
        ),
        Err(GltfError::ExternalUri {
            what: "buffers",
            index: 0,
            ..
        })
    ));
}

#[test]
fn sparse_accessors_substitute_values() {
    let m = cube(1.0);
    let (mut w, rest) = cube_asset();
    let indices = w.view(&[5u8, 7], None);
    let values: Vec<u8> = [[9.0f32, 8.0, 7.0], [1.0, 2.0, 3.0]]
        .iter()
        .flatten()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    let values = w.view(&values, None);
    let sparse = json!({"count": 2, "indices": {"bufferView": indices, "componentType": UNSIGNED_BYTE}, "values": {"bufferView": values}});
    w.accessors[0]["sparse"] = sparse.clone();
    let got = ok(&w.glb(rest.clone())).primitives.remove(0).mesh;
    assert_eq!(got.positions[5], [9.0, 8.0, 7.0]);
    assert_eq!(got.positions[7], [1.0, 2.0, 3.0]);
    assert_eq!(got.positions[6], m.positions[6]);

    // Without a bufferView, the base is zeros.
    w.accessors[0].as_object_mut().unwrap().remove("bufferView");
    let got = ok(&w.glb(rest.clone())).primitives.remove(0).mesh;
    assert_eq!(got.positions[5], [9.0, 8.0, 7.0]);
    assert_eq!(got.positions[6], [0.0; 3]);

    let mut bad = sparse.clone();
    bad["count"] = json!(3);
    w.accessors[0]["sparse"] = bad;
    assert_contains(
        &err(&w.glb(rest.clone())),
        &["accessors[0].sparse.indices", "run past the end"],
    );
    let out_of_range = w.view(&[5u8, 24], None);
    let mut bad = sparse;
    bad["indices"]["bufferView"] = json!(out_of_range);
    w.accessors[0]["sparse"] = bad;
    assert_contains(
        &err(&w.glb(rest.clone())),
        &[
            "accessors[0].sparse.indices",
            "index 24 (element 1) is out of range",
        ],
    );
}
