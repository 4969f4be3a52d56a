//! Malformed world files: each error names the file, the right line and the item; random
//! mutations of a valid world never panic. The fixtures in tests/data/bad_worlds/ mark the
//! line the error must point at with `# <-- error`.

use proptest::prelude::*;
use std::path::{Path, PathBuf};
use trussclimb::world::World;

/// (fixture, item, fragment of the message).
const CASES: &[(&str, &str, &str)] = &[
    ("toml_syntax", "world", "TOML syntax"),
    ("toml_duplicate_key", "world", "duplicate key"),
    ("unknown_top_key", "world", "unknown key `colour`"),
    ("unknown_pole_key", r#"pole "B""#, "unknown key `rol_deg`"),
    ("missing_pole_key", r#"pole "B""#, "missing key `size`"),
    ("missing_pole_id", "pole #2", "missing key `id`"),
    ("missing_name", "world", "missing key `name`"),
    (
        "unknown_shape",
        r#"pole "B""#,
        r#"shape "hexagon" is unknown"#,
    ),
    ("zero_dir", r#"pole "A""#, "dir is a zero vector"),
    (
        "nan_dir",
        r#"pole "A""#,
        "dir = [NaN, 0.0, 1.0] is not finite",
    ),
    ("dir_wrong_length", r#"pole "B""#, "invalid length 2"),
    (
        "inf_p0",
        r#"pole "B""#,
        "p0 = [0.0, inf, 0.0] is not finite",
    ),
    (
        "negative_length",
        r#"pole "A""#,
        "length = -3.0 must be positive",
    ),
    ("nan_length", r#"pole "A""#, "length = NaN is not finite"),
    (
        "huge_length",
        r#"pole "A""#,
        "reaches 1e30 m along an axis and is 0.06 m thick: a world lies within 1000 m",
    ),
    ("far_p0", r#"pole "B""#, "reaches 1500.0 m along an axis"),
    ("zero_size", r#"pole "B""#, "size = 0.0 must be positive"),
    (
        "roll_on_cylinder",
        r#"pole "A""#,
        "only square poles have a roll",
    ),
    (
        "t_out_of_range",
        r#"foothold "F2""#,
        r#"t = 3.2 is outside pole "B" (length 3.0)"#,
    ),
    (
        "negative_t",
        r#"foothold "F0""#,
        r#"t = -0.1 is outside pole "A""#,
    ),
    ("nan_t", r#"foothold "F0""#, "t = NaN is not finite"),
    (
        "string_t",
        r#"foothold "F0""#,
        "invalid type: string \"half\"",
    ),
    (
        "inf_gamma",
        r#"foothold "F1""#,
        "gamma_deg = -inf is not finite",
    ),
    (
        "string_flip",
        r#"foothold "F0""#,
        "invalid type: string \"yes\"",
    ),
    (
        "missing_pole_ref",
        r#"foothold "F2""#,
        r#"pole "Z" does not exist"#,
    ),
    (
        "duplicate_pole_id",
        r#"pole "A""#,
        "duplicate id \"A\" (first defined on line 6)",
    ),
    (
        "duplicate_foothold_id",
        r#"foothold "F1""#,
        "duplicate id \"F1\"",
    ),
    ("duplicate_step_id", r#"step "S1""#, "duplicate id \"S1\""),
    ("duplicate_climb_id", r#"climb "C1""#, "duplicate id \"C1\""),
    ("empty_step_id", "step #1", "id must not be empty"),
    (
        "missing_foothold_ref",
        r#"step "S1""#,
        r#"foothold "F9" does not exist"#,
    ),
    (
        "step_not_distinct",
        r#"step "S1""#,
        "three distinct footholds",
    ),
    (
        "step_base_is_from",
        r#"step "S1""#,
        "three distinct footholds",
    ),
    (
        "bad_base_gripper",
        r#"climb "C1""#,
        r#"base_gripper "g3" is not "g1" or "g2""#,
    ),
    ("climb_no_steps", r#"climb "C1""#, "has no steps"),
    (
        "climb_missing_foothold",
        r#"climb "C1" step 2"#,
        r#"foothold "F7" does not exist"#,
    ),
    ("climb_short_step", r#"climb "C1""#, "invalid length 2"),
    (
        "member_unknown_node",
        r#"member "B""#,
        r#"node "B9" does not exist"#,
    ),
    (
        "member_zero_length",
        r#"member "B""#,
        r#"nodes "B0" and "B2" are 0.0 m apart"#,
    ),
    (
        "duplicate_node_id",
        r#"node "B0""#,
        "duplicate id \"B0\" (first defined on line 14)",
    ),
    (
        "member_id_is_pole_id",
        r#"member "A""#,
        "duplicate id \"A\" (first defined on line 6)",
    ),
    (
        "duplicate_member_id",
        r#"member "B""#,
        "duplicate id \"B\" (first defined on line 22)",
    ),
    (
        "member_coincides_member",
        r#"member "X""#,
        r#"coincides with member "B": the same segment, in either direction, within 1e-6 m"#,
    ),
    (
        "member_coincides_pole",
        r#"member "X""#,
        r#"coincides with pole "A""#,
    ),
    (
        "nan_node",
        r#"node "B0""#,
        "p = [0.0, NaN, 0.0] is not finite",
    ),
    (
        "unknown_member_key",
        r#"member "B""#,
        "unknown key `rol_deg`, expected one of `id`, `from`, `to`, `shape`, `size`, `roll_deg`",
    ),
    (
        "member_far_node",
        r#"member "B""#,
        "the member reaches 1500.0 m along an axis",
    ),
    (
        "member_roll_on_cylinder",
        r#"member "B""#,
        "only square poles have a roll",
    ),
    ("unknown_robot", "world", r#"robot "climbot7d" is unknown"#),
    (
        "robot_not_urdf",
        "world",
        r#"robot "robots/arm.sdf" is unknown"#,
    ),
    (
        "robot_file_missing",
        "world",
        r#"robot file "missing.urdf" does not exist"#,
    ),
];

fn fixture_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/bad_worlds")
}

/// The fixture's path (as a string) and the 1-based line carrying the `# <-- error` mark.
fn fixture(name: &str) -> (String, usize) {
    let path = fixture_dir().join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&path).unwrap();
    let marked: Vec<usize> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| l.contains("# <-- error"))
        .map(|(i, _)| i + 1)
        .collect();
    assert_eq!(marked.len(), 1, "{name}: exactly one marked line");
    (path.to_str().unwrap().to_string(), marked[0])
}

#[test]
fn the_base_of_the_bad_worlds_is_valid() {
    let path = fixture_dir().join("valid_base.toml");
    let world = World::load(path.to_str().unwrap()).unwrap();
    assert_eq!(
        (world.poles.len(), world.footholds.len(), world.steps.len()),
        (2, 3, 1)
    );
    world.check_sequence(&world.climbs[0]).unwrap();
}

#[test]
fn every_bad_world_fixture_is_in_the_table() {
    let mut files: Vec<String> = std::fs::read_dir(fixture_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|f| f != "valid_base.toml")
        .collect();
    files.sort();
    let mut table: Vec<String> = CASES.iter().map(|c| format!("{}.toml", c.0)).collect();
    table.sort();
    assert_eq!(files, table);
    assert!(CASES.len() >= 18);
}

#[test]
fn each_malformed_world_names_file_marked_line_and_item() {
    for &(name, item, fragment) in CASES {
        let (path, line) = fixture(name);
        let err = match World::load(&path) {
            Ok(_) => panic!("{name}: loaded a malformed world"),
            Err(e) => e,
        };
        let shown = err.to_string();
        assert_eq!(
            (err.file.as_str(), err.line, err.item.as_str()),
            (path.as_str(), line, item),
            "{name}: {shown}"
        );
        assert!(err.message.contains(fragment), "{name}: {shown}");
        assert!(
            shown.starts_with(&format!("{path}:{line}: {item}: ")),
            "{name}: {shown}"
        );
        assert!(!err.message.contains('\n'), "{name}: one-line message");
    }
}

#[test]
fn an_unreadable_world_is_an_error_on_line_0() {
    let err = World::load("no/such/world.toml").unwrap_err();
    assert_eq!((err.line, err.item.as_str()), (0, "world"));
    assert!(
        err.to_string()
            .starts_with("no/such/world.toml:0: world: cannot read")
    );
}

#[test]
fn crlf_line_endings_give_the_same_lines() {
    for &(name, item, _) in CASES {
        let (path, line) = fixture(name);
        let text = std::fs::read_to_string(&path)
            .unwrap()
            .replace('\n', "\r\n");
        let dir = fixture_dir();
        let err = World::from_str(&text, name, &dir).unwrap_err();
        assert_eq!((err.line, err.item.as_str()), (line, item), "{name}: {err}");
    }
}

#[test]
fn pathological_inputs_are_errors_not_panics() {
    let deep_arrays = format!("name = {}{}", "[".repeat(10_000), "]".repeat(10_000));
    let deep_tables = format!("name = {}{}", "{a = ".repeat(10_000), "}".repeat(10_000));
    let long_key = format!("{} = 1", "k".repeat(100_000));
    let inputs = [
        "",
        "\u{feff}",
        "\0\0\0",
        "[poles]\nid = \"A\"",
        "name = \"x\"\nrobot = \"climbot5d\"\npoles = 3",
        "name = \"x\"\nrobot = \"climbot5d\"\n[[poles]]\n[[poles.x]]",
        "name = \"x\"\nrobot = \"\"",
        "name = \"x\"\nrobot = \".urdf\"",
        &deep_arrays,
        &deep_tables,
        &long_key,
    ];
    for text in inputs {
        assert_well_formed_outcome(text);
        assert!(World::from_str(text, "fuzz.toml", Path::new(".")).is_err());
    }
}

// The CLI must exit 2 and print file:line on stderr.
#[test]
fn check_command_exits_2_with_file_and_line_for_each_malformed_world() {
    for &(name, _, _) in CASES {
        let (path, line) = fixture(name);
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_trussclimb"))
            .args(["check", &path])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(
            stderr.contains(&format!("{path}:{line}:")),
            "{name}: {stderr}"
        );
    }
}

/// Numeric literals a mutation may substitute: the edge cases of validation.
const NUMBERS: &[&str] = &[
    "nan",
    "-nan",
    "inf",
    "-inf",
    "0",
    "-0.0",
    "1e308",
    "-1e308",
    "5e-324",
    "-1",
    "3.0000001",
    "1e400",
    "\"x\"",
    "[]",
    "{}",
];

fn valid_text() -> String {
    std::fs::read_to_string(fixture_dir().join("valid_base.toml")).unwrap()
}

/// Applies byte mutations (0: replace, 1: insert, 2: delete) and decodes lossily.
fn mutate(text: &str, edits: &[(u8, usize, u8)]) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for &(kind, at, b) in edits {
        let at = at % (bytes.len() + 1);
        match kind % 3 {
            0 if at < bytes.len() => bytes[at] = b,
            1 => bytes.insert(at, b),
            _ if at < bytes.len() => {
                bytes.remove(at);
            }
            _ => {}
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

fn assert_well_formed_outcome(text: &str) {
    let lines = text.lines().count().max(1);
    if let Err(e) = World::from_str(text, "fuzz.toml", Path::new(".")) {
        assert_eq!(e.file, "fuzz.toml");
        assert!(
            e.line >= 1 && e.line <= lines + 1,
            "line {} of {lines}: {e}",
            e.line
        );
        assert!(!e.item.is_empty() && !e.message.is_empty(), "{e}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    #[test]
    fn random_byte_mutations_of_a_valid_world_never_panic(
        edits in prop::collection::vec((0u8..3, any::<usize>(), any::<u8>()), 1..8)
    ) {
        assert_well_formed_outcome(&mutate(&valid_text(), &edits));
    }

    #[test]
    fn random_value_substitutions_of_a_valid_world_never_panic(
        picks in prop::collection::vec((any::<usize>(), 0..NUMBERS.len()), 1..4)
    ) {
        let mut text = valid_text();
        for (which, n) in picks {
            // Replace the `which`-th numeric literal (a run of digits, '.', '-').
            let starts: Vec<usize> = text
                .char_indices()
                .filter(|&(i, c)| {
                    c.is_ascii_digit() && !text[..i].ends_with(|p: char| p.is_ascii_digit() || p == '.' || p == '-')
                })
                .map(|(i, _)| i)
                .collect();
            let start = starts[which % starts.len()];
            let start = if text[..start].ends_with('-') { start - 1 } else { start };
            let len = text[start..]
                .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
                .unwrap_or(text.len() - start);
            text.replace_range(start..start + len, NUMBERS[n]);
        }
        assert_well_formed_outcome(&text);
    }
}
