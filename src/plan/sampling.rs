//! Random sampling of task-space states ("Random sampling" in the paper): positions in the
//! reachable shell (eq. 14–16), pole directions by HEALPix, and uniform rotations in SO(3).
//! Nothing here allocates; every function draws only from the caller's RNG.

use std::f64::consts::TAU;

use nalgebra::{Quaternion, Unit, UnitQuaternion, Vector3};
use rand::Rng;

/// Errors of the samplers' constructors.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SamplingError {
    #[error("HEALPix depth {0} is above the maximum {max}", max = cdshealpix::DEPTH_MAX)]
    DepthTooLarge(u8),
}

/// Eq. (14)–(16): `p = p_min + r (p_max − p_min)` uniform in the cube `[−r_max, r_max]³`,
/// rejected until `r_min < |p| < r_max` (eq. 15), then moved by `(0, 0, l1)` (eq. 16).
///
/// The result is uniform in volume over the shell. Returns `None` when the shell is empty
/// (`r_max` not finite or `r_max <= max(r_min, 0)`). Each try is accepted with probability
/// `(π/6)(1 − (r_min/r_max)³)`, about 0.5 for a thick shell.
pub fn sample_position<R: Rng + ?Sized>(
    rng: &mut R,
    r_min: f64,
    r_max: f64,
    l1: f64,
) -> Option<Vector3<f64>> {
    if !r_max.is_finite() || r_min.is_nan() || r_max <= r_min.max(0.0) {
        return None;
    }
    let (r_min2, r_max2) = (r_min * r_min.abs(), r_max * r_max);
    loop {
        let p = Vector3::from_fn(|_, _| -r_max + rng.r#gen::<f64>() * (2.0 * r_max));
        let n2 = p.norm_squared();
        if n2 > r_min2 && n2 < r_max2 {
            return Some(p + Vector3::new(0.0, 0.0, l1));
        }
    }
}

/// Converts cdshealpix's `(lon, lat)` to the paper's direction
/// `n = [cos θ, sin θ cos φ, sin θ sin φ]` (θ the colatitude from the x axis, φ the azimuth
/// about x from y towards z), with θ = π/2 − lat and φ = lon:
/// `n = [sin lat, cos lat cos lon, cos lat sin lon]`. This is cdshealpix's own Cartesian
/// frame (pole on z) cyclically relabelled (x, y, z) → (y, z, x), a proper rotation, so areas
/// (and uniformity) are preserved.
pub fn lonlat_to_direction(lon: f64, lat: f64) -> Unit<Vector3<f64>> {
    let (sin_lat, cos_lat) = lat.sin_cos();
    let (sin_lon, cos_lon) = lon.sin_cos();
    Unit::new_normalize(Vector3::new(sin_lat, cos_lat * cos_lon, cos_lat * sin_lon))
}

/// Inverse of [`lonlat_to_direction`]: `(lon ∈ [0, 2π), lat ∈ [−π/2, π/2])`.
pub fn direction_to_lonlat(n: &Unit<Vector3<f64>>) -> (f64, f64) {
    let lat = n.x.clamp(-1.0, 1.0).asin();
    let lon = n.z.atan2(n.y).rem_euclid(TAU);
    // rem_euclid may round a tiny negative angle up to exactly 2π.
    (if lon >= TAU { 0.0 } else { lon }, lat)
}

/// Uniform directions on the unit sphere by HEALPix ("Random sampling", ref. [15]): a
/// uniformly random pixel of the given depth (all HEALPix pixels have equal area), then a
/// point uniform in area inside it. The point is drawn as uniform offsets `(dx, dy) ∈ [0, 1)²`
/// in the pixel's square of the HEALPix projection plane and unprojected with
/// `cdshealpix::nested::sph_coo`; the projection is equal-area (cylindrical equal-area at the
/// equator, Collignon in the caps), so no rejection is needed. Directions follow the paper's
/// convention via [`lonlat_to_direction`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HealpixSampler {
    depth: u8,
    n_pixels: u64,
}

impl HealpixSampler {
    /// A sampler over the `12·4^depth` pixels of `depth` (at most `cdshealpix::DEPTH_MAX`).
    pub fn new(depth: u8) -> Result<Self, SamplingError> {
        if depth > cdshealpix::DEPTH_MAX {
            return Err(SamplingError::DepthTooLarge(depth));
        }
        Ok(Self {
            depth,
            n_pixels: cdshealpix::nested::n_hash(depth),
        })
    }

    /// The HEALPix depth.
    pub fn depth(&self) -> u8 {
        self.depth
    }

