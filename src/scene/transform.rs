//! Object transforms: scale, then rotate about x, then y, then z (degrees), then translate;
//! and the scene's local origin, which keeps scenes far from the origin precise.
//!
//! Positions in a scene file are f64 (`scene_desc::Point`), the tracer's are f32. A scene at
//! survey coordinates (1e5 to 1e7 from the origin) converted directly would be quantised to
//! centimetres or worse, so the builder takes out a local origin near the camera first, in
//! f64: the tracer sees the scene relative to it ([`local_origin`], [`Transform::placed`]).

use glam::{DMat4, DVec3, Mat3, Mat4, Vec3};

/// The view's own scale times this is the grid the local origin snaps to: positions within
/// half of it of the origin keep the origin at zero (every scene near the origin renders
/// exactly as if there were no local origin), and an orbiting camera moves the origin (which
/// changes every instance's transform) only when it crosses a grid line.
const ORIGIN_GRID_VIEWS: f64 = 64.0;

/// The scene's local origin for a camera at `position` looking at `look_at` (both finite):
/// the eye snapped to a power-of-two grid of at least [`ORIGIN_GRID_VIEWS`] view distances.
/// Relative to it, what the camera sees lies within a few dozen view distances, where f32
/// keeps about as many bits of detail as it does for a scene at the origin.
pub fn local_origin(position: DVec3, look_at: DVec3) -> DVec3 {
    let view = (look_at - position).length();
    if !(view.is_finite() && view > 0.0 && position.is_finite()) {
        return DVec3::ZERO;
    }
    let grid = (ORIGIN_GRID_VIEWS * view).log2().ceil().exp2();
    let snapped = (position / grid).round() * grid;
    // `round` keeps the sign of a zero: make "no offset" a plain +0 everywhere.
    snapped + DVec3::ZERO
}

/// `world_from_object` and its normal matrix (inverse transpose of the linear part).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    pub world_from_object: Mat4,
    pub normal_matrix: Mat3,
    /// Whether the transform mirrors (negative determinant), which flips triangle winding.
    pub flips_winding: bool,
}

impl Transform {
    pub fn from_parts(scale: Vec3, rotate_deg: Vec3, translate: Vec3) -> Self {
        let r = Mat4::from_rotation_z(rotate_deg.z.to_radians())
            * Mat4::from_rotation_y(rotate_deg.y.to_radians())
            * Mat4::from_rotation_x(rotate_deg.x.to_radians());
        Self::from_matrix(Mat4::from_translation(translate) * r * Mat4::from_scale(scale))
    }

    /// The transform of an object (`scale`, `rotate_deg`, then `translate`) relative to the
    /// scene's local `origin`, for a mesh whose vertices are stored relative to its own
    /// `anchor` (`ObjMesh::origin`): the translation is composed in f64, so a translation at
    /// survey coordinates keeps its precision once the origin is taken out. With both at zero
    /// it is [`Transform::from_parts`] bit for bit.
    pub fn placed(scale: Vec3, rotate_deg: Vec3, translate: DVec3, origin: DVec3, anchor: DVec3) -> Self {
        if origin == DVec3::ZERO && anchor == DVec3::ZERO {
            return Self::from_parts(scale, rotate_deg, translate.as_vec3());
        }
        let m =
            DMat4::from_translation(-origin) * matrix64(scale, rotate_deg, translate) * DMat4::from_translation(anchor);
        Self::from_matrix(m.as_mat4())
    }

    /// [`Transform::placed`] for a mesh inside a file that places it with its own matrix
    /// (`inner`: a glTF node's, composed in f64): the whole product is formed in f64 and the
    /// origin taken out before it is rounded to f32.
    pub fn placed_within(scale: Vec3, rotate_deg: Vec3, translate: DVec3, origin: DVec3, inner: DMat4) -> Self {
        let m = DMat4::from_translation(-origin) * matrix64(scale, rotate_deg, translate) * inner;
        Self::from_matrix(m.as_mat4())
    }

    /// Object-space point `p` (a sphere's centre, f64) placed as [`Transform::placed`]
    /// places a mesh: near the origin exactly as the f32 transform does, far from it in f64.
    pub fn placed_point(scale: Vec3, rotate_deg: Vec3, translate: DVec3, origin: DVec3, p: DVec3) -> Vec3 {
        if origin == DVec3::ZERO {
            return Self::from_parts(scale, rotate_deg, translate.as_vec3()).point(p.as_vec3());
        }
        (matrix64(scale, rotate_deg, translate).transform_point3(p) - origin).as_vec3()
    }

    /// The transform of an affine matrix (a glTF node's, composed parent times child); the
    /// caller checks that it is finite and invertible.
    pub fn from_matrix(m: Mat4) -> Self {
        let linear = Mat3::from_mat4(m);
        Self {
            world_from_object: m,
            normal_matrix: linear.inverse().transpose(),
            flips_winding: linear.determinant() < 0.0,
        }
    }

