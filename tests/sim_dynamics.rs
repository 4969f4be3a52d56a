//! rapier's multibody dynamics (0.36.1 with the speed patches of vendor/patches/, described
//! in vendor/README.md) against an independent model built from the URDF's inertials and the
//! robot module's forward kinematics: the joint-space inertia M(q) = Σ m Jvᵀ Jv + Jwᵀ I Jw
//! (jacobians differentiated numerically), and the energy of a free swing under gravity
//! (which also exercises the Coriolis terms). Both robots, both base grippers (g2: the
//! re-rooted URDF). Last, that the URDF's joint friction reaches rapier.

use nalgebra::{DMatrix, Isometry3, Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use trussclimb::robot::Robot;
use trussclimb::sim::{SimConfig, Simulation};
use trussclimb::world::Gripper;

mod common;
use common::{load, random_q};

/// Each massive link: its index in `robot.links`, mass, centre-of-mass frame in the link
/// frame and inertia tensor in that frame, from the URDF.
fn inertials(robot: &Robot) -> Vec<(usize, f64, Isometry3<f64>, Matrix3<f64>)> {
    let mut out = Vec::new();
    for (i, link) in robot.links.iter().enumerate() {
        let urdf_link = robot
            .urdf
            .links
            .iter()
            .find(|l| l.name == link.name)
            .unwrap();
        let inertial = &urdf_link.inertial;
        if inertial.mass.value == 0.0 {
            continue;
        }
        let [x, y, z] = inertial.origin.xyz.0;
        let [r, p, yaw] = inertial.origin.rpy.0;
        let com = Isometry3::new(Vector3::new(x, y, z), Vector3::zeros())
            * nalgebra::UnitQuaternion::from_euler_angles(r, p, yaw);
        let it = &inertial.inertia;
        let tensor = Matrix3::new(
            it.ixx, it.ixy, it.ixz, it.ixy, it.iyy, it.iyz, it.ixz, it.iyz, it.izz,
        );
        out.push((i, inertial.mass.value, com, tensor));
    }
    out
}

/// M(q) from the URDF inertials, in the base grasp frame (M does not depend on the frame).
fn reference_inertia(robot: &Robot, base: Gripper, q: &[f64]) -> DMatrix<f64> {
    let n = q.len();
    let h = 1e-5;
    let poses_at = |dq: &[f64]| robot.link_poses(base, dq);
    // Link poses at q ± h along each joint.
    type Poses = Vec<Isometry3<f64>>;
    let plus_minus: Vec<(Poses, Poses)> = (0..n)
        .map(|j| {
            let (mut a, mut b) = (q.to_vec(), q.to_vec());
            a[j] += h;
            b[j] -= h;
            (poses_at(&a), poses_at(&b))
        })
        .collect();
    let poses = poses_at(q);
    let mut m = DMatrix::<f64>::zeros(n, n);
    for (i, mass, local, tensor) in inertials(robot) {
        let rot = (poses[i] * local).rotation.to_rotation_matrix();
        let i_world = rot.matrix() * tensor * rot.matrix().transpose();
        let mut jv = DMatrix::<f64>::zeros(3, n);
        let mut jw = DMatrix::<f64>::zeros(3, n);
        for (j, (a, b)) in plus_minus.iter().enumerate() {
            let (ca, cb) = (a[i] * local, b[i] * local);
            let v = (ca.translation.vector - cb.translation.vector) / (2.0 * h);
            let w = (ca.rotation * cb.rotation.inverse()).scaled_axis() / (2.0 * h);
            jv.set_column(j, &v);
            jw.set_column(j, &w);
        }
        let iw = DMatrix::from_iterator(3, 3, i_world.iter().copied());
        m += jv.transpose() * &jv * mass + jw.transpose() * iw * &jw;
    }
    m
}

#[test]
fn the_multibody_mass_matrix_equals_the_one_built_from_the_urdf_inertials() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for world_name in ["paper-5d", "paper-6d"] {
        let (world, robot) = load(world_name);
        let robot_name = &robot.name;
        for base in [Gripper::G1, Gripper::G2] {
            let mut sim = Simulation::new(&robot, &world, base, 0, &SimConfig::default()).unwrap();
            let mut worst: f64 = 0.0;
            for _ in 0..50 {
                let q = random_q(&robot, &mut rng);
                sim.set_configuration(&q).unwrap();
                // One step, so rapier has the bodies' world mass properties; then compare at
                // the configuration it holds.
                sim.step(&q, &vec![0.0; q.len()]).unwrap();
                let q = sim.joint_positions();
                let simulated = sim.joint_space_inertia().unwrap();
                let reference = reference_inertia(&robot, base, &q);
                let err = (&simulated - &reference).norm() / reference.norm();
                assert!(
                    err < 1e-4,
                    "{robot_name} {base:?} q={q:?}: relative error {err:.2e}\nrapier {simulated}\nreference {reference}"
                );
                worst = worst.max(err);
            }
            println!("{robot_name} {base:?}: worst relative error of M(q) {worst:.2e} over 50 q");
        }
    }
}

