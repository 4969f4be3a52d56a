//! Grasp frames on a pole: eq. (2)–(3) of the paper.

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, Unit, Vector3};

/// Eq. (3): R = Rz(α) Ry(β) Rx(γ) with α = atan2(n_y, n_x), β = −atan2(n_z, √(1 − n_z²)).
///
/// The x-axis of R is `n`. A vertical `n` (n_x² + n_y² ≤ 1e-18) gets the exact vertical frame,
/// α = 0 and β = ∓π/2, whatever the signs of the zeros, so that a vertical pole has one frame,
/// not two (x then differs from `n` by at most 1e-9). √(1 − n_z²) is evaluated as
/// √(n_x² + n_y²), equal for a unit `n` but never negative under the root and exact near the
/// vertical, where 1 − n_z² rounds to 0 while n_x, n_y do not.
pub fn grasp_rotation(n: &Unit<Vector3<f64>>, gamma: f64) -> Rotation3<f64> {
    let (alpha, beta) = if n.x * n.x + n.y * n.y <= 1e-18 {
        (0.0, -n.z.atan2(0.0))
    } else {
        (n.y.atan2(n.x), -n.z.atan2(n.x.hypot(n.y)))
    };
    Rotation3::from_axis_angle(&Vector3::z_axis(), alpha)
        * Rotation3::from_axis_angle(&Vector3::y_axis(), beta)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), gamma)
}

/// The grasp frame at point `p` of a pole with axis `n` and grasp direction `gamma`
/// (eq. 1 with the rotation of eq. 3).
pub fn grasp_frame(p: &Point3<f64>, n: &Unit<Vector3<f64>>, gamma: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(p.coords),
        grasp_rotation(n, gamma).into(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_1_SQRT_2, FRAC_PI_2, FRAC_PI_3};

    /// Asserts the columns (x, y, z axes) of `r` equal the hand-computed ones.
    fn assert_axes(r: &Rotation3<f64>, x: [f64; 3], y: [f64; 3], z: [f64; 3]) {
        let m = r.matrix();
        for (c, want) in [x, y, z].iter().enumerate() {
            for (row, w) in want.iter().enumerate() {
                assert!(
                    (m[(row, c)] - w).abs() < 1e-12,
                    "column {c} row {row}: {} != {w}\n{m}",
                    m[(row, c)]
                );
            }
        }
    }

    fn unit(x: f64, y: f64, z: f64) -> Unit<Vector3<f64>> {
        Unit::new_normalize(Vector3::new(x, y, z))
    }

    #[test]
    fn vertical_pole_frame_is_ry_minus_half_pi_by_hand() {
        // α = 0, β = −π/2: x = up, y = y_w, z = −x_w.
        let r = grasp_rotation(&unit(0.0, 0.0, 1.0), 0.0);
        assert_axes(&r, [0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]);
    }

    #[test]
    fn vertical_pole_frame_ignores_signs_of_zero_components() {
        // atan2(−0, −0) = −π would turn the frame half a turn; eq. 3 must give α = 0.
        let n = Unit::new_unchecked(Vector3::new(-0.0, -0.0, 1.0));
        let r = grasp_rotation(&n, 0.0);
        assert_axes(&r, [0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]);
        let tiny = Unit::new_normalize(Vector3::new(-1e-10, -1e-10, 1.0));
        assert_axes(
            &grasp_rotation(&tiny, 0.0),
            [0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0],
            [-1.0, 0.0, 0.0],
        );
    }

    #[test]
    fn downward_pole_frame_is_ry_half_pi_by_hand() {
        // β = +π/2: x = down, y = y_w, z = +x_w.
        let r = grasp_rotation(&unit(0.0, 0.0, -1.0), 0.0);
        assert_axes(&r, [0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]);
    }

    #[test]
    fn horizontal_pole_frame_with_gamma_by_hand() {
        // n = y_w: α = π/2, β = 0; Rz(π/2) Rx(π/2) maps y → z_w and z → x_w.
        let r = grasp_rotation(&unit(0.0, 1.0, 0.0), FRAC_PI_2);
        assert_axes(&r, [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]);
    }

    #[test]
    fn oblique_pole_frame_with_and_without_gamma_by_hand() {
        // n = (1, 1, √2)/2: α = π/4, β = −π/4.
        let h = FRAC_1_SQRT_2;
        let n = unit(0.5, 0.5, h);
        let (x, y, z) = ([0.5, 0.5, h], [-h, h, 0.0], [-0.5, -0.5, h]);
        assert_axes(&grasp_rotation(&n, 0.0), x, y, z);
        // Rx(γ) turns y and z about x: y' = c·y + s·z, z' = −s·y + c·z.
        let (s, c) = FRAC_PI_3.sin_cos();
        let y2 = [0, 1, 2].map(|i| c * y[i] + s * z[i]);
        let z2 = [0, 1, 2].map(|i| -s * y[i] + c * z[i]);
        assert_axes(&grasp_rotation(&n, FRAC_PI_3), x, y2, z2);
    }

    #[test]
    fn flipped_oblique_frame_by_hand() {
        // n = −(1, 1, √2)/2: α = −3π/4, β = π/4; x flips, y flips, z stays.
        let h = FRAC_1_SQRT_2;
        let r = grasp_rotation(&unit(-0.5, -0.5, -h), 0.0);
        assert_axes(&r, [-0.5, -0.5, -h], [h, -h, 0.0], [-0.5, -0.5, h]);
    }

    #[test]
    fn nearly_vertical_frames_keep_x_on_n() {
        // Just above the vertical threshold, √(1 − n_z²) rounds to 0 while n_x ≠ 0.
        for e in [1e-8, 3e-9, 1e-7, -2e-8] {
            let n = unit(e, -e / 3.0, 1.0);
            let x = grasp_rotation(&n, 0.4) * Vector3::x();
            assert!((x - n.into_inner()).norm() < 1e-15, "{e}: {x} vs {n:?}");
        }
    }

    #[test]
    fn grasp_frame_x_axis_is_n_for_10k_random_directions() {
        // A cheap deterministic generator (no RNG needed): a Weyl sequence on the sphere.
        for k in 0..10_000 {
            let u = (k as f64 * 0.618_033_988_749_894_9).fract();
            let v = (k as f64 * 0.414_213_562_373_095_1).fract();
            let z = 2.0 * u - 1.0;
            let phi = std::f64::consts::TAU * v;
            let r_xy = (1.0 - z * z).sqrt();
            let n = unit(r_xy * phi.cos(), r_xy * phi.sin(), z);
            let gamma = 7.0 * v - 3.5;
            let p = Point3::new(u, v, -u);
            let f = grasp_frame(&p, &n, gamma);
            let x = f.rotation * Vector3::x();
            assert!((x - n.into_inner()).norm() < 1e-12, "k = {k}: {x} vs {n:?}");
            assert!((f.translation.vector - p.coords).norm() == 0.0);
            let m = f.rotation.to_rotation_matrix().into_inner();
            assert!((m.transpose() * m - nalgebra::Matrix3::identity()).norm() < 1e-12);
            assert!((m.determinant() - 1.0).abs() < 1e-12);
        }
    }
}
