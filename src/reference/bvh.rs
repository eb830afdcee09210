//! Triangle meshes for the reference: f64 Möller–Trumbore intersection over a bounding volume
//! hierarchy built with the binned surface area heuristic, in object space.
//!
//! Built once per render; traversal is allocation-free (a fixed stack) so that it can run per
//! pixel on every rayon worker.

use glam::DVec3;

/// Triangles per leaf below which a node is never split.
const LEAF_SIZE: usize = 4;
/// Leaves are kept no larger than this even when the heuristic says a split does not pay.
const MAX_LEAF_SIZE: usize = 16;
/// Bins of the binned SAH.
const BINS: usize = 16;
/// Below this depth the SAH chooses the split; deeper, the median does (depth ≤ ~64 + log₂ n).
const SAH_MAX_DEPTH: usize = 64;
/// Traversal stack; larger than any depth the build can produce (≤ SAH_MAX_DEPTH + 23 for 4M).
const STACK_SIZE: usize = 128;
/// |e₁ × e₂| below this times |e₁|·|e₂| (collinear up to rounding) is a degenerate triangle:
/// zero area, no hit.
const DEGENERATE_SINE: f64 = 1e-12;

#[derive(Clone, Copy, Debug)]
struct Triangle {
    v0: DVec3,
    e1: DVec3,
    e2: DVec3,
    /// Vertex indices into [`TriangleBvh::normals`].
    vertices: [u32; 3],
    /// The triangle's position in the list given to [`TriangleBvh::build`].
    index: u32,
}

#[derive(Clone, Copy, Debug)]
pub(super) struct Node {
    pub min: DVec3,
    pub max: DVec3,
    /// Leaf: first item (triangle or object) in leaf order; interior: the left child (the right
    /// one follows it).
    pub first: u32,
    /// Items in a leaf; 0 for an interior node.
    pub count: u32,
}

/// A ray crossing a mesh triangle, in object space.
#[derive(Clone, Copy, Debug)]
pub struct MeshHit {
    pub t: f64,
    /// Outward face normal by winding (counter-clockwise is the front), not normalised.
    pub face_normal: DVec3,
    /// Barycentric interpolation of the vertex normals (may be zero: the caller guards it).
    pub vertex_normal: DVec3,
    /// The triangle's position in the list given to [`TriangleBvh::build`], its vertex
    /// indices, and the barycentric weights of those vertices at the crossing (summing to 1).
    pub triangle: u32,
    pub vertices: [u32; 3],
    pub weights: [f64; 3],
    /// The edges v1 − v0 and v2 − v0 (spanning the triangle's plane).
    pub edges: [DVec3; 2],
}

#[derive(Clone, Debug, Default)]
pub struct TriangleBvh {
    triangles: Vec<Triangle>,
    nodes: Vec<Node>,
    normals: Vec<DVec3>,
}

