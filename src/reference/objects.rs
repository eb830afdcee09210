//! The scene's objects for the reference: a bounding volume hierarchy over every prepared
//! object's world-space box (the top level; a mesh's own triangles have theirs, [`super::bvh`]),
//! so that a camera ray tests only the objects whose boxes it enters, nearest box first, and
//! stops once the next box starts beyond the nearest hit.
//!
//! The boxes are padded well beyond any rounding of the intersection code, so that a hit the
//! brute-force loop over every object would find always lies inside its object's box: skipping
//! a box can never lose it. Which hit wins is decided by the caller ([`super::Tracer`]), by the
//! brute-force loop's own rule, so the picture is the same bit for bit.

use super::bvh::{build_tree, Node};
use glam::{DMat3, DMat4, DVec3};

/// Objects per leaf below which a node is never split: one, since an object's test (a quartic
/// for a torus, a whole triangle BVH for a mesh) costs far more than a box.
const LEAF_SIZE: usize = 1;
/// Leaves are kept no larger than this even when the heuristic says a split does not pay.
const MAX_LEAF_SIZE: usize = 4;
/// Traversal stack: larger than any depth the builder produces (≤ 64 + log₂ n + 1).
const STACK_SIZE: usize = 128;
/// A box is padded by this times the condition number of the object's transform times its
/// scale (its size plus its distance from the eye and the origin): many orders of magnitude
/// beyond the rounding of the object-space intersection, mapped back to world space.
const PAD: f64 = 1e-7;

/// A ray in world space, with what the slab test needs precomputed.
#[derive(Clone, Copy, Debug)]
struct Ray {
    origin: DVec3,
    dir: DVec3,
    inv_dir: DVec3,
}

/// The object hierarchy of one render.
#[derive(Clone, Debug, Default)]
pub struct ObjectBvh {
    nodes: Vec<Node>,
    /// Object indices in leaf order, with their boxes.
    order: Vec<u32>,
    boxes: Vec<(DVec3, DVec3)>,
    /// Objects without a finite box: tested for every ray, before the tree.
    unbounded: Vec<u32>,
}

impl ObjectBvh {
    /// `boxes[i]` is object i's padded world-space box ([`world_box`]), `None` when it has no
    /// finite one (such an object is tested for every ray).
    pub fn build(boxes: &[Option<(DVec3, DVec3)>]) -> Self {
        let mut bounded = Vec::with_capacity(boxes.len());
        let mut bounds = Vec::with_capacity(boxes.len());
        let mut unbounded = Vec::new();
        for (index, b) in boxes.iter().enumerate() {
            match b {
                Some(b) => {
                    bounded.push(index as u32);
                    bounds.push(*b);
                }
                None => unbounded.push(index as u32),
            }
        }
        let (nodes, order) = build_tree(&bounds, LEAF_SIZE, MAX_LEAF_SIZE);
        Self {
            nodes,
            order: order.iter().map(|&k| bounded[k as usize]).collect(),
            boxes: order.iter().map(|&k| bounds[k as usize]).collect(),
            unbounded,
        }
    }

