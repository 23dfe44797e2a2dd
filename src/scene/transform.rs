//! Object transforms: scale, then rotate about x, then y, then z (degrees), then translate.

use crate::scene_desc::ObjectDesc;
use glam::{Mat3, Mat4, Vec3};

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

    /// The transform an object description asks for (identity where fields are absent).
    pub fn from_object(o: &ObjectDesc) -> Self {
        Self::from_parts(
            Vec3::from(o.scale.map_or([1.0; 3], |s| s.as_vec())),
            Vec3::from(o.rotate_deg.unwrap_or([0.0; 3])),
            Vec3::from(o.translate.unwrap_or([0.0; 3])),
        )
    }

    pub fn point(&self, p: Vec3) -> Vec3 {
        self.world_from_object.transform_point3(p)
    }

    /// A normal transformed by the inverse transpose; zero stays zero (marks "no normal").
    pub fn normal(&self, n: Vec3) -> Vec3 {
        (self.normal_matrix * n).normalize_or_zero()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
