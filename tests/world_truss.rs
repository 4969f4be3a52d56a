//! Worlds in nodes/members form: a member is exactly the pole from its `from` node to its
//! `to` node, so a shipped world rewritten that way checks and plans as the original does;
//! mutations of such a world never panic.

mod common;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use proptest::prelude::*;
use serde_json::Value;
use trussclimb::world::{COINCIDENT_M, Pole, World};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn trussclimb(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .current_dir(root())
        .args(args)
        .output()
        .unwrap()
}

/// Same id, shape, size and roll, the same ends (1e-12 m) and direction.
fn assert_same_poles(a: &[Pole], b: &[Pole]) {
    assert_eq!(a.len(), b.len());
    for (p, q) in a.iter().zip(b) {
        assert_eq!((&p.id, p.shape, p.size), (&q.id, q.shape, q.size));
        assert!((p.roll - q.roll).abs() < 1e-15, "{}", p.id);
        assert!((p.p0 - q.p0).norm() < 1e-12, "{}", p.id);
        assert!((p.end() - q.end()).norm() < 1e-12, "{}", p.id);
        assert!(
            (p.dir.into_inner() - q.dir.into_inner()).norm() < 1e-12,
            "{}",
            p.id
        );
        assert!((p.length - q.length).abs() < 1e-12, "{}", p.id);
    }
}

#[test]
fn a_member_is_the_pole_between_its_nodes() {
    let poles = World::load(
        root()
            .join("tests/data/bad_worlds/valid_base.toml")
            .to_str()
            .unwrap(),
    )
    .unwrap();
    let truss = World::load(
        root()
            .join("tests/data/valid_truss_base.toml")
            .to_str()
            .unwrap(),
    )
    .unwrap();
    assert_same_poles(&poles.poles, &truss.poles);
    assert_eq!(truss.pole_index("B"), Some(1));
    assert_eq!(truss.poles[1].line, 21, "the member's line");
    for (f, g) in poles.footholds.iter().zip(&truss.footholds) {
        assert_eq!(f.pole, g.pole);
        assert!((f.frame.to_homogeneous() - g.frame.to_homogeneous()).norm() < 1e-12);
    }
}

/// `world` rewritten with every pole a member: one node per distinct end, then the
/// footholds, steps and climbs verbatim.
fn as_truss(world: &World) -> String {
    let mut nodes: Vec<(String, [f64; 3])> = Vec::new();
    let mut node = |p: [f64; 3]| match nodes.iter().position(|(_, q)| *q == p) {
        Some(i) => nodes[i].0.clone(),
        None => {
            nodes.push((format!("N{}", nodes.len()), p));
            nodes[nodes.len() - 1].0.clone()
        }
    };
    let mut members = String::new();
    for p in &world.poles {
        let (a, b) = (node(p.p0.coords.into()), node(p.end().coords.into()));
        let shape = format!("{:?}", p.shape).to_lowercase();
        write!(
            members,
            "\n[[members]]\nid = {:?}\nfrom = {a:?}\nto = {b:?}\nshape = {shape:?}\nsize = {:?}\n",
            p.id, p.size
        )
        .unwrap();
        if shape == "square" {
            writeln!(members, "roll_deg = {:?}", p.roll.to_degrees()).unwrap();
        }
    }
    let mut text = format!("name = {:?}\nrobot = \"climbot5d\"\n", world.name);
    for (id, [x, y, z]) in &nodes {
        write!(
            text,
            "\n[[nodes]]\nid = {id:?}\np = [{x:?}, {y:?}, {z:?}]\n"
        )
        .unwrap();
    }
    let rest = world.text.split_once("\n[[footholds]]").unwrap().1;
    format!("{text}{members}\n[[footholds]]{rest}")
}

fn write_truss(dir: &Path, name: &str) -> PathBuf {
    let world = World::load(name).unwrap();
    let path = dir.join(format!("{name}-truss.toml"));
    std::fs::write(&path, as_truss(&world)).unwrap();
    let truss = World::load(path.to_str().unwrap()).unwrap();
    assert_same_poles(&world.poles, &truss.poles);
    path
}

