//! The planner's link model: capsules derived from the URDF collision shapes that contain
//! them (conservative: a capsule clear of a pole proves its shapes clear), so that collision
//! checking reduces to the segment–segment distance of the paper's Algorithm 1.

use std::sync::Arc;

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector2, Vector3};
use rand::Rng;

use super::mesh::Mesh;

/// A box is split into at most this many capsules along its second-longest edge.
const MAX_BOX_SPLIT: usize = 2;

/// The set of points within `radius` of the segment [a, b].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Capsule {
    pub a: Point3<f64>,
    pub b: Point3<f64>,
    pub radius: f64,
}

impl Capsule {
    /// The capsule moved by `iso` (a rigid motion keeps the radius).
    pub fn transformed(&self, iso: &Isometry3<f64>) -> Capsule {
        Capsule {
            a: iso * self.a,
            b: iso * self.b,
            radius: self.radius,
        }
    }

    /// Distance from `p` to the capsule's surface: negative inside, zero on it.
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        let ab = self.b - self.a;
        let len2 = ab.norm_squared();
        let t = if len2 > 0.0 {
            ((p - self.a).dot(&ab) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p - (self.a + ab * t)).norm() - self.radius
    }

    /// The capsule's volume: π r² |b − a| + 4/3 π r³.
    pub fn volume(&self) -> f64 {
        let r = self.radius;
        std::f64::consts::PI * r * r * ((self.b - self.a).norm() + 4.0 / 3.0 * r)
    }

    /// Whether `p` lies in the closed capsule.
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        self.signed_distance(p) <= 0.0
    }
}

/// A URDF collision shape in its own frame (URDF conventions: primitives centred at the
/// origin).
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// Half extents along local x, y, z.
    Box {
        half: Vector3<f64>,
    },
    /// Axis along local z, centred.
    Cylinder {
        radius: f64,
        length: f64,
    },
    Sphere {
        radius: f64,
    },
    /// A mesh, scaled; it collides as its convex hull.
    Mesh(Arc<Mesh>),
}

/// The largest size or offset (m) a URDF may give: a climbing robot's links are metres at
/// most, and far beyond this the segment distances lose their precision in f64 (a 1e30 m
/// cylinder was judged clear of every pole). Larger is taken for a unit slip.
pub const MAX_URDF_LENGTH_M: f64 = 100.0;

/// The shape of a URDF `<geometry>`: box, cylinder or sphere with finite, non-negative
/// dimensions up to [`MAX_URDF_LENGTH_M`]; `None` for capsules, meshes and invalid dimensions.
pub fn shape_from_urdf(geometry: &urdf_rs::Geometry) -> Option<Shape> {
    let ok = |x: f64| x.is_finite() && (0.0..=MAX_URDF_LENGTH_M).contains(&x);
    match geometry {
        urdf_rs::Geometry::Box { size } if size.iter().all(|&x| ok(x)) => Some(Shape::Box {
            half: Vector3::new(size[0], size[1], size[2]) / 2.0,
        }),
        urdf_rs::Geometry::Cylinder { radius, length } if ok(*radius) && ok(*length) => {
            Some(Shape::Cylinder {
                radius: *radius,
                length: *length,
            })
        }
        urdf_rs::Geometry::Sphere { radius } if ok(*radius) => {
            Some(Shape::Sphere { radius: *radius })
        }
        _ => None,
    }
}

/// A URDF `<origin>` as an isometry: translation `xyz`, rotation Rz(yaw)·Ry(pitch)·Rx(roll).
pub fn isometry_from_urdf(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.xyz.0;
    let [roll, pitch, yaw] = pose.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}

/// The capsules (in the link frame) bounding one URDF `<collision>` element; `None` when its
/// geometry is not a box, cylinder or sphere.
pub fn collision_capsules(collision: &urdf_rs::Collision) -> Option<Vec<Capsule>> {
    let shape = shape_from_urdf(&collision.geometry)?;
    Some(bounding_capsules(
        &shape,
        &isometry_from_urdf(&collision.origin),
    ))
}

