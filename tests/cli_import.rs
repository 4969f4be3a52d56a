//! `trussclimb import` as a user runs it: CSV tables → a world whose poles are the members,
//! millimetres, a URDF path, and bad tables named by file, line and column (exit 2).

use std::path::Path;
use std::process::{Command, Output};

use trussclimb::world::{PoleShape, World};

fn trussclimb(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Columns out of order, another case, an extra column, an empty roll.
const NODES: &str =
    "z,ID,x,y,label\n0,N1,0,0,foot\n3,N2,0,0,head\n3,N3,0,0.5,corner\n0,N4,0,0.5,\n";
const MEMBERS: &str = "id,shape,from,to,size,roll_deg,mass\n\
A,cylinder,N1,N2,0.06,,12\n\
B,square,N4,N3,0.06,15,9\n\
R,square,N2,N3,0.04,0,3\n";

fn import(dir: &Path, nodes: &str, members: &str, extra: &[&str]) -> Output {
    std::fs::write(dir.join("nodes.csv"), nodes).unwrap();
    std::fs::write(dir.join("members.csv"), members).unwrap();
    let mut args = vec![
        "import",
        "--nodes",
        "nodes.csv",
        "--members",
        "members.csv",
        "--out",
        "world.toml",
    ];
    args.extend(extra);
    trussclimb(dir, &args)
}

fn load(dir: &Path, file: &str) -> World {
    World::load(dir.join(file).to_str().unwrap()).unwrap()
}

#[test]
fn imported_world_holds_the_members_as_poles_and_passes_check() {
    let dir = tempfile::tempdir().unwrap();
    let out = import(dir.path(), NODES, MEMBERS, &[]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let world = load(dir.path(), "world.toml");
    assert_eq!(world.name, "world");
    let expected = [
        (
            "A",
            PoleShape::Cylinder,
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 3.0],
            0.06,
            0.0,
        ),
        (
            "B",
            PoleShape::Square,
            [0.0, 0.5, 0.0],
            [0.0, 0.5, 3.0],
            0.06,
            15.0,
        ),
        (
            "R",
            PoleShape::Square,
            [0.0, 0.0, 3.0],
            [0.0, 0.5, 3.0],
            0.04,
            0.0,
        ),
    ];
    assert_eq!(world.poles.len(), expected.len());
    for (p, (id, shape, a, b, size, roll)) in world.poles.iter().zip(expected) {
        assert_eq!((p.id.as_str(), p.shape, p.size), (id, shape, size));
        assert_eq!(p.p0.coords, nalgebra::Vector3::from(a), "{id}");
        assert!(
            (p.end().coords - nalgebra::Vector3::from(b)).norm() < 1e-15,
            "{id}"
        );
        assert!((p.roll - f64::to_radians(roll)).abs() < 1e-15, "{id}");
    }
    let check = trussclimb(dir.path(), &["check", "world.toml"]);
    assert_eq!(check.status.code(), Some(0), "{}", stderr(&check));
    assert!(String::from_utf8_lossy(&check.stdout).contains("3 poles, 0 footholds, 0 steps"));
}

#[test]
fn millimetres_are_divided_by_1000_into_the_same_world() {
    let dir = tempfile::tempdir().unwrap();
    assert_eq!(
        import(dir.path(), NODES, MEMBERS, &[]).status.code(),
        Some(0)
    );
    let metres = load(dir.path(), "world.toml");
    let mm_nodes = NODES.replace(",0.5,", ",500,").replace("\n3,", "\n3000,");
    let mm_members = MEMBERS.replace("0.06", "60").replace("0.04", "40");
    let out = import(dir.path(), &mm_nodes, &mm_members, &["--units", "mm"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let mm = load(dir.path(), "world.toml");
    for (p, q) in metres.poles.iter().zip(&mm.poles) {
        assert_eq!(
            (p.p0, p.end(), p.size, p.roll),
            (q.p0, q.end(), q.size, q.roll)
        );
    }
}

#[test]
fn a_urdf_robot_is_named_relative_to_the_world_folder() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("out")).unwrap();
    std::fs::write(dir.path().join("nodes.csv"), NODES).unwrap();
    std::fs::write(dir.path().join("members.csv"), MEMBERS).unwrap();
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/climbot6d.urdf");
    std::fs::copy(urdf, dir.path().join("robot.urdf")).unwrap();
    let args = [
        "import",
        "--nodes",
        "nodes.csv",
        "--members",
        "members.csv",
        "--out",
        "out/t.toml",
        "--robot",
        "robot.urdf",
        "--name",
        "tower",
    ];
    let out = trussclimb(dir.path(), &args);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = std::fs::read_to_string(dir.path().join("out/t.toml")).unwrap();
    assert!(
        text.contains("name = \"tower\"") && text.contains("robot = \"../robot.urdf\""),
        "{text}"
    );
    let check = trussclimb(dir.path(), &["check", "out/t.toml"]);
    assert_eq!(check.status.code(), Some(0), "{}", stderr(&check));
    std::fs::write(dir.path().join("robot.urdf"), "<robot name=\"r\"/>").unwrap();
    let out = trussclimb(dir.path(), &args);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("--robot robot.urdf: "),
        "{}",
        stderr(&out)
    );
    let kept = std::fs::read_to_string(dir.path().join("out/t.toml")).unwrap();
    assert_eq!(kept, text, "a failed import leaves --out as it was");
}

