//! Generated trusses, run as a user runs them: random worlds written as TOML, filtered by
//! `trussclimb check`, then planned and simulated by `trussclimb verify --json`.
//!
//! Each world is built around one random step: a base pole through a random grasp frame,
//! a `from` and a `to` pole (a square beam, grasped face-on) through the swinging gripper's
//! grasp frames at two random configurations (so both footholds are reachable), and random obstacle poles (cylinders
//! and rolled square beams) placed across the space between the two footholds. Nothing is
//! tuned to the shipped worlds. A world whose footholds `check` finds colliding is redrawn.
//!
//! What must hold: no command panics or mis-reports bad input; every verified plan passes
//! physics (zero contacts, zero UNSAFE planner/physics disagreements, target reached); and
//! the planner finds a plan for nearly every feasible step.
//!
//! A second generator builds regular lattice trusses (towers, bridges and roof sections of
//! 0.45–0.75 m cells with braced faces, members meeting at the nodes) and picks a step on
//! them as a user would: footholds on the members that the robot reaches by IK.
//!
//! `GENERATED_TRUSSES=30 GENERATED_TRUSSES_DIR=/tmp/gen cargo test --release --test
//! generated_trusses -- --nocapture` runs a larger sweep and keeps its worlds;
//! `GENERATED_TRUSSES_SEED=N` draws other worlds than CI's (N = 0, the default).

use std::path::Path;
use std::process::Command;

use nalgebra::{Isometry3, Point3, Rotation3, Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use trussclimb::collision::{Checker, DEFAULT_MARGIN};
use trussclimb::robot::{Robot, planar_grasp_gammas};
use trussclimb::world::{Gripper, World, grasp_rotation};

/// Worlds per robot and base gripper in CI (`GENERATED_TRUSSES` overrides it).
const WORLDS: usize = 8;

fn unit(rng: &mut ChaCha8Rng) -> Unit<Vector3<f64>> {
    loop {
        let v = Vector3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        );
        if (0.1..1.0).contains(&v.norm()) {
            return Unit::new_normalize(v);
        }
    }
}

/// γ with `grasp_rotation(x axis of r, γ)` = r (eq. 3): the rest of r about its x axis.
fn gamma_of(r: &Rotation3<f64>) -> f64 {
    let n = Unit::new_normalize(r * Vector3::x());
    let rest = grasp_rotation(&n, 0.0).inverse() * r;
    let m = rest.matrix();
    m[(2, 1)].atan2(m[(1, 1)])
}

fn v3(p: &Vector3<f64>) -> String {
    format!("[{:.12}, {:.12}, {:.12}]", p.x, p.y, p.z)
}

/// A 1.6 m pole centred on the grasp frame's origin along its x axis (the foothold is at
/// t = 0.8): a 60 mm cylinder, or a 60 mm square beam rolled so that the gripper grasps it
/// face-on (roll = γ mod 90°, docs/world-format.md).
fn foothold_pole(out: &mut String, id: &str, frame: &Isometry3<f64>, square: bool) {
    let n = frame.rotation * Vector3::x();
    let p0 = frame.translation.vector - n * 0.8;
    let shape = if square {
        let roll = gamma_of(&frame.rotation.to_rotation_matrix())
            .to_degrees()
            .rem_euclid(90.0);
        format!("shape = \"square\"\nroll_deg = {roll:.12}")
    } else {
        "shape = \"cylinder\"".to_string()
    };
    out.push_str(&format!(
        "[[poles]]\nid = \"{id}\"\n{shape}\np0 = {}\ndir = {}\nlength = 1.6\nsize = 0.06\n\n",
        v3(&p0),
        v3(&n)
    ));
}

fn foothold(out: &mut String, id: &str, pole: &str, frame: &Isometry3<f64>) {
    out.push_str(&format!(
        "[[footholds]]\nid = \"{id}\"\npole = \"{pole}\"\nt = 0.8\ngamma_deg = {:.12}\n\n",
        gamma_of(&frame.rotation.to_rotation_matrix()).to_degrees()
    ));
}