/// Capsules, in the frame in which `origin` places the shape, whose union contains it.
///
/// - Cylinder: its own axis and radius (the tightest capsule: a rim point forbids a shorter
///   axis or a smaller radius).
/// - Sphere: a zero-length capsule of the same radius.
/// - Box with half extents h_u ≥ h_v ≥ h_w: the box is cut along its second-longest edge into
///   k slabs, each bounded by a capsule along the longest edge through the slab's centre with
///   radius √((h_v/k)² + h_w²), the half-diagonal of the slab's cross-section. The volume of
///   the cylindrical parts, ∝ k·((h_v/k)² + h_w²), is least at k = h_v/h_w, so
///   k = round(h_v/h_w), clamped to [1, `MAX_BOX_SPLIT`] to bound the number of pair checks.
/// - Mesh: [`mesh_capsules`], fitted to its convex hull.
pub fn bounding_capsules(shape: &Shape, origin: &Isometry3<f64>) -> Vec<Capsule> {
    let local =
        |a: Point3<f64>, b: Point3<f64>, radius: f64| Capsule { a, b, radius }.transformed(origin);
    match shape {
        Shape::Sphere { radius } => vec![local(Point3::origin(), Point3::origin(), *radius)],
        Shape::Cylinder { radius, length } => {
            let h = length / 2.0;
            vec![local(
                Point3::new(0.0, 0.0, -h),
                Point3::new(0.0, 0.0, h),
                *radius,
            )]
        }
        Shape::Mesh(mesh) => mesh_capsules(mesh)
            .into_iter()
            .map(|c| c.transformed(origin))
            .collect(),
        Shape::Box { half } => {
            let half = half.abs();
            let mut axes = [0, 1, 2];
            axes.sort_by(|&i, &j| half[j].total_cmp(&half[i]));
            let [u, v, w] = axes;
            let ratio = half[v] / half[w];
            let k = if ratio >= 1.5 {
                (ratio.round() as usize).min(MAX_BOX_SPLIT)
            } else {
                1
            };
            let slab = half[v] / k as f64;
            let radius = slab.hypot(half[w]);
            (0..k)
                .map(|i| {
                    let mut centre = Point3::origin();
                    centre[v] = -half[v] + slab * (2 * i + 1) as f64;
                    let (mut a, mut b) = (centre, centre);
                    a[u] = -half[u];
                    b[u] = half[u];
                    local(a, b, radius)
                })
                .collect()
        }
    }
}

/// Added to a fitted capsule's radius, so that rounding in the fit never leaves a hull
/// vertex outside (m).
const FIT_SLACK_M: f64 = 1e-9;

/// Capsules whose union contains a mesh's convex hull H, in the mesh's frame: of the
/// candidates below, the least total volume. A candidate picks a frame (the mesh's own axes,
/// or the principal axes of H's vertices), a capsule axis u among its axes, and cuts H into
/// k ≤ [`MAX_BOX_SPLIT`] equal slabs across another axis v (as a box is cut). Each slab of H
/// is convex, the hull of H's vertices in it and of the points where H's edges cross the
/// cutting planes, so the capsule of [`enclosing_capsule`] around those points contains the
/// slab: the union contains H, and so every mesh vertex.
pub fn mesh_capsules(mesh: &Mesh) -> Vec<Capsule> {
    let edges: Vec<(usize, usize)> = mesh
        .hull_triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| (a.min(b) as usize, a.max(b) as usize))
        .collect();
    let mut best: Option<(f64, Vec<Capsule>)> = None;
    for frame in [Matrix3::identity(), principal_axes(&mesh.hull)] {
        for u in 0..3 {
            for v in (0..3).filter(|&v| v != u) {
                for k in 1..=MAX_BOX_SPLIT {
                    let axis = frame.column(u).into_owned();
                    let across = frame.column(v).into_owned();
                    let capsules: Vec<Capsule> = hull_slabs(&mesh.hull, &edges, &across, k)
                        .iter()
                        .filter(|slab| !slab.is_empty())
                        .map(|slab| enclosing_capsule(slab, &axis))
                        .collect();
                    let volume: f64 = capsules.iter().map(Capsule::volume).sum();
                    if best.as_ref().is_none_or(|(v, _)| volume < *v) {
                        best = Some((volume, capsules));
                    }
                }
            }
        }
    }
    best.map(|(_, c)| c).unwrap_or_default()
}