fn json(out: &std::process::Output) -> Value {
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn paper_5d_as_nodes_and_members_checks_and_plans_as_the_original() {
    let dir = tempfile::tempdir().unwrap();
    let truss = write_truss(dir.path(), "paper-5d");
    let truss = truss.to_str().unwrap();
    let mut original = json(&trussclimb(&["check", "paper-5d", "--json"]));
    let mut rewritten = json(&trussclimb(&["check", truss, "--json"]));
    assert_eq!(original["ok"], Value::Bool(true));
    for v in [&mut original, &mut rewritten] {
        v.as_object_mut().unwrap().remove("world");
    }
    // The members' directions are recomputed from the nodes, so the last bits of a
    // clearance may differ.
    common::assert_json_close(&original, &rewritten, 1e-9, "check");
    for seed in ["1", "7"] {
        let plan = |world: &str, out: &Path| {
            let args = [
                "plan",
                world,
                "--seed",
                seed,
                "--out",
                out.to_str().unwrap(),
            ];
            let run = trussclimb(&args);
            assert_eq!(
                run.status.code(),
                Some(0),
                "{}",
                String::from_utf8_lossy(&run.stderr)
            );
            let file: Value = serde_json::from_slice(&std::fs::read(out).unwrap()).unwrap();
            file["steps"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| (s["id"].clone(), s["samples"].clone()))
                .collect::<Vec<_>>()
        };
        let a = plan("paper-5d", &dir.path().join("a.json"));
        let b = plan(truss, &dir.path().join("b.json"));
        assert_eq!(a.len(), 5);
        // The same samples, bit for bit: a member's direction, recomputed from its nodes,
        // normalises to the pole's.
        assert!(a == b, "seed {seed}: the plans differ");
    }
}

/// A lattice of `n`×`n` columns with rungs both ways on `levels` levels.
fn lattice(n: usize, levels: usize) -> String {
    let mut text = String::from("name = \"lattice\"\nrobot = \"climbot5d\"\n");
    let id = |i: usize, j: usize, k: usize| format!("N{i}_{j}_{k}");
    for (i, j, k) in
        (0..n).flat_map(|i| (0..n).flat_map(move |j| (0..=levels).map(move |k| (i, j, k))))
    {
        let p = [i as f64 * 0.5, j as f64 * 0.5, k as f64 * 1.2];
        write!(text, "[[nodes]]\nid = {:?}\np = {p:?}\n", id(i, j, k)).unwrap();
    }
    let mut m = 0;
    let mut member = |text: &mut String, a: String, b: String| {
        m += 1;
        write!(text, "[[members]]\nid = \"M{m}\"\nfrom = {a:?}\nto = {b:?}\nshape = \"cylinder\"\nsize = 0.06\n").unwrap();
    };
    for (i, j, k) in
        (0..n).flat_map(|i| (0..n).flat_map(move |j| (0..=levels).map(move |k| (i, j, k))))
    {
        if k < levels {
            member(&mut text, id(i, j, k), id(i, j, k + 1));
        }
        if i + 1 < n {
            member(&mut text, id(i, j, k), id(i + 1, j, k));
        }
        if j + 1 < n {
            member(&mut text, id(i, j, k), id(i, j + 1, k));
        }
    }
    text
}

#[test]
fn a_large_lattice_loads_and_a_doubled_member_in_it_is_found() {
    let text = lattice(30, 10);
    let start = std::time::Instant::now();
    let world = World::from_str(&text, "lattice.toml", Path::new(".")).unwrap();
    let elapsed = start.elapsed();
    assert_eq!(world.poles.len(), 30 * 30 * 10 + 2 * 29 * 30 * 11);
    // Linear in the members: the coincidence test looks in neighbouring grid cells only.
    assert!(elapsed.as_secs_f64() < 5.0, "{elapsed:?}");
    let shifted = COINCIDENT_M / 2.0;
    let doubled = format!(
        "{text}[[nodes]]\nid = \"Q\"\np = [{shifted:?}, 0.0, 1.2]\n[[members]]\nid = \"DUP\"\nfrom = \"Q\"\nto = \"N0_0_0\"\nshape = \"cylinder\"\nsize = 0.06\n"
    );
    let err = World::from_str(&doubled, "lattice.toml", Path::new(".")).unwrap_err();
    assert_eq!(err.item, "member \"DUP\"");
    assert!(
        err.message.contains("coincides with member \"M1\""),
        "{err}"
    );
    assert_eq!(err.line, doubled.lines().count() - 4);
}

fn valid_truss() -> String {
    std::fs::read_to_string(root().join("tests/data/valid_truss_base.toml")).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn random_byte_mutations_of_a_truss_world_never_panic(
        edits in prop::collection::vec((0u8..3, any::<usize>(), any::<u8>()), 1..8)
    ) {
        let mut bytes = valid_truss().into_bytes();
        for (kind, at, b) in edits {
            let at = at % (bytes.len() + 1);
            match kind {
                0 if at < bytes.len() => bytes[at] = b,
                1 => bytes.insert(at, b),
                _ if at < bytes.len() => {
                    bytes.remove(at);
                }
                _ => {}
            }
        }
        let text = String::from_utf8_lossy(&bytes);
        if let Err(e) = World::from_str(&text, "fuzz.toml", Path::new(".")) {
            prop_assert!(e.line >= 1 && e.line <= text.lines().count() + 1, "{}", e);
            prop_assert!(!e.message.contains('\n'));
        }
    }

    #[test]
    fn any_node_coordinates_load_or_fail_cleanly(
        p in prop::array::uniform3(prop_oneof![
            any::<f64>(),
            Just(f64::NAN),
            Just(1e308),
            Just(-1e308),
            Just(0.0),
            Just(0.5),
            Just(3.0),
        ])
    ) {
        let text = valid_truss().replace("p = [0.0, 0.5, 3.0]", &format!("p = [{:?}, {:?}, {:?}]", p[0], p[1], p[2]));
        let text = text.replace("NaN", "nan");
        if let Err(e) = World::from_str(&text, "fuzz.toml", Path::new(".")) {
            prop_assert!(e.line >= 1, "{}", e);
        }
    }
}

/// The nodes/members listing in docs/world-format.md gives the example world's poles A and
/// B.
#[test]
fn the_documented_nodes_and_members_are_the_example_poles() {
    let doc = std::fs::read_to_string(root().join("docs/world-format.md")).unwrap();
    let listing = doc
        .split("## `[[nodes]]` and `[[members]]`")
        .nth(1)
        .and_then(|s| s.split("```toml\n").nth(1))
        .and_then(|s| s.split("```").next())
        .expect("world-format.md lists nodes and members in a ```toml block");
    let example = World::load(root().join("docs/examples/world.toml").to_str().unwrap()).unwrap();
    let text = format!("name = \"doc\"\nrobot = \"climbot5d\"\n{listing}");
    let truss = World::from_str(&text, "doc.toml", root()).unwrap();
    assert_same_poles(&example.poles[..2], &truss.poles);
}