fn random_q(robot: &Robot, rng: &mut ChaCha8Rng) -> Vec<f64> {
    robot
        .joints
        .iter()
        .map(|j| rng.gen_range(j.lower.max(-3.0)..j.upper.min(3.0)))
        .collect()
}

/// Obstacle poles (ids `{prefix}0`, …) across the region a swing gripper sweeps from `from`
/// to `to` about a base at `base`: through a point between the two footholds (pulled towards
/// the base), in a random direction; cylinders and rolled square beams of 30–80 mm.
fn obstacles(
    out: &mut String,
    rng: &mut ChaCha8Rng,
    base_frame: &Isometry3<f64>,
    from: &Isometry3<f64>,
    to: &Isometry3<f64>,
    prefix: &str,
    count: std::ops::RangeInclusive<usize>,
) {
    for k in 0..rng.gen_range(count) {
        let s: f64 = rng.gen_range(0.2..0.8);
        let mid = from.translation.vector * s + to.translation.vector * (1.0 - s);
        let toward_base = base_frame.translation.vector - mid;
        let c = mid + toward_base * rng.gen_range(0.0..0.5) + unit(rng).into_inner() * 0.1;
        let dir = unit(rng);
        let length: f64 = rng.gen_range(0.8..2.5);
        let p0 = c - dir.into_inner() * (length / 2.0);
        if rng.gen_bool(0.5) {
            out.push_str(&format!(
                "[[poles]]\nid = \"{prefix}{k}\"\nshape = \"cylinder\"\np0 = {}\ndir = {}\nlength = {length:.6}\nsize = {:.4}\n\n",
                v3(&p0),
                v3(&dir),
                rng.gen_range(0.03..0.08)
            ));
        } else {
            out.push_str(&format!(
                "[[poles]]\nid = \"{prefix}{k}\"\nshape = \"square\"\np0 = {}\ndir = {}\nlength = {length:.6}\nsize = {:.4}\nroll_deg = {:.3}\n\n",
                v3(&p0),
                v3(&dir),
                rng.gen_range(0.03..0.08),
                rng.gen_range(0.0..90.0)
            ));
        }
    }
}

/// One random world with one step `S` (TOML text).
fn world_text(robot_name: &str, robot: &Robot, base: Gripper, rng: &mut ChaCha8Rng) -> String {
    let n_b = unit(rng);
    let p_b = Point3::new(
        rng.gen_range(-2.0..2.0),
        rng.gen_range(-2.0..2.0),
        rng.gen_range(0.0..2.0),
    );
    let base_frame = trussclimb::world::grasp_frame(&p_b, &n_b, rng.gen_range(-3.1..3.1));
    let from = base_frame * robot.swing_pose(base, &random_q(robot, rng));
    let to = base_frame * robot.swing_pose(base, &random_q(robot, rng));
    let mut out = format!("name = \"generated\"\nrobot = \"{}\"\n\n", robot_name);
    foothold_pole(&mut out, "BASE", &base_frame, false);
    foothold_pole(&mut out, "FROM", &from, false);
    foothold_pole(&mut out, "TO", &to, true);
    obstacles(&mut out, rng, &base_frame, &from, &to, "O", 1..=4);
    foothold(&mut out, "F0", "BASE", &base_frame);
    foothold(&mut out, "F1", "FROM", &from);
    foothold(&mut out, "F2", "TO", &to);
    out.push_str(&format!(
        "[[steps]]\nid = \"S\"\nbase = \"F0\"\nfrom = \"F1\"\nto = \"F2\"\nbase_gripper = \"{}\"\n",
        base.name()
    ));
    out
}

