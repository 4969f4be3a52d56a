//! Path smoothing by a rational cubic B-spline ("Motion smoothing", Fig. 6 of the paper): the
//! vertices of the shortcut polyline are the control points, with "double coincidence points
//! at the two ends", and each vertex carries a weight — the larger, the closer the curve.
//!
//! Construction: control polygon `P0, P0, M0, P1, M1, …, M(m−1), Pm, Pm`, where `Mj` is the
//! midpoint of edge `j`. The midpoints lie on the polyline, so the control polygon *is* the
//! polyline; they carry the fixed weight 1 and make the two limits the planner relies on hold:
//! as the weight of vertex `Pk` → ∞ the curve passes through `Pk`, and as all vertex weights →
//! ∞ together the curve converges to the polyline (every span then mixes only two adjacent
//! heavy vertices, which lie on one edge). Without the midpoints, equal weights would cancel
//! in the rational form and the limit would be a smooth curve, not the polyline.
//! The knot vector is clamped (the curve starts and ends exactly at `P0` and `Pm`) and
//! non-uniform: de Boor's knot averaging (Piegl & Tiller, eq. 9.8) of the control points'
//! chord-length parameters.

use nalgebra::{Vector3, Vector4};

/// Errors of [`RationalCubicBSpline`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SplineError {
    #[error("a spline needs at least one vertex")]
    NoVertices,
    #[error("vertex {0} is not finite")]
    NonFiniteVertex(usize),
    #[error("{lengths} edge lengths for {edges} edges")]
    EdgeCount { lengths: usize, edges: usize },
    #[error("edge length {0} is negative or not finite")]
    BadEdgeLength(usize),
    #[error("vertex {index} out of range (the polyline has {count} vertices)")]
    NoSuchVertex { index: usize, count: usize },
    #[error("weight {0} is not positive and finite")]
    BadWeight(f64),
}

/// A clamped, non-uniform rational cubic B-spline smoothing a polyline (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct RationalCubicBSpline {
    /// `P0, P0, M0, P1, …, M(m−1), Pm, Pm` (for a single vertex: four copies of it).
    control: Vec<Vector3<f64>>,
    weights: Vec<f64>,
    /// Clamped: four 0s, the averaged interior knots, four 1s.
    knots: Vec<f64>,
    /// Where the curve is "at" each vertex: the middle knot of the vertex's basis function.
    vertex_params: Vec<f64>,
}

/// Zero-length edges get this fraction of the total length, so the knots stay distinct and a
/// pause of the position (e.g. a rotation in place) keeps its own parameter interval.
const MIN_EDGE_FRACTION: f64 = 1e-9;

impl RationalCubicBSpline {
    /// The spline of the polyline `vertices`, knots by the chord length of the positions.
    pub fn new(vertices: &[Vector3<f64>]) -> Result<Self, SplineError> {
        let lengths: Vec<f64> = vertices.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
        Self::with_edge_lengths(vertices, &lengths)
    }

