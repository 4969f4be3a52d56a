//! Kinematics of both robots against independent references: FK by the link tree vs a walk
//! of the URDF from its own root, IK round trips, re-rooting, eq. 13.

use nalgebra::{Isometry3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use trussclimb::robot::{Robot, RobotKind, planar_grasp_gammas};
use trussclimb::world::{Gripper, grasp_rotation};

mod common;
use common::random_q;

fn robots() -> Vec<Robot> {
    vec![
        Robot::builtin("climbot5d").unwrap(),
        Robot::builtin("climbot6d").unwrap(),
    ]
}

fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let dp = (a.translation.vector - b.translation.vector).norm();
    let dr = a.rotation.angle_to(&b.rotation);
    (dp, dr)
}

/// Every link's frame in the URDF's own root frame at `q`, walking the file's joints as
/// written (origin · R(axis, q)): forward kinematics that shares no code with the robot model.
fn urdf_walk(robot: &Robot, q: &[f64]) -> std::collections::HashMap<String, Isometry3<f64>> {
    use nalgebra::{Translation3, Unit, UnitQuaternion};
    let iso = |p: &urdf_rs::Pose| {
        let [x, y, z] = p.xyz.0;
        let [r, pi, ya] = p.rpy.0;
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(r, pi, ya),
        )
    };
    let children: std::collections::HashSet<&str> = robot
        .urdf
        .joints
        .iter()
        .map(|j| j.child.link.as_str())
        .collect();
    let root = robot
        .urdf
        .links
        .iter()
        .find(|l| !children.contains(l.name.as_str()))
        .unwrap();
    let mut frames = std::collections::HashMap::from([(root.name.clone(), Isometry3::identity())]);
    while frames.len() < robot.urdf.links.len() {
        for j in &robot.urdf.joints {
            let Some(parent) = frames.get(&j.parent.link).copied() else {
                continue;
            };
            let mut local = iso(&j.origin);
            if let Some(k) = robot.joints.iter().position(|x| x.name == j.name) {
                let axis = Unit::new_normalize(Vector3::from(j.axis.xyz.0));
                local *= UnitQuaternion::from_axis_angle(&axis, q[k]);
            }
            frames.insert(j.child.link.clone(), parent * local);
        }
    }
    frames
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

/// Distance of q from the IK singularities: wrist on the base axis, straight elbow, and
/// (6D) i2 ∥ i3.
fn singularity_margin(robot: &Robot, q: &[f64]) -> f64 {
    let poses = robot.link_poses(Gripper::G1, q);
    let tip = poses[robot.grasp_link(Gripper::G2)];
    let w = tip.translation.vector + tip.rotation * Vector3::z() * robot.dims.l4;
    let radial = (w.x * w.x + w.y * w.y).sqrt();
    let elbow = q[2].sin().abs();
    let mut m = radial.min(elbow);
    if robot.kind == RobotKind::Climbot6D {
        m = m.min(q[4].sin().abs());
    }
    m
}

#[test]
fn ik_round_trip_contains_every_sampled_configuration_for_both_bases() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for robot in robots() {
        for base in [Gripper::G1, Gripper::G2] {
            let (mut tested, mut skipped, mut solutions) = (0, 0, 0);
            while tested < 10_000 {
                let q = random_q(&robot, &mut rng);
                if singularity_margin(&robot, &q) < 1e-6 {
                    skipped += 1;
                    continue;
                }
                tested += 1;
                let target = robot.swing_pose(base, &q);
                let sols = robot.ik_all(base, &target);
                solutions += sols.len();
                let max = if robot.kind == RobotKind::Climbot5D {
                    4
                } else {
                    8
                };
                assert!(sols.len() <= max, "{} solutions", sols.len());
                let found = sols
                    .iter()
                    .any(|s| s.iter().zip(&q).all(|(a, b)| angle_diff(*a, *b) < 1e-7));
                assert!(
                    found,
                    "{} base {:?}: q = {q:?} not among {sols:?}",
                    robot.name, base
                );
                for s in &sols {
                    assert!(robot.within_limits(s));
                    let (dp, dr) = pose_error(&robot.swing_pose(base, s), &target);
                    assert!(dp < 1e-9 && dr < 1e-9, "solution error {dp} m {dr} rad");
                }
            }
            println!(
                "{} base {:?}: {tested} configurations, {skipped} skipped within 1e-6 of a singularity, {:.2} solutions each",
                robot.name,
                base,
                solutions as f64 / tested as f64
            );
        }
    }
}

