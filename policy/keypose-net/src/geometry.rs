//! Rotations as the network reads and writes them: quaternions x, y, z, w (the contract's), rotation
//! matrices, and the 6-D representation (the matrix's first two columns; Zhou et al. 2019) the network
//! regresses, made a rotation again by Gram–Schmidt.

/// A rotation matrix, rows.
pub type Mat3 = [[f64; 3]; 3];

/// The rotation of a quaternion (normalised first).
pub fn quat_to_mat(q: [f64; 4]) -> Mat3 {
    let n = (q.iter().map(|v| v * v).sum::<f64>()).sqrt().max(1e-12);
    let [x, y, z, w] = q.map(|v| v / n);
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// The unit quaternion of a rotation matrix (Shepperd's method; w ≥ 0).
pub fn mat_to_quat(m: &Mat3) -> [f64; 4] {
    let tr = m[0][0] + m[1][1] + m[2][2];
    let q = if tr > 0.0 {
        let s = 2.0 * (tr + 1.0).sqrt();
        [
            (m[2][1] - m[1][2]) / s,
            (m[0][2] - m[2][0]) / s,
            (m[1][0] - m[0][1]) / s,
            0.25 * s,
        ]
    } else if m[0][0] > m[1][1] && m[0][0] > m[2][2] {
        let s = 2.0 * (1.0 + m[0][0] - m[1][1] - m[2][2]).sqrt();
        [
            0.25 * s,
            (m[0][1] + m[1][0]) / s,
            (m[0][2] + m[2][0]) / s,
            (m[2][1] - m[1][2]) / s,
        ]
    } else if m[1][1] > m[2][2] {
        let s = 2.0 * (1.0 + m[1][1] - m[0][0] - m[2][2]).sqrt();
        [
            (m[0][1] + m[1][0]) / s,
            0.25 * s,
            (m[1][2] + m[2][1]) / s,
            (m[0][2] - m[2][0]) / s,
        ]
    } else {
        let s = 2.0 * (1.0 + m[2][2] - m[0][0] - m[1][1]).sqrt();
        [
            (m[0][2] + m[2][0]) / s,
            (m[1][2] + m[2][1]) / s,
            0.25 * s,
            (m[1][0] - m[0][1]) / s,
        ]
    };
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    let sign = if q[3] < 0.0 { -1.0 } else { 1.0 };
    q.map(|v| sign * v / n)
}

/// The 6-D representation: the first column, then the second.
pub fn quat_to_6d(q: [f64; 4]) -> [f64; 6] {
    let m = quat_to_mat(q);
    [m[0][0], m[1][0], m[2][0], m[0][1], m[1][1], m[2][1]]
}

fn normalise(v: [f64; 3]) -> [f64; 3] {
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-12);
    v.map(|x| x / n)
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The rotation nearest a 6-D vector's two columns by Gram–Schmidt, as a quaternion.
pub fn quat_from_6d(v: [f64; 6]) -> [f64; 4] {
    let a = normalise([v[0], v[1], v[2]]);
    let b = [v[3], v[4], v[5]];
    let d: f64 = (0..3).map(|i| a[i] * b[i]).sum();
    let b = normalise([b[0] - d * a[0], b[1] - d * a[1], b[2] - d * a[2]]);
    let c = cross(a, b);
    mat_to_quat(&[[a[0], b[0], c[0]], [a[1], b[1], c[1]], [a[2], b[2], c[2]]])
}

/// The Hamilton product a ⊗ b of quaternions x, y, z, w.
pub fn quat_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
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
        let (s, c) = (0.5 * self.yaw).sin_cos();
        quat_mul([0.0, 0.0, s, c], q)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