    /// One direction, uniform on the sphere.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Unit<Vector3<f64>> {
        let pixel = rng.gen_range(0..self.n_pixels);
        let (dx, dy) = (rng.r#gen::<f64>(), rng.r#gen::<f64>());
        let (lon, lat) = cdshealpix::nested::sph_coo(self.depth, pixel, dx, dy);
        lonlat_to_direction(lon, lat)
    }
}

/// A rotation uniform in SO(3) (Haar measure): Shoemake's method (Graphics Gems III, 1992),
/// the algorithm of the paper's ref. [14] (Kuffner 2004). With `u1, u2, u3 ~ U[0, 1)`:
/// `q = (√(1−u1) sin 2πu2, √(1−u1) cos 2πu2, √u1 sin 2πu3, √u1 cos 2πu3)` as (x, y, z, w).
pub fn sample_rotation<R: Rng + ?Sized>(rng: &mut R) -> UnitQuaternion<f64> {
    let (u1, u2, u3) = (rng.r#gen::<f64>(), rng.r#gen::<f64>(), rng.r#gen::<f64>());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let (s2, c2) = (TAU * u2).sin_cos();
    let (s3, c3) = (TAU * u3).sin_cos();
    UnitQuaternion::from_quaternion(Quaternion::new(b * c3, a * s2, a * c2, b * s3))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use std::f64::consts::PI;

    /// Pearson's statistic of `counts` against the cell probabilities `probs`.
    fn chi_square(counts: &[u64], probs: &[f64]) -> f64 {
        let n: u64 = counts.iter().sum();
        counts
            .iter()
            .zip(probs)
            .map(|(&c, &p)| {
                let e = p * n as f64;
                (c as f64 - e).powi(2) / e
            })
            .sum()
    }

    /// The 1 % critical value of χ² with `dof` degrees of freedom (Wilson–Hilferty; within
    /// 0.3 % of the exact quantile for dof ≥ 7).
    fn chi_square_critical_1pct(dof: usize) -> f64 {
        let k = dof as f64;
        let z = 2.326_347_874; // the 99 % normal quantile
        k * (1.0 - 2.0 / (9.0 * k) + z * (2.0 / (9.0 * k)).sqrt()).powi(3)
    }

    fn assert_uniform(counts: &[u64], probs: &[f64], what: &str) {
        let stat = chi_square(counts, probs);
        let critical = chi_square_critical_1pct(counts.len() - 1);
        assert!(stat < critical, "{what}: χ² = {stat} ≥ {critical}");
    }

    /// Equal-area cells independent of HEALPix: 10 bands of equal width in `n[axis]`
    /// (Archimedes: equal area) × 12 equal sectors of the azimuth about that axis.
    fn band_sector_cell(n: &Vector3<f64>, axis: usize) -> usize {
        let (u, v) = (n[(axis + 1) % 3], n[(axis + 2) % 3]);
        let band = (((n[axis] + 1.0) / 2.0 * 10.0) as usize).min(9);
        let sector = ((v.atan2(u).rem_euclid(TAU) / TAU * 12.0) as usize).min(11);
        band * 12 + sector
    }

    fn assert_uniform_on_sphere(directions: &[Vector3<f64>], what: &str) {
        for axis in 0..3 {
            let mut counts = vec![0u64; 120];
            for n in directions {
                counts[band_sector_cell(n, axis)] += 1;
            }
            assert_uniform(
                &counts,
                &[1.0 / 120.0; 120],
                &format!("{what}, axis {axis}"),
            );
        }
    }

    #[test]
    fn position_samples_are_uniform_in_the_offset_shell() {
        let (r_min, r_max, l1) = (0.1, 0.85, 0.25);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut radial, mut octants) = (vec![0u64; 20], vec![0u64; 8]);
        for _ in 0..200_000 {
            let p = sample_position(&mut rng, r_min, r_max, l1).unwrap() - Vector3::z() * l1;
            let r = p.norm();
            assert!(r_min < r && r < r_max);
            // Radial CDF of a uniform shell: (r³ − r_min³) / (r_max³ − r_min³).
            let cdf = (r.powi(3) - r_min.powi(3)) / (r_max.powi(3) - r_min.powi(3));
            radial[((cdf * 20.0) as usize).min(19)] += 1;
            octants[(p.x > 0.0) as usize + 2 * (p.y > 0.0) as usize + 4 * (p.z > 0.0) as usize] +=
                1;
        }
        assert_uniform(&radial, &[0.05; 20], "radial CDF");
        assert_uniform(&octants, &[0.125; 8], "octants");
    }

    #[test]
    fn sample_position_refuses_an_empty_shell() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        for (r_min, r_max) in [
            (0.5, 0.5),
            (0.6, 0.5),
            (0.0, 0.0),
            (0.1, f64::NAN),
            (f64::NAN, 1.0),
        ] {
            assert_eq!(sample_position(&mut rng, r_min, r_max, 0.0), None);
        }
        assert_eq!(sample_position(&mut rng, 0.1, f64::INFINITY, 0.0), None);
        assert!(sample_position(&mut rng, -1.0, 0.5, 0.0).is_some());
    }

    #[test]
    fn lonlat_mapping_is_the_papers_colatitude_from_x_convention() {
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        for _ in 0..10_000 {
            let (lon, lat) = (rng.gen_range(0.0..TAU), rng.gen_range(-PI / 2.0..PI / 2.0));
            let (theta, phi) = (PI / 2.0 - lat, lon);
            let paper = Vector3::new(
                theta.cos(),
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
            );
            let n = lonlat_to_direction(lon, lat);
            assert!((n.into_inner() - paper).norm() < 1e-15);
            let (lon2, lat2) = direction_to_lonlat(&n);
            assert!((lon2 - lon).abs() < 1e-12 && (lat2 - lat).abs() < 1e-7);
        }
        assert!((lonlat_to_direction(0.0, PI / 2.0).into_inner() - Vector3::x()).norm() < 1e-15);
    }

    /// Uniform over HEALPix cells of other depths (finer cells catch a non-uniform point
    /// inside the sampler's pixels, coarser ones a non-uniform choice of pixel).
    #[test]
    fn healpix_directions_are_uniform_over_cells_of_another_depth() {
        let mut rng = ChaCha8Rng::seed_from_u64(14);
        for (sampler_depth, cell_depth) in [(0u8, 3u8), (1, 3), (2, 4), (5, 2)] {
            let sampler = HealpixSampler::new(sampler_depth).unwrap();
            let n_cells = cdshealpix::nested::n_hash(cell_depth) as usize;
            let mut counts = vec![0u64; n_cells];
            for _ in 0..200 * n_cells {
                let (lon, lat) = direction_to_lonlat(&sampler.sample(&mut rng));
                counts[cdshealpix::nested::hash(cell_depth, lon, lat) as usize] += 1;
            }
            let probs = vec![1.0 / n_cells as f64; n_cells];
            assert_uniform(
                &counts,
                &probs,
                &format!("depth {sampler_depth} in {cell_depth}"),
            );
        }
    }

    #[test]
    fn healpix_directions_are_uniform_in_bands_and_sectors_about_every_axis() {
        let mut rng = ChaCha8Rng::seed_from_u64(15);
        for depth in [0u8, 3] {
            let sampler = HealpixSampler::new(depth).unwrap();
            let dirs: Vec<_> = (0..120_000)
                .map(|_| sampler.sample(&mut rng).into_inner())
                .collect();
            assert!(dirs.iter().all(|n| (n.norm() - 1.0).abs() < 1e-15));
            assert_uniform_on_sphere(&dirs, &format!("HEALPix depth {depth}"));
        }
        assert_eq!(
            HealpixSampler::new(30),
            Err(SamplingError::DepthTooLarge(30))
        );
    }

    /// Haar measure: the images of the x and z axes are uniform on the sphere, and the
    /// rotation angle from a fixed rotation (identity and another) has the density
    /// (1 − cos ψ)/π, i.e. the CDF (ψ − sin ψ)/π.
    #[test]
    fn rotations_are_uniform_in_so3() {
        let mut rng = ChaCha8Rng::seed_from_u64(16);
        let rotations: Vec<_> = (0..150_000).map(|_| sample_rotation(&mut rng)).collect();
        let x: Vec<_> = rotations.iter().map(|q| q * Vector3::x()).collect();
        let z: Vec<_> = rotations.iter().map(|q| q * Vector3::z()).collect();
        assert_uniform_on_sphere(&x, "rotated x axis");
        assert_uniform_on_sphere(&z, "rotated z axis");
        let fixed = UnitQuaternion::from_euler_angles(0.3, -1.2, 2.5);
        for reference in [UnitQuaternion::identity(), fixed] {
            let mut counts = vec![0u64; 30];
            for q in &rotations {
                let psi = 2.0 * (reference.inverse() * q).w.abs().min(1.0).acos();
                let cdf = (psi - psi.sin()) / PI;
                counts[((cdf * 30.0) as usize).min(29)] += 1;
            }
            assert_uniform(&counts, &[1.0 / 30.0; 30], "rotation angle");
        }
    }
}