#[test]
fn tree_fk_matches_a_walk_of_the_urdf_and_reroots_to_identity() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for robot in robots() {
        let (g1, g2) = (robot.grasp_link(Gripper::G1), robot.grasp_link(Gripper::G2));
        for _ in 0..2000 {
            let q = random_q(&robot, &mut rng);
            let from_g1 = robot.link_poses(Gripper::G1, &q);
            let from_g2 = robot.link_poses(Gripper::G2, &q);
            // Tree FK (g1 root) and the swing chain vs the URDF walked from its own root.
            let walk = urdf_walk(&robot, &q);
            let g1_to_g2 = walk["g1_grasp"].inverse() * walk["g2_grasp"];
            for fk in [from_g1[g2], robot.swing_pose(Gripper::G1, &q)] {
                let (dp, dr) = pose_error(&fk, &g1_to_g2);
                assert!(dp < 1e-12 && dr < 1e-12);
            }
            let (dp, dr) = pose_error(&robot.swing_pose(Gripper::G2, &q), &g1_to_g2.inverse());
            assert!(dp < 1e-12 && dr < 1e-12);
            // T_g1→g2 · T_g2→g1 = I, from two independently rooted trees.
            let id = from_g1[g2] * from_g2[g1];
            assert!(id.translation.vector.norm() < 1e-12 && id.rotation.angle() < 1e-12);
            // Every link agrees between the two roots.
            for (a, b) in from_g1.iter().zip(&from_g2) {
                let (dp, dr) = pose_error(a, &(from_g1[g2] * b));
                assert!(dp < 1e-12 && dr < 1e-12);
            }
        }
    }
}

#[test]
fn climbot5d_satisfies_eq13_in_every_configuration() {
    let robot = Robot::builtin("climbot5d").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for base in [Gripper::G1, Gripper::G2] {
        for _ in 0..10_000 {
            let q = random_q(&robot, &mut rng);
            let t = robot.swing_pose(base, &q);
            let (n, a) = (t.rotation * Vector3::x(), t.rotation * Vector3::z());
            let p = t.translation.vector;
            if (p.x * p.x + p.y * p.y).sqrt() < 1e-9 {
                continue;
            }
            let beta = p.y.atan2(p.x);
            let m = Vector3::new(-beta.sin(), beta.cos(), 0.0);
            assert!(a.dot(&n).abs() < 1e-9, "a·n = {}", a.dot(&n));
            assert!(a.dot(&m).abs() < 1e-9, "a·m = {}", a.dot(&m));
        }
    }
}

#[test]
fn rerooted_urdf_is_the_same_robot_seen_from_g2() {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    for robot in robots() {
        let model = robot.rerooted_urdf(Gripper::G2);
        let (urdf, offsets) = (&model.urdf, &model.offsets);
        let text = urdf_rs::write_to_string(urdf).unwrap();
        let again = Robot::from_urdf_str(&text, "rerooted").unwrap();
        // The re-rooted file's tree has g2_grasp as its root (no parent).
        assert!(urdf.joints.iter().all(|j| j.child.link != "g2_grasp"));
        for _ in 0..500 {
            let q = random_q(&robot, &mut rng);
            let orig = robot.link_poses(Gripper::G2, &q);
            let moved = again.link_poses(Gripper::G2, &q);
            for (i, l) in robot.links.iter().enumerate() {
                let j = again.link_index(&l.name).unwrap();
                let (dp, dr) = pose_error(&(orig[i] * offsets[i]), &moved[j]);
                assert!(
                    dp < 1e-9 && dr < 1e-9,
                    "link {} off by {dp} m {dr} rad",
                    l.name
                );
            }
        }
    }
}

#[test]
fn zero_configuration_stands_straight_with_the_design_lengths() {
    for robot in robots() {
        let t = robot.swing_pose(Gripper::G1, &vec![0.0; robot.dof()]);
        assert!((t.translation.vector - Vector3::new(0.0, 0.0, 1.10)).norm() < 1e-12);
        assert!((t.rotation * Vector3::z() + Vector3::z()).norm() < 1e-12);
        assert!((t.rotation * Vector3::x() - Vector3::x()).norm() < 1e-12);
        let d = robot.dims;
        assert!((d.l1 - 0.25).abs() < 1e-12 && (d.l2 - 0.3).abs() < 1e-12);
        assert!((d.l3 - 0.3).abs() < 1e-12 && (d.l4 - 0.25).abs() < 1e-12);
    }
}

#[test]
fn climbot5d_ik_accepts_rounding_off_the_robot_plane_and_every_solution_is_within_1_mm() {
    let robot = Robot::builtin("climbot5d").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut tested = 0;
    while tested < 500 {
        let q = random_q(&robot, &mut rng);
        let near_limit = q
            .iter()
            .zip(&robot.joints)
            .any(|(v, j)| (v - j.lower).min(j.upper - v) < 0.01);
        if singularity_margin(&robot, &q) < 1e-3 || near_limit {
            continue;
        }
        tested += 1;
        let t = robot.swing_pose(Gripper::G1, &q);
        // Shift the target across the robot plane (its normal is ẑ × p), away from the base
        // axis where the plane's angle is well defined.
        let p = t.translation.vector;
        if (p.x * p.x + p.y * p.y).sqrt() < 0.2 {
            tested -= 1;
            continue;
        }
        let m = Vector3::z().cross(&p).normalize();
        let off = |d: f64| Isometry3::from_parts((p + m * d).into(), t.rotation);
        let near = robot.ik_all(Gripper::G1, &off(2e-5));
        assert!(!near.is_empty(), "a 20 µm rounding must stay reachable");
        for s in &near {
            let (dp, _) = pose_error(&robot.swing_pose(Gripper::G1, s), &off(2e-5));
            assert!(dp < 1e-3);
        }
        for d in [5e-3, 5e-2] {
            for s in robot.ik_all(Gripper::G1, &off(d)) {
                let (dp, dr) = pose_error(&robot.swing_pose(Gripper::G1, &s), &off(d));
                assert!(dp < 1e-3 && dr < 5e-3, "accepted {dp} m {dr} rad off");
            }
        }
    }
}