/// The eigenvectors of the covariance of `points` (columns): the axes of a long or flat mesh.
fn principal_axes(points: &[Point3<f64>]) -> Matrix3<f64> {
    let n = points.len().max(1) as f64;
    let mean = points.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n;
    let cov = points
        .iter()
        .map(|p| (p.coords - mean) * (p.coords - mean).transpose())
        .sum::<Matrix3<f64>>()
        / n;
    cov.symmetric_eigen().eigenvectors
}

/// The vertices of the k slabs of the convex hull (`points`, its `edges`) between the planes
/// normal to `across` that cut its extent along it into k equal parts: per slab, the hull's
/// vertices within it and the points where hull edges cross its two planes.
fn hull_slabs(
    points: &[Point3<f64>],
    edges: &[(usize, usize)],
    across: &Vector3<f64>,
    k: usize,
) -> Vec<Vec<Point3<f64>>> {
    let s: Vec<f64> = points.iter().map(|p| p.coords.dot(across)).collect();
    let (lo, hi) = s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| {
            (l.min(x), h.max(x))
        });
    let cut = |i: usize| lo + (hi - lo) * i as f64 / k as f64;
    (0..k)
        .map(|i| {
            let (a, b) = (cut(i), if i + 1 == k { hi } else { cut(i + 1) });
            let mut slab: Vec<Point3<f64>> = points
                .iter()
                .zip(&s)
                .filter(|(_, x)| (a..=b).contains(*x))
                .map(|(p, _)| *p)
                .collect();
            for &(p, q) in edges {
                for plane in [a, b] {
                    if (s[p] - plane) * (s[q] - plane) < 0.0 {
                        let t = (plane - s[p]) / (s[q] - s[p]);
                        slab.push(points[p] + (points[q] - points[p]) * t);
                    }
                }
            }
            slab
        })
        .collect()
}

/// A capsule along the unit `axis` containing every point: its segment lies on the line
/// through the centre of the points' smallest enclosing circle in the plane normal to
/// `axis`, its radius r is their largest distance from that line, and its ends a ≤ b along
/// the axis are the tightest with every point (t, ρ) (axial position, distance from the
/// line) within r of [a, b]: b ≥ t − √(r² − ρ²) and a ≤ t + √(r² − ρ²) for all points.
fn enclosing_capsule(points: &[Point3<f64>], axis: &Vector3<f64>) -> Capsule {
    let hint = if axis.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = axis.cross(&hint).normalize();
    let e2 = axis.cross(&e1);
    let plane: Vec<Vector2<f64>> = points
        .iter()
        .map(|p| Vector2::new(p.coords.dot(&e1), p.coords.dot(&e2)))
        .collect();
    let centre = smallest_circle_centre(&plane);
    let rho: Vec<f64> = plane.iter().map(|p| (p - centre).norm()).collect();
    let radius = rho.iter().fold(0.0_f64, |m, &r| m.max(r));
    let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
    for (p, r) in points.iter().zip(&rho) {
        let t = p.coords.dot(axis);
        let reach = (radius * radius - r * r).max(0.0).sqrt();
        a = a.min(t + reach);
        b = b.max(t - reach);
    }
    // Every point is within r of any centre in [b, a] when b ≤ a: one point suffices.
    if b <= a {
        (a, b) = ((a + b) / 2.0, (a + b) / 2.0);
    }
    let on_line = |t: f64| Point3::from(e1 * centre.x + e2 * centre.y + axis * t);
    Capsule {
        a: on_line(a),
        b: on_line(b),
        radius: radius + FIT_SLACK_M,
    }
}

