//! Rotations as the network reads and writes them: quaternions x, y, z, w (the contract's) and the 6-D
//! representation (the rotation matrix's first two columns; Zhou et al. 2019) the network regresses, made a
//! rotation again by Gram–Schmidt; on nalgebra's rotations, as the rest of the project.

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

fn unit(q: [f64; 4]) -> UnitQuaternion<f64> {
    let [x, y, z, w] = q;
    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
}

/// x, y, z, w with w ≥ 0.
fn xyzw(q: &UnitQuaternion<f64>) -> [f64; 4] {
    let c = q.coords; // x, y, z, w
    let sign = if c[3] < 0.0 { -1.0 } else { 1.0 };
    [c[0], c[1], c[2], c[3]].map(|v| sign * v)
}

/// The 6-D representation: the first column, then the second.
pub fn quat_to_6d(q: [f64; 4]) -> [f64; 6] {
    let m = unit(q).to_rotation_matrix();
    [m[(0, 0)], m[(1, 0)], m[(2, 0)], m[(0, 1)], m[(1, 1)], m[(2, 1)]]
}

/// The rotation nearest a 6-D vector's two columns by Gram–Schmidt, as a quaternion (w ≥ 0).
pub fn quat_from_6d(v: [f64; 6]) -> [f64; 4] {
    let a = Vector3::new(v[0], v[1], v[2]).normalize();
    let b = Vector3::new(v[3], v[4], v[5]);
    let b = (b - a * a.dot(&b)).normalize();
    let m = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[a, b, a.cross(&b)]));
    xyzw(&UnitQuaternion::from_rotation_matrix(&m))
}

/// A rotation by `yaw` (rad) about the vertical line through `centre` (its x, y), then a shift: applied to
/// points, positions and orientations alike.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct YawShift {
    pub yaw: f64,
    pub centre: [f64; 2],
    pub shift: [f64; 3],
}

impl YawShift {
    pub fn point(&self, p: [f64; 3]) -> [f64; 3] {
        let (s, c) = self.yaw.sin_cos();
        let (x, y) = (p[0] - self.centre[0], p[1] - self.centre[1]);
        [
            c * x - s * y + self.centre[0] + self.shift[0],
            s * x + c * y + self.centre[1] + self.shift[1],
            p[2] + self.shift[2],
        ]
    }
    pub fn quat(&self, q: [f64; 4]) -> [f64; 4] {
        let turned = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.yaw) * unit(q);
        let c = turned.coords;
        [c[0], c[1], c[2], c[3]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rotation of a quaternion, rows.
    fn quat_to_mat(q: [f64; 4]) -> [[f64; 3]; 3] {
        let m = unit(q).to_rotation_matrix();
        std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
    }

    fn close(a: &[f64], b: &[f64]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9)
    }

    #[test]
    fn rotations_round_trip_through_matrices_and_6d() {
        for q in [
            [0.0, 0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.3, -0.5, 0.1, 0.8],
            [-0.7, 0.1, 0.7, 0.05],
        ] {
            let n = q.iter().map(|v: &f64| v * v).sum::<f64>().sqrt();
            let q: [f64; 4] = q.map(|v| v / n);
            let back = quat_from_6d(quat_to_6d(q));
            let same = close(&back, &q) || close(&back, &q.map(|v| -v));
            assert!(same, "{q:?} → {back:?}");
        }
    }

    #[test]
    fn a_yaw_turns_points_and_orientations_alike() {
        let t = YawShift {
            yaw: 0.3,
            centre: [0.25, 0.0],
            shift: [0.01, -0.02, 0.03],
        };
        // A tool pointing along world x at p: its tip 0.1 m further along the tool x stays 0.1 m along the
        // turned tool's x.
        let (p, q) = ([0.4, 0.1, 0.9], [0.2, 0.1, -0.3, 0.9]);
        let m = quat_to_mat(q);
        let tip = [p[0] + 0.1 * m[0][0], p[1] + 0.1 * m[1][0], p[2] + 0.1 * m[2][0]];
        let (p2, m2) = (t.point(p), quat_to_mat(t.quat(q)));
        let tip2 = [
            p2[0] + 0.1 * m2[0][0],
            p2[1] + 0.1 * m2[1][0],
            p2[2] + 0.1 * m2[2][0],
        ];
        assert!(close(&t.point(tip), &tip2));
    }
}