/// A random climb of `n` steps with alternating grippers (g1 first) and its world: F1 is a
/// random frame, F0 = F1 · swing(g1, q0), and F(k+1) = F(k) · swing(base k, q_k), so step k
/// (base F(k), from F(k−1), to F(k+1)) starts in the configuration the previous one ended in.
/// `None` when some q_k collides in a step it belongs to (the climb's starts are fixed, so
/// `check`'s any-branch test would not catch it).
fn climb_text(robot_name: &str, robot: &Robot, n: usize, rng: &mut ChaCha8Rng) -> Option<String> {
    let p1 = Point3::new(
        rng.gen_range(-2.0..2.0),
        rng.gen_range(-2.0..2.0),
        rng.gen_range(0.0..2.0),
    );
    let f1 = trussclimb::world::grasp_frame(&p1, &unit(rng), rng.gen_range(-3.1..3.1));
    let base_of = climb_base;
    // Configurations free of self-contact and of their own base pole (drawn again until so).
    let alone = |base: Gripper| {
        let text = format!(
            "name = \"alone\"\nrobot = \"{robot_name}\"\n\n[[poles]]\nid = \"P\"\nshape = \"cylinder\"\n\
             p0 = [-0.8, 0, 0]\ndir = [1, 0, 0]\nlength = 1.6\nsize = 0.06\n\n\
             [[footholds]]\nid = \"F\"\npole = \"P\"\nt = 0.8\ngamma_deg = 0\n"
        );
        let world = World::from_str(&text, "alone", Path::new(".")).unwrap();
        Checker::new(robot, &world, base, 0, DEFAULT_MARGIN)
    };
    let mut checkers = [alone(Gripper::G1), alone(Gripper::G2)];
    let qs: Vec<Vec<f64>> = (0..=n)
        .map(|k| {
            let c = &mut checkers[(base_of(k.max(1)) == Gripper::G2) as usize];
            loop {
                let q = random_q(robot, rng);
                if !c.in_collision(robot, &q) {
                    return q;
                }
            }
        })
        .collect();
    let mut frames = vec![f1 * robot.swing_pose(Gripper::G1, &qs[0]), f1];
    for k in 1..=n {
        let next = frames[k] * robot.swing_pose(base_of(k), &qs[k]);
        frames.push(next);
    }
    let mut out = format!("name = \"generated-climb\"\nrobot = \"{robot_name}\"\n\n");
    for (k, f) in frames.iter().enumerate() {
        foothold_pole(&mut out, &format!("P{k}"), f, k % 2 == 1);
    }
    for k in 1..=n {
        obstacles(
            &mut out,
            rng,
            &frames[k],
            &frames[k - 1],
            &frames[k + 1],
            &format!("O{k}_"),
            0..=1,
        );
    }
    for (k, f) in frames.iter().enumerate() {
        foothold(&mut out, &format!("F{k}"), &format!("P{k}"), f);
    }
    out.push_str(&climb_steps_text(n));
    let world = World::from_str(&out, "generated", Path::new(".")).unwrap();
    for (k, step) in world.steps.iter().enumerate() {
        let mut c = Checker::new(robot, &world, step.base_gripper, step.base, DEFAULT_MARGIN);
        if c.in_collision(robot, &qs[k]) || c.in_collision(robot, &qs[k + 1]) {
            return None;
        }
    }
    Some(out)
}

/// The base gripper of step k (1-based) of a climb that starts with g1.
fn climb_base(k: usize) -> Gripper {
    if k % 2 == 1 { Gripper::G1 } else { Gripper::G2 }
}

/// Steps `C-1..C-n` (step k: base F(k), from F(k−1), to F(k+1), grippers alternating from
/// g1) and the climb `C` of them all.
fn climb_steps_text(n: usize) -> String {
    let mut out = String::new();
    let mut steps = Vec::new();
    for k in 1..=n {
        out.push_str(&format!(
            "[[steps]]\nid = \"C-{k}\"\nbase = \"F{k}\"\nfrom = \"F{}\"\nto = \"F{}\"\nbase_gripper = \"{}\"\n\n",
            k - 1,
            k + 1,
            climb_base(k).name()
        ));
        steps.push(format!("[\"F{k}\", \"F{}\", \"F{}\"]", k - 1, k + 1));
    }
    out.push_str(&format!(
        "[[climbs]]\nid = \"C\"\nbase_gripper = \"g1\"\nsteps = [{}]\n",
        steps.join(", ")
    ));
    out
}