/// The centre of the smallest circle containing `points` (Welzl's incremental algorithm:
/// a point outside the current circle lies on the boundary of the next). The caller takes
/// the radius as the largest distance from it, so rounding here costs tightness only.
fn smallest_circle_centre(points: &[Vector2<f64>]) -> Vector2<f64> {
    let outside = |c: &Vector2<f64>, r: f64, p: &Vector2<f64>| (p - c).norm() > r * (1.0 + 1e-12);
    let Some(&first) = points.first() else {
        return Vector2::zeros();
    };
    let (mut c, mut r) = (first, 0.0);
    for i in 1..points.len() {
        if !outside(&c, r, &points[i]) {
            continue;
        }
        (c, r) = (points[i], 0.0);
        for j in 0..i {
            if !outside(&c, r, &points[j]) {
                continue;
            }
            c = (points[i] + points[j]) / 2.0;
            r = (points[i] - c).norm();
            for k in 0..j {
                if outside(&c, r, &points[k]) {
                    c = circumcentre(points[i], points[j], points[k]).unwrap_or(c);
                    r = [points[i], points[j], points[k]]
                        .iter()
                        .map(|p| (p - c).norm())
                        .fold(0.0, f64::max);
                }
            }
        }
    }
    c
}

/// The centre of the circle through three points; `None` when they are collinear.
fn circumcentre(a: Vector2<f64>, b: Vector2<f64>, c: Vector2<f64>) -> Option<Vector2<f64>> {
    let (ab, ac) = (b - a, c - a);
    let d = 2.0 * (ab.x * ac.y - ab.y * ac.x);
    if d.abs() < 1e-300 {
        return None;
    }
    let (b2, c2) = (ab.norm_squared(), ac.norm_squared());
    Some(a + Vector2::new(ac.y * b2 - ab.y * c2, ab.x * c2 - ac.x * b2) / d)
}

/// `n` random points on the surface of `shape` placed by `origin`, with edges and corners
/// (box) and rims (cylinder) drawn often: a quarter of the free coordinates are snapped to
/// their bounds. For checking that bounding volumes contain the shape.
pub fn sample_surface<R: Rng + ?Sized>(
    shape: &Shape,
    origin: &Isometry3<f64>,
    n: usize,
    rng: &mut R,
) -> Vec<Point3<f64>> {
    (0..n).map(|_| origin * sample_local(shape, rng)).collect()
}