    pub fn point(&self, p: Vec3) -> Vec3 {
        self.world_from_object.transform_point3(p)
    }

    /// A normal transformed by the inverse transpose; zero stays zero (marks "no normal").
    pub fn normal(&self, n: Vec3) -> Vec3 {
        (self.normal_matrix * n).normalize_or_zero()
    }
}

/// `world_from_object` in f64 (scale, rotate, translate as [`Transform::from_parts`]).
fn matrix64(scale: Vec3, rotate_deg: Vec3, translate: DVec3) -> DMat4 {
    let r = rotate_deg.as_dvec3();
    DMat4::from_translation(translate)
        * DMat4::from_rotation_z(r.z.to_radians())
        * DMat4::from_rotation_y(r.y.to_radians())
        * DMat4::from_rotation_x(r.x.to_radians())
        * DMat4::from_scale(scale.as_dvec3())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_origin_is_zero_near_the_origin_and_snaps_far_from_it() {
        let o = |p: [f64; 3], l: [f64; 3]| local_origin(DVec3::from(p), DVec3::from(l));
        assert_eq!(o([0.0, 2.4, 7.0], [0.0, 0.8, 0.0]), DVec3::ZERO);
        // A view distance of 7: the grid is 512 (64 x 7 = 448, rounded up to a power of two).
        let far = o([148376.0, 1234.0, -223423.0], [148376.0, 1234.0, -223430.0]);
        assert_eq!(far, DVec3::new(148480.0, 1024.0, -223232.0));
        assert!((far - DVec3::new(148376.0, 1234.0, -223423.0)).abs().max_element() <= 256.0);
        // Moving the eye a little does not move the origin.
        assert_eq!(o([148377.0, 1234.5, -223424.0], [148376.0, 1234.0, -223430.0]), far);
        assert_eq!(o([f64::NAN, 0.0, 0.0], [0.0; 3]), DVec3::ZERO);
        assert_eq!(o([-0.0, 0.0, 0.0], [0.0, 0.0, -1.0]).x.to_bits(), 0.0f64.to_bits());
    }

    #[test]
    fn placed_is_from_parts_at_the_origin_and_exact_far_from_it() {
        let (s, r) = (Vec3::new(0.45, 0.45, 0.45), Vec3::new(0.0, -30.0, 0.0));
        let near = Transform::placed(s, r, DVec3::new(0.0, 0.0, -0.6), DVec3::ZERO, DVec3::ZERO);
        assert_eq!(near, Transform::from_parts(s, r, Vec3::new(0.0, 0.0, -0.6)));
        // Far away, the point keeps its sub-millimetre offset from the origin.
        let origin = DVec3::new(5e6, 5e6, 5e6);
        let far = Transform::placed(s, r, DVec3::new(5e6 + 0.001, 5e6, 5e6 - 0.6), origin, DVec3::ZERO);
        let p = far.point(Vec3::ZERO);
        assert!((p - Vec3::new(0.001, 0.0, -0.6)).length() < 1e-6, "{p}");
        // A mesh anchored at its own centre lands where its absolute vertices would.
        let anchor = DVec3::new(5e6 + 2.0, 5e6, 5e6);
        let t = Transform::placed(Vec3::ONE, Vec3::ZERO, DVec3::ZERO, origin, anchor);
        assert!((t.point(Vec3::new(0.25, 0.0, 0.0)) - Vec3::new(2.25, 0.0, 0.0)).length() < 1e-6);
    }

    #[test]
    fn order_is_scale_rotate_translate() {
        let t = Transform::from_parts(
            Vec3::new(2.0, 1.0, 1.0),
            Vec3::new(0.0, 90.0, 0.0),
            Vec3::new(0.0, 0.0, 5.0),
        );
        // x scaled to 2, rotated 90 deg about y (x -> -z), then moved +5 in z.
        let p = t.point(Vec3::X);
        assert!((p - Vec3::new(0.0, 0.0, 3.0)).length() < 1e-5, "{p}");
    }

    #[test]
    fn normals_stay_perpendicular_under_non_uniform_scale() {
        let t = Transform::from_parts(Vec3::new(3.0, 1.0, 1.0), Vec3::ZERO, Vec3::ZERO);
        // The plane x + y = 0 has normal (1,1,0); its tangent (1,-1,0) maps to (3,-1,0).
        let n = t.normal(Vec3::new(1.0, 1.0, 0.0));
        assert!(n.dot(Vec3::new(3.0, -1.0, 0.0)).abs() < 1e-6);
        assert!(Transform::from_parts(Vec3::new(-1.0, 1.0, 1.0), Vec3::ZERO, Vec3::ZERO).flips_winding);
    }
}