fn run(args: &[&str], world: &Path) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .args(args)
        .arg(world)
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[derive(Default, Debug)]
struct Tally {
    redrawn: usize,
    verified: usize,
    passed: usize,
    no_plan: usize,
}

/// A number from the environment variable `name`, or `default` when it is unset or malformed.
fn env_number<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Offset of every world generator's seed (`GENERATED_TRUSSES_SEED`; 0 in CI).
fn seed_offset() -> u64 {
    env_number("GENERATED_TRUSSES_SEED", 0u64).wrapping_mul(1000)
}

/// Worlds per robot (and base) from `GENERATED_TRUSSES`, and the directory for them:
/// `GENERATED_TRUSSES_DIR` keeps the worlds (and recordings) there to look at, else a
/// temporary one (kept alive by the returned guard).
fn settings() -> (usize, tempfile::TempDir, std::path::PathBuf) {
    let count = env_number("GENERATED_TRUSSES", WORLDS);
    let tmp = tempfile::tempdir().unwrap();
    let dir =
        std::env::var_os("GENERATED_TRUSSES_DIR").map_or(tmp.path().to_path_buf(), Into::into);
    std::fs::create_dir_all(&dir).unwrap();
    (count, tmp, dir)
}

/// `trussclimb check --json`: whether every footing is feasible (exit 0) or some end collides
/// or is out of reach (exit 1, to be redrawn); anything else fails the test.
fn feasible(path: &Path) -> bool {
    let (code, stdout, stderr) = run(&["check", "--json"], path);
    let doc: serde_json::Value = serde_json::from_str(&stdout)
        .unwrap_or_else(|e| panic!("check --json of {}: {e}\n{stderr}", path.display()));
    match code {
        Some(0) => {
            assert_eq!(doc["ok"], true);
            true
        }
        Some(1) => {
            assert_eq!(doc["ok"], false, "{}", path.display());
            false
        }
        other => panic!("check exited {other:?} on {}:\n{stderr}", path.display()),
    }
}

/// `trussclimb verify --json` (plus `extra`) on a feasible world, counted into `tally`: a
/// failure is allowed only as "no plan found", never a physics failure.
fn verify_into(tally: &mut Tally, path: &Path, extra: &[&str]) {
    tally.verified += 1;
    let mcap = path.with_extension("mcap");
    let mut args = vec!["verify", "--json", "--record", mcap.to_str().unwrap()];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = run(&args, path);
    let doc: serde_json::Value = serde_json::from_str(&stdout)
        .unwrap_or_else(|e| panic!("verify --json of {}: {e}\n{stderr}", path.display()));
    match code {
        Some(0) => {
            assert_eq!(doc["pass"], true);
            tally.passed += 1;
        }
        Some(1) => {
            let error = doc["error"].as_str().unwrap_or_default();
            assert!(
                error.contains("no path found"),
                "{} failed in physics:\n{stdout}\n{}",
                path.display(),
                std::fs::read_to_string(path).unwrap()
            );
            tally.no_plan += 1;
            println!("{}: {error}", path.display());
        }
        other => panic!("verify exited {other:?} on {}:\n{stderr}", path.display()),
    }
}

/// One random world for a robot and base gripper (TOML text), or `None` to draw again.
type Generator = fn(&str, &Robot, Gripper, &mut ChaCha8Rng) -> Option<String>;

