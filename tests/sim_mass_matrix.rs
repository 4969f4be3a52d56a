//! rapier's multibody dynamics against an independent model: the joint-space inertia M(q) the
//! simulation's multibody assembles (rapier 0.36.1 with the vendored zero-column patch,
//! vendor/README.md) equals Σ m Jvᵀ Jv + Jwᵀ I Jw over the URDF's inertials, with the link
//! jacobians differentiated numerically from the robot module's forward kinematics. Both
//! robots, both base grippers (g2: the re-rooted URDF), random configurations.

use nalgebra::{DMatrix, Isometry3, Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use trussclimb::robot::Robot;
use trussclimb::sim::{SimConfig, Simulation};
use trussclimb::world::Gripper;

mod common;
use common::load;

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
    for (i, link) in robot.links.iter().enumerate() {
        let urdf_link = robot
            .urdf
            .links
            .iter()
            .find(|l| l.name == link.name)
            .unwrap();
        let inertial = &urdf_link.inertial;
        let mass = inertial.mass.value;
        if mass == 0.0 {
            continue;
        }
        let [x, y, z] = inertial.origin.xyz.0;
        let [r, p, yaw] = inertial.origin.rpy.0;
        let com_local = Isometry3::new(Vector3::new(x, y, z), Vector3::zeros())
            * nalgebra::UnitQuaternion::from_euler_angles(r, p, yaw);
        let com = |pose: &Isometry3<f64>| pose * com_local;
        let it = &inertial.inertia;
        let i_local = Matrix3::new(
            it.ixx, it.ixy, it.ixz, it.ixy, it.iyy, it.iyz, it.ixz, it.iyz, it.izz,
        );
        let rot = com(&poses[i]).rotation.to_rotation_matrix();
        let i_world = rot.matrix() * i_local * rot.matrix().transpose();
        let mut jv = DMatrix::<f64>::zeros(3, n);
        let mut jw = DMatrix::<f64>::zeros(3, n);
        for (j, (a, b)) in plus_minus.iter().enumerate() {
            let (ca, cb) = (com(&a[i]), com(&b[i]));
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
                let q: Vec<f64> = robot
                    .joints
                    .iter()
                    .map(|j| rng.gen_range(j.lower..j.upper))
                    .collect();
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
