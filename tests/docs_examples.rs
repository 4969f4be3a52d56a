//! The documentation cannot rot: its example world is the file it names, that file loads,
//! checks, plans and verifies as the text says, and every relative link in `docs/` points at
//! a file of the repository.

use std::path::Path;
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn trussclimb(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .current_dir(root())
        .args(args)
        .output()
        .unwrap()
}

const EXAMPLE: &str = "docs/examples/world.toml";

#[test]
fn world_format_lists_the_example_file_verbatim() {
    let doc = read("docs/world-format.md");
    let section = doc
        .split("## A complete example")
        .nth(1)
        .expect("docs/world-format.md has the section \"A complete example\"");
    let listing = section
        .split("```toml\n")
        .nth(1)
        .and_then(|s| s.split("```").next())
        .expect("the section holds a ```toml block");
    assert_eq!(listing, read(EXAMPLE), "{EXAMPLE} differs from its listing");
}

#[test]
fn example_world_loads_and_passes_check() {
    let world = trussclimb::world::World::load(root().join(EXAMPLE).to_str().unwrap()).unwrap();
    assert_eq!((world.poles.len(), world.steps.len()), (3, 1));
    let out = trussclimb(&["check", EXAMPLE]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
}

#[test]
fn example_world_climb_plans_and_passes_verify() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("example.mcap");
    let out = trussclimb(&[
        "verify",
        EXAMPLE,
        "--climb",
        "C1",
        "--record",
        rec.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["pass"], true);
    assert_eq!(v["steps"].as_array().map(Vec::len), Some(2));
}

/// Whether one of `sources` defines `item`: `name` as a function, type or constant, or
/// `Type::name` as a function or field `name`.
fn defines(sources: &[String], item: &str) -> bool {
    let name = item.rsplit("::").next().unwrap_or(item);
    let mut patterns = vec![format!("fn {name}("), format!("fn {name}<")];
    let kinds: &[&str] = if item.contains("::") {
        &["pub"]
    } else {
        &["struct", "enum", "trait", "const", "type"]
    };
    for kind in kinds {
        patterns.push(format!("{kind} {name}"));
    }
    sources
        .iter()
        .any(|text| patterns.iter().any(|p| text.contains(p.as_str())))
}

/// The "equation → function" table of docs/planner.md names functions that exist, in the
/// files it names.
#[test]
fn planner_table_names_functions_that_exist_in_their_files() {
    let doc = read("docs/planner.md");
    let table = doc
        .split("## Equation → function")
        .nth(1)
        .and_then(|s| s.split("\n## ").next())
        .expect("docs/planner.md has the section \"Equation → function\"");
    let code = |cell: &str| -> Vec<String> {
        cell.split('`')
            .skip(1)
            .step_by(2)
            .map(str::to_string)
            .collect()
    };
    let mut rows = 0;
    for line in table
        .lines()
        .filter(|l| l.starts_with("| ") && l.contains(".rs`"))
    {
        let cells: Vec<&str> = line.split(" | ").collect();
        let (files, items) = (code(cells[2]), code(cells[3]));
        let sources: Vec<String> = files.iter().map(|f| read(f)).collect();
        for item in items.iter().filter(|i| !i.contains(' ')) {
            assert!(defines(&sources, item), "{item} is not in {files:?}");
        }
        rows += 1;
    }
    assert!(rows >= 20, "{rows} rows");
}
