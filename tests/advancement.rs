//! Conservative advancement (`collision::advance`) against brute force: where it proves a
//! joint polyline free, dense sampling of that polyline never finds a configuration whose
//! capsule model touches (clearance < 0), on random polylines through the paper worlds.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use trussclimb::collision::Checker;
use trussclimb::collision::advance::Advancement;
use trussclimb::collision::validity::ValidityChecker;
use trussclimb::robot::{MAX_DOF, Robot};
use trussclimb::world::World;

/// A random configuration within the joint limits.
fn random_q(robot: &Robot, rng: &mut impl Rng) -> [f64; MAX_DOF] {
    let mut q = [0.0; MAX_DOF];
    for (x, j) in q.iter_mut().zip(&robot.joints) {
        *x = rng.gen_range(j.lower..j.upper);
    }
    q
}

/// `q` moved by up to `reach` rad per joint, within the limits.
fn near(robot: &Robot, q: &[f64; MAX_DOF], reach: f64, rng: &mut impl Rng) -> [f64; MAX_DOF] {
    let mut out = *q;
    for (x, j) in out.iter_mut().zip(&robot.joints) {
        *x = (*x + rng.gen_range(-reach..reach)).clamp(j.lower, j.upper);
    }
    out
}

/// The smallest clearance (margin not subtracted) at points of `path` at most `step` metres
/// of robot motion apart (by the joints' sweep radii).
fn sampled_min_clearance(
    robot: &Robot,
    checker: &mut Checker,
    radii: &[f64; MAX_DOF],
    path: &[[f64; MAX_DOF]],
    step: f64,
) -> f64 {
    let dof = robot.dof();
    let mut lowest = f64::INFINITY;
    for w in path.windows(2) {
        let sweep: f64 = (0..dof).map(|j| (w[1][j] - w[0][j]).abs() * radii[j]).sum();
        let n = (sweep / step).ceil().max(1.0) as usize;
        for i in 0..=n {
            let f = i as f64 / n as f64;
            let q: Vec<f64> = (0..dof)
                .map(|j| w[0][j] + (w[1][j] - w[0][j]) * f)
                .collect();
            lowest = lowest.min(checker.clearance(robot, &q).0);
        }
    }
    lowest
}

/// Whether some point of the segment `path` (at most `step` metres of robot motion apart)
/// has clearance < 0.
fn touches(
    robot: &Robot,
    checker: &mut Checker,
    radii: &[f64; MAX_DOF],
    path: &[[f64; MAX_DOF]; 2],
    step: f64,
) -> bool {
    let dof = robot.dof();
    let [a, b] = path;
    let sweep: f64 = (0..dof).map(|j| (b[j] - a[j]).abs() * radii[j]).sum();
    let n = (sweep / step).ceil().max(1.0) as usize;
    (0..=n).any(|i| {
        let f = i as f64 / n as f64;
        let q: Vec<f64> = (0..dof).map(|j| a[j] + (b[j] - a[j]) * f).collect();
        checker.clearance(robot, &q).0 < 0.0
    })
}

#[test]
fn a_polyline_proven_free_never_touches_at_dense_samples() {
    for (world, robot) in [("paper-5d", "climbot5d"), ("paper-6d", "climbot6d")] {
        let w = World::load(world).unwrap();
        let r = Robot::builtin(robot).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut proven, mut refused) = (0, 0);
        for s in &w.steps {
            let checker = Checker::new(&r, &w, s.base_gripper, s.base, 0.005);
            let mut reference = checker.clone();
            let mut v = ValidityChecker::new(&r, checker);
            let mut advance = Advancement::new(&r, s.base_gripper);
            let radii = r.joint_sweep_radii(s.base_gripper);
            let mut cases = 0;
            while cases < 60 {
                let start = random_q(&r, &mut rng);
                if !v.free(&start[..r.dof()]) {
                    continue;
                }
                cases += 1;
                // One to three segments, short and long: strides from a few millimetres
                // near the poles to the whole segment in open space.
                let reach = [0.03, 0.15, 0.5][cases % 3];
                let mut path = vec![start];
                for _ in 0..1 + cases % 3 {
                    let last = *path.last().unwrap();
                    path.push(near(&r, &last, reach, &mut rng));
                }
                match advance.prove(&mut v, &path, 0.01) {
                    Ok(()) => {
                        proven += 1;
                        let lowest = sampled_min_clearance(&r, &mut reference, &radii, &path, 1e-3);
                        assert!(
                            lowest >= 0.0,
                            "{world} {}: proven free, yet clearance {lowest} on {path:?}",
                            s.id
                        );
                    }
                    Err(segment) => {
                        refused += 1;
                        assert!(segment < path.len() - 1, "{world}: segment {segment}");
                    }
                }
            }
        }
        // Both verdicts occur often enough for the test to mean something.
        assert!(
            proven >= 100 && refused >= 30,
            "{world}: {proven} proven, {refused} refused"
        );
    }
}

/// A polyline whose dense samples touch a pole is never proven free: the straight joint
/// segment between random free configurations up to 1 rad apart per joint that touches.
#[test]
fn a_touching_polyline_is_refused() {
    let w = World::load("paper-5d").unwrap();
    let r = Robot::builtin("climbot5d").unwrap();
    let s = &w.steps[0];
    let checker = Checker::new(&r, &w, s.base_gripper, s.base, 0.005);
    let mut reference = checker.clone();
    let mut v = ValidityChecker::new(&r, checker);
    let mut advance = Advancement::new(&r, s.base_gripper);
    let radii = r.joint_sweep_radii(s.base_gripper);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut touching = 0;
    while touching < 20 {
        let a = random_q(&r, &mut rng);
        let b = near(&r, &a, 1.0, &mut rng);
        if !v.free(&a[..r.dof()]) || !v.free(&b[..r.dof()]) {
            continue;
        }
        let path = [a, b];
        if !touches(&r, &mut reference, &radii, &path, 2e-3) {
            continue;
        }
        touching += 1;
        assert!(advance.prove(&mut v, &path, 0.01).is_err(), "{path:?}");
    }
}