/// Each bad table: exit 2, stderr naming the file, line (and column), the output untouched.
#[test]
fn bad_tables_are_named_by_file_line_and_column() {
    let cases: &[(&str, &str, &str)] = &[
        (
            NODES,
            "id,from,shape,size\nA,N1,cylinder,0.06\n",
            "members.csv:1: no column \"to\" in the header",
        ),
        (
            "id,x,y,z\nN1,0,0,0\nN2,0,zero,3\n",
            MEMBERS,
            "nodes.csv:3: column \"y\" (3): \"zero\" is not a finite number",
        ),
        (
            "id,x,y,z\nN1,0,0,0\nN2,0,0,inf\n",
            MEMBERS,
            "nodes.csv:3: column \"z\" (4): \"inf\" is not a finite number",
        ),
        (
            "id,x,y,z\nN1,0,0,0\nN2,0,0\n",
            MEMBERS,
            "nodes.csv:3: column \"z\" (4): has no value",
        ),
        (
            "id,x,y,z\nN1,0,0,0\nN1,0,0,3\n",
            MEMBERS,
            "nodes.csv:3: column \"id\" (1): node \"N1\" is defined twice (first on line 2)",
        ),
        (
            NODES,
            &MEMBERS.replace("B,square,N4", "A,square,N4"),
            "members.csv:3: column \"id\" (1): member \"A\" is defined twice (first on line 2)",
        ),
        (
            NODES,
            &MEMBERS.replace("N4,N3", "N4,N9"),
            "members.csv:3: member \"B\": node \"N9\" does not exist",
        ),
        (
            NODES,
            &MEMBERS.replace("N4,N3", "N4,N4"),
            "members.csv:3: member \"B\": nodes \"N4\" and \"N4\" are 0.0 m apart",
        ),
        (NODES, &MEMBERS.replace("N2,N3,0.04", "N3,N2,0.04"), ""),
        (
            NODES,
            &format!("{MEMBERS}X,cylinder,N3,N2,0.04,,\n"),
            "members.csv:5: member \"X\": coincides with member \"R\"",
        ),
        (
            NODES,
            &MEMBERS.replace("cylinder", "round"),
            "members.csv:2: member \"A\": shape \"round\" is unknown",
        ),
        (
            NODES,
            &MEMBERS.replace(",0.06,,", ",0.06,10,"),
            "members.csv:2: member \"A\": roll_deg given for a cylinder",
        ),
        (
            NODES,
            &MEMBERS.replace("0.04", "-0.04"),
            "members.csv:4: member \"R\": size = -0.04 must be positive",
        ),
        (
            "id,x,y,z\nN1,0,0,0\n\"N2,0,0,3\n",
            MEMBERS,
            "nodes.csv:3: column \"x\" (2): has no value",
        ),
    ];
    for (nodes, members, expected) in cases {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("world.toml"), "kept").unwrap();
        let out = import(dir.path(), nodes, members, &[]);
        if expected.is_empty() {
            assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
            continue;
        }
        assert_eq!(out.status.code(), Some(2), "{expected}: {}", stderr(&out));
        assert!(
            stderr(&out).contains(expected),
            "{expected}: {}",
            stderr(&out)
        );
        let kept = std::fs::read_to_string(dir.path().join("world.toml")).unwrap();
        assert_eq!(kept, "kept", "{expected}");
    }
}

#[test]
fn not_utf8_and_missing_files_are_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let out = import(dir.path(), "id,x,y,z\nN1,0,0,0\n", MEMBERS, &[]);
    assert_eq!(out.status.code(), Some(2));
    std::fs::write(
        dir.path().join("nodes.csv"),
        b"id,x,y,z\nN1,0,0,0\n\xff,1,1,1\n",
    )
    .unwrap();
    let args = [
        "import",
        "--nodes",
        "nodes.csv",
        "--members",
        "members.csv",
        "--out",
        "w.toml",
    ];
    let out = trussclimb(dir.path(), &args);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("nodes.csv:3: not UTF-8"),
        "{}",
        stderr(&out)
    );
    let args = [
        "import",
        "--nodes",
        "none.csv",
        "--members",
        "members.csv",
        "--out",
        "w.toml",
    ];
    let out = trussclimb(dir.path(), &args);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("none.csv: cannot read"),
        "{}",
        stderr(&out)
    );
    assert!(!dir.path().join("w.toml").exists());
}

#[test]
fn help_teaches_with_an_example() {
    let out = trussclimb(Path::new("."), &["import", "--help"]);
    let help = String::from_utf8_lossy(&out.stdout);
    assert!(help.contains("trussclimb import --nodes nodes.csv --members members.csv --units mm"));
    assert!(help.contains("id,from,to,shape,size,roll_deg"));
}