impl TriangleBvh {
    /// From object-space positions, triangles as vertex index triples, and per-vertex normals
    /// (same length as `positions`). Triangles with an out-of-range index, a non-finite vertex
    /// or zero area are left out: they can never be hit.
    pub fn build(positions: &[DVec3], triangles: &[[u32; 3]], normals: Vec<DVec3>) -> Self {
        let vertex = |i: u32| positions.get(i as usize).copied().filter(|p| p.is_finite());
        let mut kept = Vec::with_capacity(triangles.len());
        for (index, &tri) in triangles.iter().enumerate() {
            let (Some(a), Some(b), Some(c)) = (vertex(tri[0]), vertex(tri[1]), vertex(tri[2]))
            else {
                continue;
            };
            let (e1, e2) = (b - a, c - a);
            let area2 = e1.cross(e2).length();
            let has_area = area2 > DEGENERATE_SINE * e1.length() * e2.length();
            if !has_area || !area2.is_finite() {
                continue;
            }
            kept.push(Triangle {
                v0: a,
                e1,
                e2,
                vertices: tri,
                index: index as u32,
            });
        }
        let normals = if normals.len() == positions.len() {
            normals
        } else {
            vec![DVec3::ZERO; positions.len()]
        };
        let mut bvh = Self {
            triangles: kept,
            nodes: Vec::new(),
            normals,
        };
        bvh.build_nodes();
        bvh
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The object-space box of the kept triangles (the root node's), `None` without any.
    pub fn bounds(&self) -> Option<(DVec3, DVec3)> {
        self.nodes.first().map(|node| (node.min, node.max))
    }

    fn build_nodes(&mut self) {
        let bounds: Vec<(DVec3, DVec3)> = self.triangles.iter().map(triangle_bounds).collect();
        let (nodes, order) = build_tree(&bounds, LEAF_SIZE, MAX_LEAF_SIZE);
        self.nodes = nodes;
        // Put the triangles in leaf order so that a leaf is a contiguous run.
        let triangles = order.iter().map(|&i| self.triangles[i as usize]).collect();
        self.triangles = triangles;
    }

    /// The nearest crossing with `t` in `[t_min, t_max]` that `accept(t, face_normal)` allows
    /// (the caller's clip and cull rule); `origin + t·dir` in object space.
    pub fn intersect(
        &self,
        origin: DVec3,
        dir: DVec3,
        t_min: f64,
        mut t_max: f64,
        mut accept: impl FnMut(f64, DVec3) -> bool,
    ) -> Option<MeshHit> {
        if self.nodes.is_empty() {
            return None;
        }
        let inv_dir = DVec3::ONE / dir;
        let mut best: Option<(f64, usize, f64, f64)> = None;
        let mut stack = [0u32; STACK_SIZE];
        let mut top = 0usize;
        let mut current = 0usize;
        loop {
            let node = &self.nodes[current];
            if node.count > 0 {
                let first = node.first as usize;
                for (k, tri) in self.triangles[first..first + node.count as usize]
                    .iter()
                    .enumerate()
                {
                    if let Some((t, u, v)) = moller_trumbore(tri, origin, dir) {
                        if t >= t_min && t <= t_max && accept(t, tri.e1.cross(tri.e2)) {
                            t_max = t;
                            best = Some((t, first + k, u, v));
                        }
                    }
                }
            } else {
                let left = node.first as usize;
                let right = left + 1;
                let hit_left = slab_entry(&self.nodes[left], origin, inv_dir, t_min, t_max);
                let hit_right = slab_entry(&self.nodes[right], origin, inv_dir, t_min, t_max);
                match (hit_left, hit_right) {
                    (Some(a), Some(b)) => {
                        let (near, far) = if a <= b { (left, right) } else { (right, left) };
                        if top < STACK_SIZE {
                            stack[top] = far as u32;
                            top += 1;
                        }
                        current = near;
                        continue;
                    }
                    (Some(_), None) => {
                        current = left;
                        continue;
                    }
                    (None, Some(_)) => {
                        current = right;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            if top == 0 {
                break;
            }
            top -= 1;
            current = stack[top] as usize;
        }
        best.map(|(t, index, u, v)| {
            let tri = &self.triangles[index];
            let [a, b, c] = tri.vertices.map(|i| self.normals[i as usize]);
            let weights = [1.0 - u - v, u, v];
            MeshHit {
                t,
                face_normal: tri.e1.cross(tri.e2),
                vertex_normal: weights[0] * a + weights[1] * b + weights[2] * c,
                triangle: tri.index,
                vertices: tri.vertices,
                weights,
                edges: [tri.e1, tri.e2],
            }
        })
    }
}

/// A binned-SAH tree over boxes (`bounds[i]` is item i's (min, max)): the nodes, the root first,
/// and the items in leaf order (a leaf's `first..first + count` indexes that order). A node of at
/// most `leaf_size` items is never split; one of more than `max_leaf_size` always is. The same
/// builder serves the triangles of a mesh and the objects of a scene
/// ([`super::objects::ObjectBvh`]). No items, no nodes.
pub(super) fn build_tree(
    bounds: &[(DVec3, DVec3)],
    leaf_size: usize,
    max_leaf_size: usize,
) -> (Vec<Node>, Vec<u32>) {
    let n = bounds.len();
    let mut nodes = Vec::new();
    if n == 0 {
        return (nodes, Vec::new());
    }
    let centroids: Vec<DVec3> = bounds.iter().map(|(lo, hi)| 0.5 * (*lo + *hi)).collect();
    let mut order: Vec<u32> = (0..n as u32).collect();
    nodes.reserve(2 * n / leaf_size.max(1) + 1);
    let blank = Node {
        min: DVec3::ZERO,
        max: DVec3::ZERO,
        first: 0,
        count: 0,
    };
    nodes.push(blank);
    // (node index, start, end, depth): an explicit work list, so no recursion depth limit.
    let mut work = vec![(0usize, 0usize, n, 0usize)];
    while let Some((node, start, end, depth)) = work.pop() {
        let (min, max) = order[start..end]
            .iter()
            .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &i| {
                (lo.min(bounds[i as usize].0), hi.max(bounds[i as usize].1))
            });
        nodes[node].min = min;
        nodes[node].max = max;
        let count = end - start;
        let split = if count <= leaf_size {
            None
        } else {
            choose_split(
                &mut order[start..end],
                bounds,
                &centroids,
                depth,
                (min, max),
                max_leaf_size,
            )
        };
        match split {
            Some(mid) => {
                let left = nodes.len();
                nodes.push(blank);
                nodes.push(blank);
                nodes[node].first = left as u32;
                nodes[node].count = 0;
                work.push((left + 1, start + mid, end, depth + 1));
                work.push((left, start, start + mid, depth + 1));
            }
            None => {
                nodes[node].first = start as u32;
                nodes[node].count = count as u32;
            }
        }
    }
    (nodes, order)
}

fn triangle_bounds(tri: &Triangle) -> (DVec3, DVec3) {
    let (b, c) = (tri.v0 + tri.e1, tri.v0 + tri.e2);
    (tri.v0.min(b).min(c), tri.v0.max(b).max(c))
}

fn surface_area(min: DVec3, max: DVec3) -> f64 {
    let e = (max - min).max(DVec3::ZERO);
    2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
}

/// Partitions `order` and returns the size of the left part, or `None` for a leaf.
fn choose_split(
    order: &mut [u32],
    bounds: &[(DVec3, DVec3)],
    centroids: &[DVec3],
    depth: usize,
    (node_min, node_max): (DVec3, DVec3),
    max_leaf_size: usize,
) -> Option<usize> {
    let count = order.len();
    let (cmin, cmax) = order
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &i| {
            (lo.min(centroids[i as usize]), hi.max(centroids[i as usize]))
        });
    let extent = cmax - cmin;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let median = |order: &mut [u32]| {
        let mid = order.len() / 2;
        order.select_nth_unstable_by(mid, |&a, &b| {
            centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
        });
        Some(mid)
    };
    let spread = extent[axis] > 0.0; // false for NaN too
    if !spread {
        // Every centroid in one place: no split separates them; keep leaves bounded anyway.
        return if count <= max_leaf_size {
            None
        } else {
            median(order)
        };
    }
    if depth >= SAH_MAX_DEPTH {
        return median(order);
    }

    let bin_of = |i: u32| {
        let f = (centroids[i as usize][axis] - cmin[axis]) / extent[axis];
        ((f * BINS as f64) as usize).min(BINS - 1)
    };
    let mut bin_count = [0usize; BINS];
    let mut bin_bounds = [(DVec3::INFINITY, DVec3::NEG_INFINITY); BINS];
    for &i in order.iter() {
        let b = bin_of(i);
        bin_count[b] += 1;
        bin_bounds[b].0 = bin_bounds[b].0.min(bounds[i as usize].0);
        bin_bounds[b].1 = bin_bounds[b].1.max(bounds[i as usize].1);
    }
    // Cost of splitting after bin k, from prefix and suffix sweeps.
    let mut left_cost = [0.0; BINS];
    let (mut lo, mut hi, mut n) = (DVec3::INFINITY, DVec3::NEG_INFINITY, 0usize);
    for k in 0..BINS - 1 {
        lo = lo.min(bin_bounds[k].0);
        hi = hi.max(bin_bounds[k].1);
        n += bin_count[k];
        left_cost[k] = if n == 0 {
            0.0
        } else {
            surface_area(lo, hi) * n as f64
        };
    }
    let (mut best_k, mut best_cost) = (usize::MAX, f64::INFINITY);
    let (mut lo, mut hi, mut n) = (DVec3::INFINITY, DVec3::NEG_INFINITY, 0usize);
    for k in (0..BINS - 1).rev() {
        lo = lo.min(bin_bounds[k + 1].0);
        hi = hi.max(bin_bounds[k + 1].1);
        n += bin_count[k + 1];
        let right_cost = if n == 0 {
            0.0
        } else {
            surface_area(lo, hi) * n as f64
        };
        let cost = left_cost[k] + right_cost;
        if n > 0 && n < count && cost < best_cost {
            best_cost = cost;
            best_k = k;
        }
    }
    // Relative costs: one traversal step against one triangle test.
    let leaf_cost = count as f64;
    let area = surface_area(node_min, node_max).max(f64::MIN_POSITIVE);
    let split_cost = 1.0 + best_cost / area;
    if best_k == usize::MAX {
        return if count <= max_leaf_size {
            None
        } else {
            median(order)
        };
    }
    if split_cost >= leaf_cost && count <= max_leaf_size {
        return None;
    }
    // Partition in place: bins ≤ best_k to the left.
    let mut left = 0;
    for j in 0..count {
        if bin_of(order[j]) <= best_k {
            order.swap(left, j);
            left += 1;
        }
    }
    Some(left)
}

/// The entry distance of the ray into a node's box, if it overlaps `[t_min, t_max]`.
fn slab_entry(node: &Node, origin: DVec3, inv_dir: DVec3, t_min: f64, t_max: f64) -> Option<f64> {
    let t0 = (node.min - origin) * inv_dir;
    let t1 = (node.max - origin) * inv_dir;
    // f64::min/max drop a NaN operand (0·∞ on a slab plane), which keeps the test conservative.
    let near = t0.min(t1);
    let far = t0.max(t1);
    let enter = near.x.max(near.y).max(near.z).max(t_min);
    let exit = far.x.min(far.y).min(far.z).min(t_max);
    // A relative margin so that rounding in the box test never drops a triangle on its face.
    (enter <= exit + 4.0 * f64::EPSILON * exit.abs()).then_some(enter)
}

/// Möller–Trumbore: (t, u, v) with the crossing at (1 − u − v)·v0 + u·v1 + v·v2.
fn moller_trumbore(tri: &Triangle, origin: DVec3, dir: DVec3) -> Option<(f64, f64, f64)> {
    let p = dir.cross(tri.e2);
    let det = tri.e1.dot(p);
    if det == 0.0 || !det.is_finite() {
        return None; // the ray lies in the triangle's plane
    }
    let inv = 1.0 / det;
    let s = origin - tri.v0;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(tri.e1);
    let v = dir.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = tri.e2.dot(q) * inv;
    t.is_finite().then_some((t, u, v))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid of 2·n² triangles over [0,1]² at z = 0, facing +Z.
    fn grid(n: u32) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let mut positions = vec![];
        for j in 0..=n {
            for i in 0..=n {
                positions.push(DVec3::new(i as f64 / n as f64, j as f64 / n as f64, 0.0));
            }
        }
        let at = |i: u32, j: u32| j * (n + 1) + i;
        let mut tris = vec![];
        for j in 0..n {
            for i in 0..n {
                tris.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                tris.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        (positions, tris)
    }

    #[test]
    fn bvh_finds_the_same_hits_as_brute_force() {
        let (mut positions, tris) = grid(40);
        // Bend it so that boxes overlap in depth.
        for p in &mut positions {
            p.z = (p.x * 7.0).sin() * 0.2 + (p.y * 5.0).cos() * 0.1;
        }
        let bvh = TriangleBvh::build(&positions, &tris, vec![]);
        assert!(bvh.nodes.len() > 100);
        let mut hits = 0;
        for k in 0..2000 {
            let x = (k as f64 * 0.618_033_988_7).fract() * 1.2 - 0.1;
            let y = (k as f64 * 0.414_213_562_3).fract() * 1.2 - 0.1;
            let origin = DVec3::new(x, y, 3.0);
            let dir = DVec3::new(0.05, -0.03, -1.0);
            let fast = bvh
                .intersect(origin, dir, 0.0, 100.0, |_, _| true)
                .map(|h| h.t);
            let brute = bvh
                .triangles
                .iter()
                .filter_map(|t| moller_trumbore(t, origin, dir).map(|h| h.0))
                .filter(|&t| (0.0..=100.0).contains(&t))
                .min_by(f64::total_cmp);
            assert_eq!(fast, brute, "ray {k}");
            hits += fast.is_some() as u32;
        }
        assert!(hits > 1000, "{hits}");
    }

    #[test]
    fn degenerate_and_invalid_triangles_are_dropped() {
        let positions = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(2.0, 0.0, 0.0)];
        let tris = [[0, 1, 3], [0, 0, 1], [0, 1, 9], [0, 1, 2]];
        let bvh = TriangleBvh::build(&positions, &tris, vec![]);
        assert_eq!(bvh.triangle_count(), 1);
        let hit = bvh.intersect(DVec3::new(0.2, 0.2, 1.0), -DVec3::Z, 0.0, 10.0, |_, _| true);
        let hit = hit.unwrap();
        assert!((hit.t - 1.0).abs() < 1e-15);
        assert_eq!(hit.vertex_normal, DVec3::ZERO); // no normals given: the guard's job
        assert!(hit.face_normal.z > 0.0);
    }

    #[test]
    fn many_identical_triangles_stay_bounded() {
        let positions = vec![DVec3::ZERO, DVec3::X, DVec3::Y];
        let tris = vec![[0u32, 1, 2]; 1000];
        let bvh = TriangleBvh::build(&positions, &tris, vec![]);
        assert!(bvh.nodes.iter().all(|n| n.count as usize <= MAX_LEAF_SIZE));
        assert!(bvh
            .intersect(DVec3::new(0.1, 0.1, 1.0), -DVec3::Z, 0.0, 10.0, |_, _| true)
            .is_some());
    }
}