    /// As [`new`](Self::new), with the length of each edge given in any metric (e.g. the
    /// configuration distance, so that a pure rotation gets parameter length): chord-length
    /// parameterisation with those chords, each edge's midpoint at half of it. All-zero
    /// lengths give the uniform parameterisation.
    pub fn with_edge_lengths(
        vertices: &[Vector3<f64>],
        edge_lengths: &[f64],
    ) -> Result<Self, SplineError> {
        if vertices.is_empty() {
            return Err(SplineError::NoVertices);
        }
        if let Some(i) = vertices
            .iter()
            .position(|v| !v.iter().all(|c| c.is_finite()))
        {
            return Err(SplineError::NonFiniteVertex(i));
        }
        let edges = vertices.len() - 1;
        if edge_lengths.len() != edges {
            return Err(SplineError::EdgeCount {
                lengths: edge_lengths.len(),
                edges,
            });
        }
        if let Some(i) = edge_lengths
            .iter()
            .position(|l| !(l.is_finite() && *l >= 0.0))
        {
            return Err(SplineError::BadEdgeLength(i));
        }
        if edges == 0 {
            return Ok(Self {
                control: vec![vertices[0]; 4],
                weights: vec![1.0; 4],
                knots: vec![0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0],
                vertex_params: vec![0.0],
            });
        }
        let total: f64 = edge_lengths.iter().sum();
        let lengths: Vec<f64> = if total > 0.0 {
            edge_lengths
                .iter()
                .map(|l| l.max(MIN_EDGE_FRACTION * total))
                .collect()
        } else {
            vec![1.0; edges]
        };
        let total: f64 = lengths.iter().sum();

        let mut control = Vec::with_capacity(2 * edges + 3);
        let mut params = Vec::with_capacity(2 * edges + 3);
        control.extend([vertices[0], vertices[0]]);
        params.extend([0.0, 0.0]);
        let mut along = 0.0;
        for (j, length) in lengths.iter().enumerate() {
            control.push((vertices[j] + vertices[j + 1]) * 0.5);
            params.push((along + 0.5 * length) / total);
            along += length;
            control.push(vertices[j + 1]);
            params.push(along / total);
        }
        control.push(vertices[edges]);
        params.push(1.0);
        let n = control.len() - 1;
        params[n - 1] = 1.0; // exact despite rounding in the running sum

        let mut knots = vec![0.0; 4];
        knots.extend((1..=n - 3).map(|j| (params[j] + params[j + 1] + params[j + 2]) / 3.0));
        knots.extend([1.0; 4]);
        let vertex_params = (0..=edges)
            .map(|k| match k {
                0 => 0.0,
                k if k == edges => 1.0,
                k => knots[2 * k + 3],
            })
            .collect();
        Ok(Self {
            weights: vec![1.0; control.len()],
            control,
            knots,
            vertex_params,
        })
    }

    /// Number of polyline vertices.
    pub fn vertex_count(&self) -> usize {
        self.vertex_params.len()
    }

    /// Control-point indices carrying vertex `i`'s weight (both copies at the ends).
    fn control_indices(&self, i: usize) -> std::ops::RangeInclusive<usize> {
        let last = self.control.len() - 1;
        match i {
            0 => 0..=1,
            i if i + 1 == self.vertex_count() => last - 1..=last,
            i => 2 * i + 1..=2 * i + 1,
        }
    }

    /// Sets the weight of polyline vertex `i` (default 1; positive and finite). The curve
    /// moves towards the vertex as the weight grows and passes through it in the limit.
    pub fn set_weight(&mut self, i: usize, weight: f64) -> Result<(), SplineError> {
        if i >= self.vertex_count() {
            return Err(SplineError::NoSuchVertex {
                index: i,
                count: self.vertex_count(),
            });
        }
        if !(weight.is_finite() && weight > 0.0) {
            return Err(SplineError::BadWeight(weight));
        }
        if self.vertex_count() == 1 {
            return Ok(()); // a single point: the weight changes nothing
        }
        for c in self.control_indices(i) {
            self.weights[c] = weight;
        }
        Ok(())
    }

    /// The weight of polyline vertex `i`.
    pub fn weight(&self, i: usize) -> Option<f64> {
        (i < self.vertex_count()).then(|| self.weights[*self.control_indices(i).start()])
    }

    /// The curve point at `u ∈ [0, 1]` (clamped): rational de Boor, i.e. de Boor's algorithm on
    /// the homogeneous points `(w Q, w)` and one division. Exactly the first vertex at `u ≤ 0`
    /// and the last at `u ≥ 1`. No allocation.
    pub fn evaluate(&self, u: f64) -> Vector3<f64> {
        let n = self.control.len() - 1;
        if u <= 0.0 {
            return self.control[0];
        }
        if u >= 1.0 {
            return self.control[n];
        }
        let t = &self.knots;
        // Span k with t[k] ≤ u < t[k + 1], k ∈ [3, n].
        let k = (t.partition_point(|&x| x <= u).saturating_sub(1)).clamp(3, n);
        let mut d: [Vector4<f64>; 4] = std::array::from_fn(|j| {
            let (q, w) = (self.control[k - 3 + j], self.weights[k - 3 + j]);
            Vector4::new(q.x * w, q.y * w, q.z * w, w)
        });
        for r in 1..=3 {
            for j in (r..=3).rev() {
                let lo = t[j + k - 3];
                let alpha = (u - lo) / (t[j + 1 + k - r] - lo);
                d[j] = d[j - 1] * (1.0 - alpha) + d[j] * alpha;
            }
        }
        d[3].xyz() / d[3].w
    }