fn sample_local<R: Rng + ?Sized>(shape: &Shape, rng: &mut R) -> Point3<f64> {
    // Uniform in [-h, h], or one of ±h with probability 1/4.
    let coord = |rng: &mut R, h: f64| {
        let x: f64 = rng.gen_range(-1.0..=1.0);
        let x = if rng.gen_bool(0.25) { x.signum() } else { x };
        x * h
    };
    match *shape {
        Shape::Mesh(ref mesh) => mesh.vertices[rng.gen_range(0..mesh.vertices.len())],
        Shape::Sphere { radius } => {
            let v: Vector3<f64> = loop {
                let v = Vector3::from_fn(|_, _| rng.gen_range(-1.0..=1.0));
                let n2: f64 = v.norm_squared();
                if n2 > 1e-6 && n2 <= 1.0 {
                    break v;
                }
            };
            Point3::from(v.normalize() * radius)
        }
        Shape::Cylinder { radius, length } => {
            let phi = rng.gen_range(0.0..std::f64::consts::TAU);
            let h = length / 2.0;
            let (rho, z) = if rng.gen_bool(0.5) {
                (radius, coord(rng, h))
            } else {
                let rho = radius * rng.gen_range(0.0..=1.0_f64).sqrt();
                let rho = if rng.gen_bool(0.25) { radius } else { rho };
                (rho, if rng.gen_bool(0.5) { h } else { -h })
            };
            Point3::new(rho * phi.cos(), rho * phi.sin(), z)
        }
        Shape::Box { half } => {
            let face = rng.gen_range(0..3);
            let mut p = Point3::origin();
            for i in 0..3 {
                p[i] = if i == face {
                    if rng.gen_bool(0.5) { half[i] } else { -half[i] }
                } else {
                    coord(rng, half[i])
                };
            }
            p
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Rotation3};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// Slack allowed for rounding in containment checks (metres).
    const EPS: f64 = 1e-12;

    fn random_pose(rng: &mut ChaCha8Rng) -> Isometry3<f64> {
        let v = |rng: &mut ChaCha8Rng, s: f64| Vector3::from_fn(|_, _| rng.gen_range(-s..s));
        Isometry3::new(v(rng, 1.0), v(rng, std::f64::consts::PI))
    }

    fn random_shape(rng: &mut ChaCha8Rng) -> Shape {
        let size = |rng: &mut ChaCha8Rng| rng.gen_range(0.001..0.3);
        match rng.gen_range(0..4) {
            0 => Shape::Sphere { radius: size(rng) },
            1 => Shape::Cylinder {
                radius: size(rng),
                length: size(rng),
            },
            // A flat box, so that splitting is exercised.
            2 => {
                let h = size(rng);
                Shape::Box {
                    half: Vector3::new(h, h * rng.gen_range(1.5..3.0), h * 0.2),
                }
            }
            _ => Shape::Box {
                half: Vector3::new(size(rng), size(rng), size(rng)),
            },
        }
    }

    fn union_signed_distance(capsules: &[Capsule], p: &Point3<f64>) -> f64 {
        capsules
            .iter()
            .map(|c| c.signed_distance(p))
            .fold(f64::INFINITY, f64::min)
    }

    /// Fixed-axis roll-pitch-yaw as URDF defines it, from explicit rotation matrices.
    fn urdf_rotation([r, p, y]: [f64; 3]) -> Matrix3<f64> {
        let (sr, cr) = r.sin_cos();
        let (sp, cp) = p.sin_cos();
        let (sy, cy) = y.sin_cos();
        let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cr, -sr, 0.0, sr, cr);
        let ry = Matrix3::new(cp, 0.0, sp, 0.0, 1.0, 0.0, -sp, 0.0, cp);
        let rz = Matrix3::new(cy, -sy, 0.0, sy, cy, 0.0, 0.0, 0.0, 1.0);
        rz * ry * rx
    }

    #[test]
    fn bounding_capsules_contain_sampled_surfaces_of_2000_random_shapes() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for _ in 0..2000 {
            let (shape, pose) = (random_shape(&mut rng), random_pose(&mut rng));
            let capsules = bounding_capsules(&shape, &pose);
            for p in sample_surface(&shape, &pose, 500, &mut rng) {
                let d = union_signed_distance(&capsules, &p);
                assert!(d <= EPS, "{shape:?} at {pose}: {p} outside by {d}");
            }
        }
    }

    #[test]
    fn cylinder_capsule_is_its_own_axis_and_radius() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for _ in 0..1000 {
            let pose = random_pose(&mut rng);
            let (radius, length) = (rng.gen_range(0.01..0.2), rng.gen_range(0.01..0.5));
            let capsules = bounding_capsules(&Shape::Cylinder { radius, length }, &pose);
            assert_eq!(capsules.len(), 1);
            let c = capsules[0];
            assert_eq!(c.radius, radius);
            let end = |z: f64| pose * Point3::new(0.0, 0.0, z * length / 2.0);
            assert!((c.a - end(-1.0)).norm() <= EPS);
            assert!((c.b - end(1.0)).norm() <= EPS);
        }
    }

    #[test]
    fn sphere_capsule_is_a_point_with_the_sphere_radius() {
        let pose = Isometry3::translation(0.1, 0.2, 0.3);
        let capsules = bounding_capsules(&Shape::Sphere { radius: 0.05 }, &pose);
        let centre = Point3::new(0.1, 0.2, 0.3);
        assert_eq!(
            capsules,
            vec![Capsule {
                a: centre,
                b: centre,
                radius: 0.05
            }]
        );
    }

    /// Every corner of a box is on the boundary of its capsules, so no capsule can shrink its
    /// radius (or its axis) and still contain the box.
    #[test]
    fn box_corners_lie_on_the_capsule_surface() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for _ in 0..1000 {
            let pose = random_pose(&mut rng);
            let half = Vector3::from_fn(|_, _| rng.gen_range(0.001..0.3));
            let capsules = bounding_capsules(&Shape::Box { half }, &pose);
            for corner in 0..8 {
                let sign = |bit: usize| if corner >> bit & 1 == 1 { 1.0 } else { -1.0 };
                let p = pose * Point3::new(sign(0) * half.x, sign(1) * half.y, sign(2) * half.z);
                let d = union_signed_distance(&capsules, &p);
                assert!(d.abs() <= EPS, "corner {p} at {d} from the surface");
            }
        }
    }

    #[test]
    fn flat_box_is_split_in_two_thinner_capsules_and_a_cube_is_not() {
        let id = Isometry3::identity();
        let flat = bounding_capsules(
            &Shape::Box {
                half: Vector3::new(0.03, 0.09, 0.015),
            },
            &id,
        );
        assert_eq!(flat.len(), 2);
        assert!((flat[0].radius - 0.015_f64.hypot(0.015)).abs() <= EPS);
        assert!(flat.iter().all(|c| c.a.y == -0.09 && c.b.y == 0.09));
        let cube = bounding_capsules(
            &Shape::Box {
                half: Vector3::new(0.1, 0.1, 0.1),
            },
            &id,
        );
        assert_eq!(cube.len(), 1);
        assert!((cube[0].radius - 0.1_f64.hypot(0.1)).abs() <= EPS);
    }

    #[test]
    fn isometry_from_urdf_is_translation_times_fixed_axis_rpy() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        for _ in 0..1000 {
            let xyz = [0; 3].map(|_| rng.gen_range(-1.0..1.0));
            let rpy = [0; 3].map(|_| rng.gen_range(-4.0..4.0));
            let pose = urdf_rs::Pose {
                xyz: urdf_rs::Vec3(xyz),
                rpy: urdf_rs::Vec3(rpy),
            };
            let iso = isometry_from_urdf(&pose);
            let expected = urdf_rotation(rpy);
            assert!((iso.rotation.to_rotation_matrix().into_inner() - expected).norm() <= 1e-12);
            assert_eq!(iso.translation.vector, Vector3::from(xyz));
        }
    }

    #[test]
    fn shape_from_urdf_rejects_meshes_capsules_and_invalid_sizes() {
        use urdf_rs::Geometry as G;
        let rejected = [
            G::Mesh {
                filename: "a.stl".into(),
                scale: None,
            },
            G::Capsule {
                radius: 0.1,
                length: 0.2,
            },
            G::Box {
                size: urdf_rs::Vec3([0.1, -0.1, 0.1]),
            },
            G::Cylinder {
                radius: f64::NAN,
                length: 0.1,
            },
            G::Sphere { radius: -1.0 },
            G::Cylinder {
                radius: 0.045,
                length: 1e30,
            },
        ];
        for g in &rejected {
            assert_eq!(shape_from_urdf(g), None, "{g:?}");
        }
        let cylinder = G::Cylinder {
            radius: 0.045,
            length: 0.3,
        };
        assert_eq!(
            shape_from_urdf(&cylinder),
            Some(Shape::Cylinder {
                radius: 0.045,
                length: 0.3
            })
        );
    }

    /// Every collision shape of both robots is a box, cylinder or sphere, and points sampled on
    /// it (placed by its URDF origin, computed here from explicit rotation matrices) are inside
    /// the capsules derived from it.
    #[test]
    fn urdf_collision_shapes_are_inside_their_capsules() {
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        for robot in ["climbot5d", "climbot6d"] {
            let path = format!("{}/urdf/{robot}.urdf", env!("CARGO_MANIFEST_DIR"));
            let urdf = urdf_rs::read_file(&path).expect("the project's URDF parses");
            let mut checked = 0;
            for link in &urdf.links {
                for collision in &link.collision {
                    let shape = shape_from_urdf(&collision.geometry).expect("a primitive shape");
                    let capsules = collision_capsules(collision).expect("capsules");
                    let rotation = urdf_rotation(collision.origin.rpy.0);
                    let origin = Isometry3::from_parts(
                        Translation3::from(Vector3::from(collision.origin.xyz.0)),
                        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                            rotation,
                        )),
                    );
                    for p in sample_surface(&shape, &origin, 5000, &mut rng) {
                        let d = union_signed_distance(&capsules, &p);
                        assert!(d <= EPS, "{robot} {}: {p} outside by {d}", link.name);
                    }
                    checked += 1;
                }
            }
            assert!(checked >= 10, "{robot}: only {checked} collision shapes");
        }
    }
}
