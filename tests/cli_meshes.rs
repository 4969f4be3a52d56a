//! How `check` finds a URDF's collision meshes: `package://` through `--package-path`,
//! `ROS_PACKAGE_PATH` or the package holding the URDF, and paths relative to the URDF; a
//! missing or unreadable mesh is bad input (exit 2) naming the URDF, the link and the file.

use std::path::Path;
use std::process::{Command, Output};

const PACKAGE: &str = "climbot6d_mesh";

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A copy of the shipped package's URDF and meshes under `dir/<package_dir>` (with a
/// package.xml where `with_xml`), its mesh paths rewritten by `edit`, and a world using it.
fn setup(dir: &Path, package_dir: &str, with_xml: bool, edit: impl Fn(&str) -> String) {
    let src = repo().join("urdf").join(PACKAGE);
    let dst = dir.join(package_dir);
    std::fs::create_dir_all(dst.join("urdf")).unwrap();
    std::fs::create_dir_all(dst.join("meshes")).unwrap();
    for e in std::fs::read_dir(src.join("meshes")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), dst.join("meshes").join(e.file_name())).unwrap();
    }
    if with_xml {
        std::fs::copy(src.join("package.xml"), dst.join("package.xml")).unwrap();
    }
    let urdf = std::fs::read_to_string(src.join("urdf").join(format!("{PACKAGE}.urdf"))).unwrap();
    std::fs::write(dst.join("urdf/robot.urdf"), edit(&urdf)).unwrap();
    let world = std::fs::read_to_string(repo().join("worlds/paper-6d-mesh.toml")).unwrap();
    let world = world.replace(
        "../urdf/climbot6d_mesh/urdf/climbot6d_mesh.urdf",
        &format!("{package_dir}/urdf/robot.urdf"),
    );
    std::fs::write(dir.join("world.toml"), world).unwrap();
}

fn check(dir: &Path, args: &[&str], ros: Option<&Path>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_trussclimb"));
    c.arg("check").arg(dir.join("world.toml")).args(args);
    c.env_remove("ROS_PACKAGE_PATH");
    if let Some(p) = ros {
        c.env("ROS_PACKAGE_PATH", p);
    }
    c.output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn package_urls_resolve_in_the_package_holding_the_urdf() {
    let dir = tempfile::tempdir().unwrap();
    setup(dir.path(), "any_folder_name", true, str::to_string);
    let o = check(dir.path(), &[], None);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn package_urls_resolve_through_package_path_and_ros_package_path() {
    let dir = tempfile::tempdir().unwrap();
    // No package.xml: the URDF's own folder is not the package, so it must be searched for.
    setup(dir.path(), "robot", false, str::to_string);
    let o = check(dir.path(), &[], None);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("link \"g1\"") && e.contains("package \"climbot6d_mesh\" not found"),
        "{e}"
    );
    let share = repo().join("urdf");
    let o = check(
        dir.path(),
        &["--package-path", share.to_str().unwrap()],
        None,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = check(dir.path(), &[], Some(&share));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn relative_mesh_paths_start_at_the_urdf() {
    let dir = tempfile::tempdir().unwrap();
    setup(dir.path(), "robot", false, |u| {
        u.replace("package://climbot6d_mesh/meshes/", "../meshes/")
    });
    let o = check(dir.path(), &[], None);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn a_missing_or_unreadable_mesh_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    setup(dir.path(), "robot", true, |u| {
        u.replace("meshes/m3_tube.stl", "meshes/missing.stl")
    });
    let o = check(dir.path(), &[], None);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("robot.urdf") && e.contains("link \"m3\"") && e.contains("missing.stl"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");

    let dir = tempfile::tempdir().unwrap();
    setup(dir.path(), "robot", true, str::to_string);
    std::fs::write(dir.path().join("robot/meshes/m3_tube.stl"), "not a mesh").unwrap();
    let o = check(dir.path(), &[], None);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("link \"m3\"") && e.contains("m3_tube.stl") && e.contains("not a valid STL"),
        "{e}"
    );
}