    /// `n` curve points at `u = i/(n − 1)`, ends exact (`n = 1`: the start only).
    pub fn sample(&self, n: usize) -> Vec<Vector3<f64>> {
        match n {
            0 => Vec::new(),
            1 => vec![self.evaluate(0.0)],
            n => (0..n)
                .map(|i| self.evaluate(i as f64 / (n - 1) as f64))
                .collect(),
        }
    }

    /// The polyline edge `j` (from vertex `j` to `j + 1`) that parameter `u` belongs to and the
    /// fraction `s ∈ [0, 1]` along it, for interpolating orientations per edge. Vertex `k`
    /// sits at the middle knot of its basis function's support, where the curve reaches it as
    /// its weight grows and where, with all weights large, the curve passes from edge `k − 1`
    /// to edge `k` (the basis functions of vertices `k − 1` and `k + 1` meet there).
    /// `u` maps piecewise linearly between these knots, continuous and monotone.
    /// A single-vertex polyline gives `(0, 0.0)`.
    pub fn segment_at(&self, u: f64) -> (usize, f64) {
        let v = &self.vertex_params;
        if v.len() == 1 {
            return (0, 0.0);
        }
        let u = u.clamp(0.0, 1.0);
        let j = v.partition_point(|&x| x <= u).clamp(1, v.len() - 1) - 1;
        (j, ((u - v[j]) / (v[j + 1] - v[j])).clamp(0.0, 1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_polyline(rng: &mut ChaCha8Rng, n: usize) -> Vec<Vector3<f64>> {
        (0..n)
            .map(|_| Vector3::from_fn(|_, _| rng.gen_range(-1.0..1.0)))
            .collect()
    }

    fn point_segment_distance(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
        let ab = b - a;
        let t = if ab.norm_squared() > 0.0 {
            ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p - (a + ab * t)).norm()
    }

    fn distance_to_polyline(p: &Vector3<f64>, poly: &[Vector3<f64>]) -> f64 {
        poly.windows(2)
            .map(|w| point_segment_distance(p, &w[0], &w[1]))
            .fold(f64::INFINITY, f64::min)
    }

    fn max_distance_to_polyline(spline: &RationalCubicBSpline, poly: &[Vector3<f64>]) -> f64 {
        spline
            .sample(4001)
            .iter()
            .map(|p| distance_to_polyline(p, poly))
            .fold(0.0, f64::max)
    }

    #[test]
    fn curve_starts_and_ends_exactly_at_the_end_vertices() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        for n in 1..12 {
            let poly = random_polyline(&mut rng, n);
            let mut spline = RationalCubicBSpline::new(&poly).unwrap();
            for i in 0..n {
                spline.set_weight(i, rng.gen_range(0.1..100.0)).unwrap();
            }
            let samples = spline.sample(50);
            assert_eq!(samples[0], poly[0]);
            assert_eq!(samples[49], poly[n - 1]);
            // Continuous at the ends too (no jump onto the exact end point).
            assert!((spline.evaluate(1e-12) - poly[0]).norm() < 1e-6);
            assert!((spline.evaluate(1.0 - 1e-12) - poly[n - 1]).norm() < 1e-6);
        }
    }

    /// Support-function test: for every direction d, d·C(u) ≤ max over the span's four control
    /// points of d·Q, i.e. C(u) is in their convex hull (hence in the polyline's hull).
    #[test]
    fn curve_stays_in_the_convex_hull_of_each_spans_control_points() {
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        let dirs: Vec<Vector3<f64>> = (0..300)
            .map(|_| Vector3::from_fn(|_, _| rng.gen_range(-1.0..1.0)).normalize())
            .collect();
        for _ in 0..20 {
            let poly = random_polyline(&mut rng, 8);
            let mut spline = RationalCubicBSpline::new(&poly).unwrap();
            for i in 0..8 {
                spline
                    .set_weight(i, 10f64.powf(rng.gen_range(-2.0..3.0)))
                    .unwrap();
            }
            for s in 0..2000 {
                let u = (s as f64 + 0.5) / 2000.0;
                let p = spline.evaluate(u);
                let k = spline.knots.partition_point(|&x| x <= u) - 1;
                let hull = &spline.control[k - 3..=k];
                for d in &dirs {
                    let support = hull.iter().map(|q| d.dot(q)).fold(f64::MIN, f64::max);
                    assert!(d.dot(&p) <= support + 1e-12);
                }
            }
        }
    }

    /// At every interior knot the one-sided first and second derivatives (second-order
    /// one-sided finite differences) agree, while the third derivative jumps: C² and no more.
    #[test]
    fn curve_is_c2_at_every_interior_knot_with_random_weights() {
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let mut third_jump: f64 = 0.0;
        for _ in 0..10 {
            let poly = random_polyline(&mut rng, 7);
            let mut spline = RationalCubicBSpline::new(&poly).unwrap();
            for i in 0..7 {
                spline.set_weight(i, rng.gen_range(0.2..5.0)).unwrap();
            }
            let knots = spline.knots.clone();
            for k in 4..knots.len() - 4 {
                let width = (knots[k] - knots[k - 1]).min(knots[k + 1] - knots[k]);
                // Steps small enough for the truncation error (the rational curve has large
                // high derivatives) and large enough for rounding, for each order.
                let (h, h3) = (1e-4 * width, 1e-3 * width);
                let f = |x: f64| spline.evaluate(knots[k] + x);
                // One-sided, second-order accurate; `s = ±h` picks the side.
                let d1 = |s: f64| (f(0.0) * 3.0 - f(s) * 4.0 + f(2.0 * s)) / (-2.0 * s);
                let d2 =
                    |s: f64| (f(0.0) * 2.0 - f(s) * 5.0 + f(2.0 * s) * 4.0 - f(3.0 * s)) / (s * s);
                let d3 =
                    |s: f64| (f(3.0 * s) - f(2.0 * s) * 3.0 + f(s) * 3.0 - f(0.0)) / (s * s * s);
                let (l1, r1, l2, r2) = (d1(-h), d1(h), d2(-h), d2(h));
                assert!(
                    (l1 - r1).norm() <= 1e-4 * (1.0 + l1.norm()),
                    "C¹ at knot {k}"
                );
                assert!(
                    (l2 - r2).norm() <= 1e-3 * (1.0 + l2.norm()),
                    "C² at knot {k}: {l2} {r2} h {h}"
                );
                let scale = 1.0 + d3(h3).norm();
                third_jump = third_jump.max((d3(-h3) - d3(h3)).norm() / scale);
            }
        }
        assert!(
            third_jump > 0.1,
            "the estimator sees a C³ jump of {third_jump}"
        );
    }

    #[test]
    fn raising_one_weight_pulls_the_curve_through_that_vertex() {
        let mut rng = ChaCha8Rng::seed_from_u64(24);
        let poly = random_polyline(&mut rng, 6);
        for k in 1..5 {
            let mut spline = RationalCubicBSpline::new(&poly).unwrap();
            let mut last = f64::INFINITY;
            for e in 0..8 {
                spline.set_weight(k, 10f64.powi(e)).unwrap();
                let gap = spline
                    .sample(20_001)
                    .iter()
                    .map(|p| (p - poly[k]).norm())
                    .fold(f64::INFINITY, f64::min);
                assert!(gap < last, "vertex {k}, weight 1e{e}: {gap} ≥ {last}");
                last = gap;
            }
            assert!(last < 1e-5, "vertex {k}: still {last} away");
            // The mapping puts the parameter where the curve meets the vertex.
            let (j, s) = spline.segment_at(spline.vertex_params[k]);
            assert!((j == k && s == 0.0) || (j + 1 == k && s == 1.0));
            assert!((spline.evaluate(spline.vertex_params[k]) - poly[k]).norm() < 1e-5);
        }
    }

    #[test]
    fn raising_all_weights_converges_monotonically_to_the_polyline() {
        let mut rng = ChaCha8Rng::seed_from_u64(25);
        for n in [3, 5, 9] {
            let poly = random_polyline(&mut rng, n);
            let mut spline = RationalCubicBSpline::new(&poly).unwrap();
            let first = max_distance_to_polyline(&spline, &poly);
            let mut last = first;
            for e in 1..8 {
                for i in 1..n - 1 {
                    spline.set_weight(i, 10f64.powi(e)).unwrap();
                }
                let d = max_distance_to_polyline(&spline, &poly);
                assert!(d < last, "n {n}, weights 1e{e}: {d} ≥ {last}");
                last = d;
            }
            assert!(last < 1e-5 * first, "n {n}: {last} vs {first}");
        }
    }

    /// With heavy weights the curve at `u` lies on the edge `segment_at(u)` names.
    #[test]
    fn segment_at_names_the_edge_the_curve_is_on() {
        let mut rng = ChaCha8Rng::seed_from_u64(26);
        let poly = random_polyline(&mut rng, 7);
        let mut spline = RationalCubicBSpline::new(&poly).unwrap();
        for i in 0..7 {
            spline.set_weight(i, 1e8).unwrap();
        }
        let mut previous = (0, 0.0);
        for s in 0..=5000 {
            let u = s as f64 / 5000.0;
            let (j, f) = spline.segment_at(u);
            assert!((j, f) >= previous, "monotone");
            previous = (j, f);
            let p = spline.evaluate(u);
            assert!(
                point_segment_distance(&p, &poly[j], &poly[j + 1]) < 1e-6,
                "u {u}"
            );
        }
        assert_eq!(spline.segment_at(0.0), (0, 0.0));
        assert_eq!(spline.segment_at(1.0), (5, 1.0));
    }

    #[test]
    fn degenerate_polylines_and_bad_input_are_handled() {
        let p = Vector3::new(1.0, 2.0, 3.0);
        let single = RationalCubicBSpline::new(&[p]).unwrap();
        assert!(single.sample(7).iter().all(|q| (q - p).norm() < 1e-15));
        assert_eq!(single.segment_at(0.4), (0, 0.0));
        // Repeated vertices (a pause of the position): finite, through the paused point, and
        // each zero-length edge keeps a (short) parameter interval of its own.
        let q = Vector3::new(1.0, 0.0, 0.0);
        let poly = [Vector3::zeros(), q, q, q, Vector3::new(1.0, 1.0, 0.0)];
        let spline = RationalCubicBSpline::new(&poly).unwrap();
        assert!(
            spline
                .sample(1001)
                .iter()
                .all(|u| u.iter().all(|c| c.is_finite()))
        );
        assert!((spline.evaluate(spline.vertex_params[2]) - q).norm() < 1e-12);
        for j in 1..3 {
            let (a, b) = (spline.vertex_params[j], spline.vertex_params[j + 1]);
            assert!(b > a);
            assert_eq!(spline.segment_at(0.5 * (a + b)).0, j);
        }
        let all_same = RationalCubicBSpline::new(&[p, p, p]).unwrap();
        assert!(all_same.sample(9).iter().all(|q| (q - p).norm() < 1e-15));
        assert_eq!(all_same.segment_at(0.75).0, 1);
        assert_eq!(RationalCubicBSpline::new(&[]), Err(SplineError::NoVertices));
        let nan = Vector3::new(f64::NAN, 0.0, 0.0);
        assert_eq!(
            RationalCubicBSpline::new(&[p, nan]),
            Err(SplineError::NonFiniteVertex(1))
        );
        let mut s = RationalCubicBSpline::new(&poly).unwrap();
        assert!(s.set_weight(5, 1.0).is_err());
        assert!(s.set_weight(1, 0.0).is_err());
        assert!(s.set_weight(1, f64::INFINITY).is_err());
        assert_eq!(s.weight(1), Some(1.0));
    }
}