    /// Calls `visit(i)` for every object `i` whose box the ray `origin + t·dir` enters with
    /// `t` in `[t_min, t_max]`: the unbounded ones first, then the tree's, nearest box first.
    /// `visit` returns the ray's `t_max` after it (the nearest hit so far, or the old `t_max`);
    /// a box entered beyond it is skipped. Every object whose box the ray enters before the
    /// nearest hit is visited; the others may be too (which never changes the nearest hit).
    pub fn visit(
        &self,
        origin: DVec3,
        dir: DVec3,
        t_min: f64,
        mut t_max: f64,
        mut visit: impl FnMut(usize) -> f64,
    ) {
        for &i in &self.unbounded {
            t_max = visit(i as usize);
        }
        if self.nodes.is_empty() {
            return;
        }
        let ray = Ray {
            origin,
            dir,
            inv_dir: DVec3::ONE / dir,
        };
        let Some(root_entry) = entry(&self.nodes[0], &ray, t_min, t_max) else {
            return;
        };
        let mut stack = [(0u32, 0.0f64); STACK_SIZE];
        stack[0] = (0, root_entry);
        let mut top = 1usize;
        while top > 0 {
            top -= 1;
            let (current, enter) = stack[top];
            if enter > t_max {
                continue; // found nearer since it was pushed
            }
            let node = &self.nodes[current as usize];
            if node.count > 0 {
                let first = node.first as usize;
                for k in first..first + node.count as usize {
                    let (min, max) = self.boxes[k];
                    if slab(min, max, &ray, t_min, t_max).is_some() {
                        t_max = visit(self.order[k] as usize);
                    }
                }
                continue;
            }
            let left = node.first as usize;
            let right = left + 1;
            let hit_left = entry(&self.nodes[left], &ray, t_min, t_max);
            let hit_right = entry(&self.nodes[right], &ray, t_min, t_max);
            // Nearest on top, so that it is taken first.
            let mut push = |node: usize, enter: f64| {
                if top < STACK_SIZE {
                    stack[top] = (node as u32, enter);
                    top += 1;
                    true
                } else {
                    false
                }
            };
            let pushed = match (hit_left, hit_right) {
                (Some(a), Some(b)) if a <= b => push(right, b) && push(left, a),
                (Some(a), Some(b)) => push(left, a) && push(right, b),
                (Some(a), None) => push(left, a),
                (None, Some(b)) => push(right, b),
                (None, None) => true,
            };
            if !pushed {
                // Deeper than the builder ever goes: visit everything (still exact).
                for &i in &self.order {
                    visit(i as usize);
                }
                return;
            }
        }
    }
}

fn entry(node: &Node, ray: &Ray, t_min: f64, t_max: f64) -> Option<f64> {
    slab(node.min, node.max, ray, t_min, t_max)
}

/// Where the ray enters the box `[min, max]`, if it overlaps `[t_min, t_max]` there. Conservative:
/// an axis it cannot decide (a direction so small that its inverse overflows) does not cut.
fn slab(min: DVec3, max: DVec3, ray: &Ray, t_min: f64, t_max: f64) -> Option<f64> {
    let mut enter = t_min;
    let mut exit = t_max;
    for axis in 0..3 {
        let (o, d, inv) = (ray.origin[axis], ray.dir[axis], ray.inv_dir[axis]);
        let (lo, hi) = (min[axis], max[axis]);
        if d == 0.0 {
            // Parallel to this slab: inside it for every t, or never.
            if !(lo <= o && o <= hi) {
                return None;
            }
            continue;
        }
        if !inv.is_finite() {
            continue;
        }
        let (a, b) = ((lo - o) * inv, (hi - o) * inv);
        let (near, far) = if inv > 0.0 { (a, b) } else { (b, a) };
        // f64::max/min drop a NaN operand, which keeps the test conservative.
        enter = enter.max(near);
        exit = exit.min(far);
    }
    (enter <= exit).then_some(enter)
}