/// `worlds` feasible worlds of `generate` per robot and base gripper (files `{robot}-{kind}
/// {base}-{n}.toml`), each verified; returns (verified, passed) over all four sweeps.
fn sweep_all(kind: &str, seed: u64, generate: Generator) -> (usize, usize) {
    let (worlds, _tmp, dir) = settings();
    let (mut verified, mut passed) = (0, 0);
    for robot_name in ["climbot5d", "climbot6d"] {
        let robot = Robot::builtin(robot_name).unwrap();
        for base in [Gripper::G1, Gripper::G2] {
            let seed = seed + 10 * robot.dof() as u64 + (base == Gripper::G2) as u64;
            let mut rng = ChaCha8Rng::seed_from_u64(seed + seed_offset());
            let mut tally = Tally::default();
            let mut drawn = 0;
            while tally.verified < worlds {
                drawn += 1;
                assert!(drawn < 200 * worlds, "too few feasible worlds: {tally:?}");
                let Some(text) = generate(robot_name, &robot, base, &mut rng) else {
                    tally.redrawn += 1;
                    continue;
                };
                let path = dir.join(format!("{robot_name}-{kind}{}-{drawn}.toml", base.name()));
                std::fs::write(&path, text).unwrap();
                if !feasible(&path) {
                    tally.redrawn += 1;
                    continue;
                }
                verify_into(&mut tally, &path, &[]);
            }
            let label = kind.trim_end_matches('-');
            println!("{robot_name} {label} base {}: {tally:?}", base.name());
            verified += tally.verified;
            passed += tally.passed;
        }
    }
    (verified, passed)
}

#[test]
fn generated_trusses_plan_and_pass_physics() {
    let (verified, passed) = sweep_all("", 0, |name, robot, base, rng| {
        Some(world_text(name, robot, base, rng))
    });
    // The steps that do not plan hit the iteration or node limit in both spaces; the
    // threshold leaves room for a seed where more of them do.
    assert!(
        passed * 100 >= verified * 85,
        "only {passed} of {verified} feasible generated steps planned"
    );
}

/// A random climb of n steps for a robot (TOML text), or `None` to draw again.
type ClimbGenerator = fn(&str, &Robot, usize, &mut ChaCha8Rng) -> Option<String>;

/// `GENERATED_TRUSSES` feasible three-step climbs of `generate` per robot (files
/// `{robot}-{kind}-{n}.toml`), each planned and simulated as one physics run (`verify
/// --climb`): base switches with re-rooting on generic geometry. At least `min_percent` of
/// them must plan.
fn climb_sweep(kind: &str, seed: u64, generate: ClimbGenerator, min_percent: usize) {
    let (climbs, _tmp, dir) = settings();
    for robot_name in ["climbot5d", "climbot6d"] {
        let robot = Robot::builtin(robot_name).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed + robot.dof() as u64 + seed_offset());
        let mut tally = Tally::default();
        let (mut drawn, mut undrawn) = (0, 0);
        while tally.verified < climbs {
            drawn += 1;
            assert!(drawn < 500 * climbs, "too few feasible climbs: {tally:?}");
            let Some(text) = generate(robot_name, &robot, 3, &mut rng) else {
                tally.redrawn += 1;
                undrawn += 1;
                continue;
            };
            let path = dir.join(format!("{robot_name}-{kind}-{drawn}.toml"));
            std::fs::write(&path, &text).unwrap();
            if !feasible(&path) {
                tally.redrawn += 1;
                continue;
            }
            verify_into(&mut tally, &path, &["--climb", "C"]);
        }
        println!("{robot_name} {kind}s: {tally:?} ({undrawn} redrawn before `check`)");
        assert!(
            tally.passed * 100 >= tally.verified * min_percent,
            "only {} of {} feasible generated {kind}s planned",
            tally.passed,
            tally.verified
        );
    }
}

/// Climbs on random poles (`climb_text`; redrawn where a chained configuration collides).
#[test]
fn generated_climbs_plan_and_pass_physics() {
    climb_sweep("climb", 100, climb_text, 75);
}