/// Kinetic plus potential energy of the robot at (q, q̇) on a base placed at `frame`.
fn energy(robot: &Robot, base: Gripper, frame: &Isometry3<f64>, q: &[f64], qd: &[f64]) -> f64 {
    let qd = nalgebra::DVector::from_column_slice(qd);
    let kinetic = 0.5 * (qd.transpose() * reference_inertia(robot, base, q) * &qd)[(0, 0)];
    let poses = robot.link_poses(base, q);
    let potential: f64 = inertials(robot)
        .iter()
        .map(|(i, mass, local, _)| mass * 9.81 * (frame * poses[*i] * local).translation.z)
        .sum();
    kinetic + potential
}

/// A horizontal pole held at foothold 0, for the arm to swing from.
fn swing_world() -> trussclimb::world::World {
    trussclimb::world::World::from_str(common::SWING_WORLD, "swing.toml", std::path::Path::new("."))
        .unwrap()
}

/// The arm sticking out sideways from the swing world's pole: the simulation and its start.
fn start_swing(
    robot: &Robot,
    world: &trussclimb::world::World,
    base: Gripper,
    cfg: &SimConfig,
) -> (Simulation, Vec<f64>) {
    let mut sim = Simulation::new(robot, world, base, 0, cfg).unwrap();
    let q0: Vec<f64> = (0..robot.dof())
        .map(|j| if j == 0 { 0.3 } else { 0.2 })
        .collect();
    sim.set_configuration(&q0).unwrap();
    (sim, q0)
}