/// `ik_nearest` is the first of the nearest (max-norm) of all IK solutions, bit for bit, for
/// neighbours near and far (it solves the far shoulder branch only when it must), on both
/// robots and both bases; `None` exactly when there is no solution.
#[test]
fn ik_nearest_is_the_nearest_of_all_solutions() {
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    for robot in robots() {
        let dof = robot.dof();
        for base in [Gripper::G1, Gripper::G2] {
            for _ in 0..3000 {
                let q = random_q(&robot, &mut rng);
                let target = robot.swing_pose(base, &q);
                let spread = [0.02, 0.3, 3.0][rng.gen_range(0..3)];
                let near: Vec<f64> = q
                    .iter()
                    .map(|v| v + rng.gen_range(-spread..spread))
                    .collect();
                let all = robot.ik_all(base, &target);
                let mut expected: Option<(f64, &Vec<f64>)> = None;
                for s in &all {
                    let d = s
                        .iter()
                        .zip(&near)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max);
                    if expected.is_none_or(|(e, _)| d < e) {
                        expected = Some((d, s));
                    }
                }
                let got = robot.ik_nearest(base, &target, &near);
                match (expected, got) {
                    (None, None) => {}
                    (Some((_, e)), Some(g)) => assert_eq!(&g[..dof], &e[..], "{q:?} near {near:?}"),
                    (e, g) => panic!("{q:?} near {near:?}: expected {e:?}, got {g:?}"),
                }
            }
        }
    }
}

/// Climbot-5D's reachable grasp angles (`planar_grasp_gammas`) contain the γ of every
/// configuration's swing grasp frame, by FK, for both bases and a base frame anywhere; and
/// `Robot::reaching_gammas_deg` finds it again from the foothold's point and pole axis alone;
/// 10° off it, IK finds nothing.
#[test]
fn climbot5d_reaches_a_foothold_at_its_planar_grasp_angles_and_not_10_degrees_off() {
    let robot = Robot::builtin("climbot5d").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let (mut checked, mut reached, mut off_checked) = (0, 0, 0);
    for _ in 0..500 {
        let base_frame = Isometry3::new(
            Vector3::new(rng.gen_range(-2.0..2.0), rng.gen_range(-2.0..2.0), 1.0),
            Vector3::new(rng.gen_range(-3.0..3.0), rng.gen_range(-3.0..3.0), 0.5),
        );
        for base in [Gripper::G1, Gripper::G2] {
            let q = random_q(&robot, &mut rng);
            let foothold = base_frame * robot.swing_pose(base, &q);
            let p = nalgebra::Point3::from(foothold.translation.vector);
            let n = nalgebra::Unit::new_normalize(foothold.rotation * Vector3::x());
            let gamma = {
                let rest =
                    grasp_rotation(&n, 0.0).inverse() * foothold.rotation.to_rotation_matrix();
                rest.matrix()[(2, 1)].atan2(rest.matrix()[(1, 1)])
            };
            let Some(gammas) = planar_grasp_gammas(&base_frame, &p, &n) else {
                continue;
            };
            checked += 1;
            let nearest = gammas
                .iter()
                .map(|g| angle_diff(*g, gamma))
                .fold(f64::MAX, f64::min);
            assert!(nearest < 1e-6, "γ {gamma} not in {gammas:?} (q = {q:?})");
            // Half a turn off, the other angle, is never the same grasp.
            assert!((angle_diff(gammas[0], gammas[1]) - std::f64::consts::PI).abs() < 1e-9);
            let found = robot.reaching_gammas_deg(base, &base_frame, &foothold);
            if found
                .iter()
                .any(|g| angle_diff(g.to_radians(), gamma) < 1e-6)
            {
                reached += 1;
            }
            // Unless the pole is nearly normal to the robot's plane (every γ keeps z in it),
            // or the foothold is near the base axis (IK's slack of 1 mm then turns the plane).
            let normal = (base_frame.rotation * Vector3::z())
                .cross(&(p - nalgebra::Point3::from(base_frame.translation.vector)));
            if n.dot(&normal.normalize()).abs() < 0.9 && normal.norm() > 0.1 {
                let off = trussclimb::world::grasp_frame(&p, &n, gamma + 10f64.to_radians());
                assert!(robot.ik_all(base, &(base_frame.inverse() * off)).is_empty());
                off_checked += 1;
            }
        }
    }
    assert!(
        checked > 900 && off_checked > 500,
        "{checked} {off_checked}"
    );
    // IK within the joint limits reproduces every FK pose (its own round-trip test).
    assert_eq!(reached, checked);
}