/// Climbs through lattice trusses (`lattice_climb_text`), as a user would chain footholds on
/// a tower or a bridge. Most of them plan, and every one planned passes physics.
#[test]
fn generated_lattice_climbs_plan_and_pass_physics() {
    climb_sweep("lattice-climb", 600, lattice_climb_text, 60);
}

/// The clearance to the members (m) that a user leaves the robot at a lattice foothold: none
/// pressed against a neighbouring member.
const ROOM: f64 = 0.02;

/// One member of a lattice truss.
struct Member {
    p0: Vector3<f64>,
    dir: Unit<Vector3<f64>>,
    length: f64,
    /// Roll of a square beam (degrees); `None` for a cylinder.
    roll_deg: Option<f64>,
}

/// A regular lattice truss (a tower, bridge or roof section): `dims` cells of side `a` with
/// columns, rungs and chords along the three axes and one zig-zag brace per outer panel,
/// turned and shifted at random. Members meet at the nodes as welded tubes do.
fn lattice(rng: &mut ChaCha8Rng) -> (Vec<Member>, f64) {
    let a: f64 = rng.gen_range(0.45..0.75);
    let dims = [[1, 1, 3], [3, 1, 1], [2, 1, 2], [2, 2, 1]][rng.gen_range(0..4)];
    let size: f64 = rng.gen_range(0.04..0.07);
    let square_rungs = rng.gen_bool(0.5);
    let turn = Rotation3::from_scaled_axis(unit(rng).into_inner() * rng.gen_range(0.0..3.1));
    let shift = Vector3::new(
        rng.gen_range(-0.5..0.5),
        rng.gen_range(-0.5..0.5),
        rng.gen_range(-0.5..0.5),
    );
    let place =
        |n: [i32; 3]| turn * (Vector3::new(n[0] as f64, n[1] as f64, n[2] as f64) * a) + shift;
    let inside = |n: [i32; 3]| (0..3).all(|k| (0..=dims[k]).contains(&n[k]));
    let add = |n: [i32; 3], d: [i32; 3]| [n[0] + d[0], n[1] + d[1], n[2] + d[2]];
    let mut members = Vec::new();
    let mut push = |from: [i32; 3], to: [i32; 3], square: bool, rng: &mut ChaCha8Rng| {
        let (p, q) = (place(from), place(to));
        members.push(Member {
            p0: p,
            dir: Unit::new_normalize(q - p),
            length: (q - p).norm(),
            roll_deg: square.then(|| [0.0, 15.0, 30.0, 45.0][rng.gen_range(0..4)]),
        });
    };
    let axes = [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
    for i in 0..=dims[0] {
        for j in 0..=dims[1] {
            for k in 0..=dims[2] {
                let n = [i, j, k];
                for (w, d) in axes.iter().enumerate() {
                    if inside(add(n, *d)) {
                        push(n, add(n, *d), square_rungs && w != 2, rng);
                    }
                }
                // A brace across each outer panel with corner n, zig-zag.
                for w in 0..3 {
                    let (u, v) = (axes[(w + 1) % 3], axes[(w + 2) % 3]);
                    let far = add(add(n, u), v);
                    if !inside(far) || (n[w] != 0 && n[w] != dims[w]) {
                        continue;
                    }
                    if (i + j + k) % 2 == 0 {
                        push(n, far, false, rng);
                    } else {
                        push(add(n, u), add(n, v), false, rng);
                    }
                }
            }
        }
    }
    (members, size)
}

/// A foothold on a lattice member: (member, t, γ, flip).
type Grip = (usize, f64, f64, bool);

fn grip_frame(members: &[Member], &(m, t, gamma, flip): &Grip) -> Isometry3<f64> {
    let p = &members[m];
    let n = if flip { -p.dir } else { p.dir };
    trussclimb::world::grasp_frame(&Point3::from(p.p0 + p.dir.into_inner() * t), &n, gamma)
}

/// A random grip a user could hold with the base gripper: any member away from its ends,
/// face-on on a square beam.
fn random_grip(members: &[Member], rng: &mut ChaCha8Rng) -> Grip {
    let m = rng.gen_range(0..members.len());
    let gammas = grip_gammas(&members[m], rng);
    (
        m,
        rng.gen_range(0.1..members[m].length - 0.1),
        gammas[rng.gen_range(0..gammas.len())],
        rng.gen_bool(0.5),
    )
}

/// The grasp angles a user would try on a member: face-on on a square beam, every 15° (with
/// a random offset) on a cylinder.
fn grip_gammas(m: &Member, rng: &mut ChaCha8Rng) -> Vec<f64> {
    match m.roll_deg {
        Some(r) => (0..4).map(|k| (r + 90.0 * k as f64).to_radians()).collect(),
        None => (0..24)
            .map(|k| (15.0 * k as f64).to_radians() + rng.gen_range(0.0..0.26))
            .collect(),
    }
}

/// Every grip 0.2–0.8 m from the base grip (every 5 cm along each member) that the swinging
/// gripper reaches by IK, free of collision (as `check` judges it), with the base held by
/// `base`: with the γ of [`grip_gammas`] for Climbot-6D; for Climbot-5D, whose two grasp
/// axes must lie in one plane with the base axis, the γ of that plane (where face-on on a
/// square beam).
fn reachable_grips(
    members: &[Member],
    size: f64,
    robot_name: &str,
    robot: &Robot,
    base: Gripper,
    base_grip: &Grip,
    rng: &mut ChaCha8Rng,
) -> Vec<Grip> {
    let text = lattice_text(robot_name, members, size, &[*base_grip]);
    let world = World::from_str(&text, "lattice", Path::new(".")).unwrap();
    let mut checker = Checker::new(robot, &world, base, 0, DEFAULT_MARGIN);
    let base_frame = grip_frame(members, base_grip);
    let mut reachable = Vec::new();
    let mut sols = trussclimb::robot::IkSolutions::default();
    for (m, member) in members.iter().enumerate() {
        let ts = (0..).map(|k| 0.1 + 0.05 * k as f64);
        for t in ts.take_while(|t| *t < member.length - 0.1) {
            let p = member.p0 + member.dir.into_inner() * t;
            let d = (p - base_frame.translation.vector).norm();
            if !(0.2..0.8).contains(&d) {
                continue;
            }
            for flip in [false, true] {
                let n = if flip { -member.dir } else { member.dir };
                let candidates = if robot.dof() == 5 {
                    let face_on = |g: f64| {
                        member.roll_deg.is_none_or(|r| {
                            ((g.to_degrees() - r).rem_euclid(90.0) + 0.5).rem_euclid(90.0) < 1.0
                        })
                    };
                    let p = Point3::from(p);
                    let Some(gammas) = planar_grasp_gammas(&base_frame, &p, &n) else {
                        continue;
                    };
                    gammas.into_iter().filter(|g| face_on(*g)).collect()
                } else {
                    grip_gammas(member, rng)
                };
                for gamma in candidates {
                    let grip = (m, t, gamma, flip);
                    robot.ik(
                        base,
                        &(base_frame.inverse() * grip_frame(members, &grip)),
                        &mut sols,
                    );
                    if sols.iter().any(|q| {
                        !checker.in_collision(robot, q)
                            && checker.pole_clearance(robot, q).0 >= ROOM
                    }) {
                        reachable.push(grip);
                    }
                }
            }
        }
    }
    reachable
}

/// A random one of `grips` more than 15 cm from each of `away` (`None`: there is none).
fn pick_grip(
    members: &[Member],
    grips: &[Grip],
    away: &[Grip],
    rng: &mut ChaCha8Rng,
) -> Option<Grip> {
    let at = |g: &Grip| grip_frame(members, g).translation.vector;
    let apart: Vec<Grip> = grips
        .iter()
        .copied()
        .filter(|g| away.iter().all(|a| (at(g) - at(a)).norm() > 0.15))
        .collect();
    (!apart.is_empty()).then(|| apart[rng.gen_range(0..apart.len())])
}

/// The lattice's members as poles `M0…` and `grips` as footholds `F0…` (TOML text).
fn lattice_text(robot_name: &str, members: &[Member], size: f64, grips: &[Grip]) -> String {
    let mut out = format!("name = \"lattice\"\nrobot = \"{robot_name}\"\n\n");
    for (k, m) in members.iter().enumerate() {
        let shape = match m.roll_deg {
            Some(r) => format!("shape = \"square\"\nroll_deg = {r}"),
            None => "shape = \"cylinder\"".to_string(),
        };
        out.push_str(&format!(
            "[[poles]]\nid = \"M{k}\"\n{shape}\np0 = {}\ndir = {}\nlength = {:.12}\nsize = {size:.4}\n\n",
            v3(&m.p0),
            v3(&m.dir),
            m.length
        ));
    }
    for (k, (m, t, gamma, flip)) in grips.iter().enumerate() {
        out.push_str(&format!(
            "[[footholds]]\nid = \"F{k}\"\npole = \"M{m}\"\nt = {t:.12}\ngamma_deg = {:.12}\nflip = {flip}\n\n",
            gamma.to_degrees()
        ));
    }
    out
}

/// One step `S` on a random lattice truss, as a user would pick it: a random base grip F0,
/// and a `from` (F1) and a `to` grip (F2) that the robot reaches from it.
fn lattice_world_text(
    robot_name: &str,
    robot: &Robot,
    base: Gripper,
    rng: &mut ChaCha8Rng,
) -> Option<String> {
    let (members, size) = lattice(rng);
    let base_grip = random_grip(&members, rng);
    let reachable = reachable_grips(&members, size, robot_name, robot, base, &base_grip, rng);
    let from = pick_grip(&members, &reachable, &[], rng)?;
    let to = pick_grip(&members, &reachable, &[from], rng)?;
    let mut out = lattice_text(robot_name, &members, size, &[base_grip, from, to]);
    out.push_str(&format!(
        "[[steps]]\nid = \"S\"\nbase = \"F0\"\nfrom = \"F1\"\nto = \"F2\"\nbase_gripper = \"{}\"\n",
        base.name()
    ));
    Some(out)
}

/// A climb of `n` steps through a random lattice truss (grippers alternating from g1): F1 a
/// random grip, F0 one that the robot reaches from it, and each next foothold one that it
/// reaches from the last, away from the one before it.
fn lattice_climb_text(
    robot_name: &str,
    robot: &Robot,
    n: usize,
    rng: &mut ChaCha8Rng,
) -> Option<String> {
    let (members, size) = lattice(rng);
    let f1 = random_grip(&members, rng);
    let reach = |k: usize, g: &Grip, rng: &mut ChaCha8Rng| {
        reachable_grips(&members, size, robot_name, robot, climb_base(k), g, rng)
    };
    let f0 = pick_grip(&members, &reach(1, &f1, rng), &[], rng)?;
    let mut grips = vec![f0, f1];
    for k in 1..=n {
        let next = pick_grip(&members, &reach(k, &grips[k], rng), &[grips[k - 1]], rng)?;
        grips.push(next);
    }
    let mut out = lattice_text(robot_name, &members, size, &grips);
    out.push_str(&climb_steps_text(n));
    Some(out)
}

#[test]
fn generated_lattice_trusses_plan_and_pass_physics() {
    let (verified, passed) = sweep_all("lattice-", 500, lattice_world_text);
    // Every step planned passes physics; the ones that do not plan are mostly hemmed-in ends.
    assert!(
        passed * 100 >= verified * 80,
        "only {passed} of {verified} feasible lattice steps planned"
    );
}