#[test]
fn a_free_swing_under_gravity_loses_its_energy_only_to_the_urdf_joint_damping() {
    // A horizontal pole held with the arm sticking out sideways; motors off (their torque
    // bound scaled to nothing): the arm falls and swings, and its energy goes only into the
    // URDF's joint damping, Σ d q̇² dt.
    let world = swing_world();
    let frame = world.footholds[0].frame;
    // Per robot and base: the balance's worst error at dt = 1 ms and at 0.25 ms.
    let mut off: Vec<(String, f64, f64)> = Vec::new();
    for dt in [1e-3, 2.5e-4] {
        let cfg = SimConfig {
            effort_scale: 1e-12,
            dt,
            ..SimConfig::default()
        };
        for name in ["climbot5d", "climbot6d"] {
            let robot = Robot::builtin(name).unwrap();
            let damping: Vec<f64> = robot
                .joints
                .iter()
                .map(|j| {
                    let joint = robot.urdf.joints.iter().find(|u| u.name == j.name).unwrap();
                    joint.dynamics.as_ref().map_or(0.0, |d| d.damping)
                })
                .collect();
            for base in [Gripper::G1, Gripper::G2] {
                let (mut sim, q0) = start_swing(&robot, &world, base, &cfg);
                let zero = vec![0.0; q0.len()];
                let e0 = energy(&robot, base, &frame, &q0, &zero);
                let (mut dissipated, mut worst, mut most_kinetic) = (0.0, 0.0f64, 0.0f64);
                for _ in 0..(0.4 / dt).round() as usize {
                    let q = sim.joint_positions();
                    sim.step(&q, &zero).unwrap();
                    assert!(
                        sim.contacts_this_step().is_empty(),
                        "{name} {base:?}: a contact"
                    );
                    let (q, qd) = (sim.joint_positions(), sim.joint_velocities());
                    dissipated += qd.iter().zip(&damping).map(|(v, d)| d * v * v).sum::<f64>() * dt;
                    let e = energy(&robot, base, &frame, &q, &qd);
                    worst = worst.max((e + dissipated - e0).abs());
                    most_kinetic = most_kinetic.max(e - energy(&robot, base, &frame, &q, &zero));
                }
                println!(
                    "dt {dt}: {name} {base:?}: kinetic energy up to {most_kinetic:.2} J, {dissipated:.3} J into damping, balance off by up to {worst:.2e} J"
                );
                assert!(most_kinetic > 1.0, "{name} {base:?}: the arm did not swing");
                assert!(
                    dissipated > 0.05 * most_kinetic,
                    "{name} {base:?}: no damping?"
                );
                let case = format!("{name} {base:?}");
                match off.iter_mut().find(|(c, ..)| *c == case) {
                    Some(entry) => entry.2 = worst,
                    None => {
                        assert!(
                            worst < 0.02 * most_kinetic,
                            "{case}: energy off by {worst} J"
                        );
                        off.push((case, worst, f64::NAN));
                    }
                }
            }
        }
    }
    // What is left is the integrator's first-order error: a quarter of the step, about a
    // quarter of the error (a wrong force would not shrink).
    for (case, coarse, fine) in off {
        assert!(
            fine < 0.4 * coarse,
            "{case}: {coarse} J at 1 ms, {fine} J at 0.25 ms"
        );
    }
}

#[test]
fn urdf_joint_friction_holds_the_arm_that_gravity_would_swing() {
    // The free swing above (Climbot-5D, base g1), with the URDF's `<dynamics friction>` set
    // on every joint. rapier's dry friction is a velocity constraint solved with the others,
    // so far above the gravity torque a joint still creeps (in 0.2 s: 0.55 rad
    // without friction, 0.21 rad at 5 N·m, 0.025 rad at 1000 N·m; 0.0068 rad with 4 solver
    // iterations, 0.0017 with 16).
    let world = swing_world();
    let cfg = SimConfig {
        effort_scale: 1e-12,
        ..SimConfig::default()
    };
    let urdf = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/climbot5d.urdf"))
        .unwrap();
    let mut moved = Vec::new();
    for friction in ["0", "5", "1000"] {
        let text = urdf.replace("friction=\"0\"", &format!("friction=\"{friction}\""));
        assert!(friction == "0" || text != urdf, "the edit applies");
        let robot = Robot::from_urdf_str(&text, "climbot5d").unwrap();
        let (mut sim, q0) = start_swing(&robot, &world, Gripper::G1, &cfg);
        let zero = vec![0.0; q0.len()];
        for _ in 0..200 {
            let q = sim.joint_positions();
            sim.step(&q, &zero).unwrap();
        }
        let q = sim.joint_positions();
        let dq = q
            .iter()
            .zip(&q0)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        println!("friction {friction} N·m: largest joint motion in 0.2 s {dq:.2e} rad");
        moved.push(dq);
    }
    assert!(moved[0] > 0.1, "without friction the arm swings: {moved:?}");
    assert!(
        moved[1] > 1e-3 && moved[1] < 0.9 * moved[0],
        "a small friction slows it: {moved:?}"
    );
    assert!(
        moved[2] < 0.1 * moved[0],
        "a large friction all but holds it: {moved:?}"
    );
}