/// The world-space box of an object whose object-space box is `[min, max]`, padded (see
/// [`PAD`]) for a camera at `eye`; `None` if it is not finite (the object is then tested for
/// every ray).
pub fn world_box(
    (min, max): (DVec3, DVec3),
    object_to_world: &DMat4,
    world_to_object: &DMat4,
    eye: DVec3,
) -> Option<(DVec3, DVec3)> {
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for corner in 0..8 {
        let pick = |bit: usize, axis: usize| {
            if corner & bit == 0 {
                min[axis]
            } else {
                max[axis]
            }
        };
        let p = DVec3::new(pick(1, 0), pick(2, 1), pick(4, 2));
        let w = object_to_world.transform_point3(p);
        lo = lo.min(w);
        hi = hi.max(w);
    }
    let frobenius = |m: DMat3| {
        (m.x_axis.length_squared() + m.y_axis.length_squared() + m.z_axis.length_squared()).sqrt()
    };
    let condition = frobenius(DMat3::from_mat4(*object_to_world))
        * frobenius(DMat3::from_mat4(*world_to_object));
    let centre = 0.5 * (lo + hi);
    let scale = (hi - lo).max_element() + (centre - eye).length() + centre.length() + eye.length();
    let pad = PAD * condition * scale;
    let (lo, hi) = (lo - DVec3::splat(pad), hi + DVec3::splat(pad));
    (lo.is_finite() && hi.is_finite() && pad.is_finite()).then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(origin: DVec3, dir: DVec3) -> Ray {
        Ray {
            origin,
            dir,
            inv_dir: DVec3::ONE / dir,
        }
    }

    #[test]
    fn slab_handles_parallel_and_behind() {
        let (lo, hi) = (DVec3::splat(-1.0), DVec3::splat(1.0));
        let r = ray(DVec3::new(0.0, 0.0, 5.0), -DVec3::Z);
        assert_eq!(slab(lo, hi, &r, 0.0, 100.0), Some(4.0));
        assert_eq!(slab(lo, hi, &r, 0.0, 3.9), None);
        // On a face, parallel to it: inside.
        let r = ray(DVec3::new(1.0, 0.0, 5.0), -DVec3::Z);
        assert_eq!(slab(lo, hi, &r, 0.0, 100.0), Some(4.0));
        let r = ray(DVec3::new(1.5, 0.0, 5.0), -DVec3::Z);
        assert_eq!(slab(lo, hi, &r, 0.0, 100.0), None);
        // Behind the origin.
        let r = ray(DVec3::new(0.0, 0.0, 5.0), DVec3::Z);
        assert_eq!(slab(lo, hi, &r, 0.0, 100.0), None);
    }

    #[test]
    fn visits_nearest_first_and_skips_what_is_behind_the_hit() {
        // A row of unit boxes along −Z in front of the eye, and one off to the side.
        let mut boxes: Vec<Option<(DVec3, DVec3)>> = (0..10)
            .map(|k| {
                let z = -3.0 * k as f64;
                Some((
                    DVec3::new(-0.5, -0.5, z - 0.5),
                    DVec3::new(0.5, 0.5, z + 0.5),
                ))
            })
            .collect();
        boxes.push(Some((DVec3::splat(5.0), DVec3::splat(6.0))));
        boxes.push(None);
        let bvh = ObjectBvh::build(&boxes);
        let mut seen = vec![];
        bvh.visit(DVec3::new(0.0, 0.0, 5.0), -DVec3::Z, 0.0, 1e9, |i| {
            seen.push(i);
            1e9
        });
        assert_eq!(seen, [11, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9]);
        // A hit in object 2 (at t = 11): nothing beyond it is visited.
        let mut seen = vec![];
        bvh.visit(DVec3::new(0.0, 0.0, 5.0), -DVec3::Z, 0.0, 1e9, |i| {
            seen.push(i);
            if seen.contains(&2) {
                11.0
            } else {
                1e9
            }
        });
        assert_eq!(seen, [11, 0, 1, 2]);
    }

    #[test]
    fn world_box_contains_the_rotated_box_and_rejects_overflow() {
        let m = DMat4::from_rotation_y(0.7) * DMat4::from_scale(DVec3::new(2.0, 0.1, 1.0));
        let (lo, hi) = world_box(
            (DVec3::splat(-1.0), DVec3::splat(1.0)),
            &m,
            &m.inverse(),
            DVec3::new(0.0, 0.0, 5.0),
        )
        .unwrap();
        for p in [DVec3::new(1.0, 1.0, 1.0), DVec3::new(-1.0, 1.0, 1.0)] {
            let w = m.transform_point3(p);
            assert!(w.cmpge(lo).all() && w.cmple(hi).all());
        }
        let huge = DMat4::from_scale(DVec3::splat(1e300));
        let b = world_box(
            (DVec3::splat(-1e10), DVec3::splat(1e10)),
            &huge,
            &huge.inverse(),
            DVec3::ZERO,
        );
        assert!(b.is_none());
    }
}
