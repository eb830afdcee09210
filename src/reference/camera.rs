//! The reference's pinhole camera: a ray per image point, with the view depth as its
//! parameter, and the world-to-view rotation sphere maps are looked up in.

use super::lighting::normalize_or;
use glam::{DMat3, DVec3};

/// The camera as rays: `look_at(eye, target, up)`, vertical field of view, aspect width/height.
/// A ray's direction has a forward component of exactly 1, so its parameter `t` *is* the
/// view-space depth that the near and far planes clip.
#[derive(Clone, Copy, Debug)]
pub struct PinholeCamera {
    pub eye: DVec3,
    pub forward: DVec3,
    /// Right and up, scaled to the image plane at depth 1: half the view's width and height.
    pub right: DVec3,
    pub up: DVec3,
    pub width: f64,
    pub height: f64,
}

impl PinholeCamera {
    /// A degenerate camera does not fail: `target == eye` looks down −Z, and an `up` parallel to
    /// the view direction is replaced by the world axis least parallel to it.
    pub fn new(camera: &crate::scene::Camera, width: u32, height: u32) -> Self {
        let eye = DVec3::from(camera.eye);
        let forward = normalize_or(DVec3::from(camera.target) - eye, -DVec3::Z);
        let up_hint = DVec3::from(camera.up);
        let fallback_up = if forward.x.abs() < 0.9 {
            DVec3::X
        } else {
            DVec3::Y
        };
        let right = normalize_or(
            forward.cross(up_hint),
            forward.cross(fallback_up).normalize(),
        );
        let up = right.cross(forward);
        let tan_half = (0.5 * camera.fov_y_deg.to_radians()).tan();
        let (w, h) = (f64::from(width.max(1)), f64::from(height.max(1)));
        Self {
            eye,
            forward,
            right: right * tan_half * (w / h),
            up: up * tan_half,
            width: w,
            height: h,
        }
    }

    /// The direction through image point (px, py) in pixels from the top-left corner (a pixel's
    /// centre is (x + 0.5, y + 0.5)).
    pub fn ray_through(&self, px: f64, py: f64) -> DVec3 {
        let ndc_x = 2.0 * px / self.width - 1.0;
        let ndc_y = 1.0 - 2.0 * py / self.height;
        self.forward + ndc_x * self.right + ndc_y * self.up
    }

    /// World to view space (x right, y up, z toward the viewer, who looks down −Z): the rotation
    /// whose rows are right, up and −forward. Sphere maps are looked up in this space.
    pub fn world_to_view(&self) -> DMat3 {
        let right = normalize_or(self.right, DVec3::X);
        let up = normalize_or(self.up, DVec3::Y);
        DMat3::from_cols(right, up, -self.forward).transpose()
    }
}
