//! The report page (`replay --html`, `verify --html`, the suite's `--html-dir`): one
//! self-contained file whose data is the recording's, thinned as docs/report.md says. What a
//! browser shows is checked by tools/browser-check.sh.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use trussclimb::record::replay_summary;
use trussclimb::report::{MAX_PLOT_POINTS, report_data, report_html};

const SHIPPED: &str = "recordings/paper-6d-S1.mcap";

fn trussclimb(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn shipped() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(SHIPPED)
}

/// The page's JSON data, parsed back out of the page.
fn page_data(html: &str) -> serde_json::Value {
    let open = "<script type=\"application/json\" id=\"report-data\">";
    let start = html.find(open).expect("a data element") + open.len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end]).unwrap()
}

#[test]
fn a_page_is_one_self_contained_file_with_the_recordings_data_thinned_as_documented() {
    let html = report_html(&shipped()).unwrap();
    // Nothing is fetched: no external script, stylesheet, image or frame.
    for needle in [
        "<script src",
        "<link",
        "<img",
        "<iframe",
        "src=\"http",
        "href=\"http",
    ] {
        assert!(!html.contains(needle), "the page holds {needle}");
    }
    assert!(html.contains("id=\"three-src\"") && html.contains("uPlot"));
    assert!(html.len() < 3 << 20, "{} bytes", html.len());
    let d = page_data(&html);
    let summary = replay_summary(&shipped()).unwrap();
    let count = |topic: &str| {
        summary
            .topics
            .iter()
            .find(|t| t.topic == topic)
            .unwrap()
            .message_count as usize
    };
    for (key, topic) in [
        ("clearance", "/tf"),
        ("joints", "/joint_states"),
        ("tracking", "/tracking_error"),
    ] {
        let n = count(topic);
        let k = n.div_ceil(MAX_PLOT_POINTS).max(1);
        let s = &d[key];
        assert_eq!(s["recorded"], n, "{key}");
        assert_eq!(s["stride"], k, "{key}");
        assert_eq!(s["t"].as_array().unwrap().len(), n.div_ceil(k), "{key}");
        for series in s["series"].as_array().unwrap() {
            assert_eq!(series[1].as_array().unwrap().len(), n.div_ceil(k), "{key}");
        }
    }
    // 7 links, 6 joints planned and actual, the overall minimum first.
    assert_eq!(d["clearance"]["series"].as_array().unwrap().len(), 1 + 7);
    assert_eq!(d["joints"]["series"].as_array().unwrap().len(), 12);
    assert_eq!(d["replay"]["frames"].as_array().unwrap().len(), 7);
    assert_eq!(d["verdict"]["pass"], true);
    assert_eq!(d["complete"], true);
    assert_eq!(d["steps"][0]["id"], "S1");
    assert_eq!(d["paths"].as_array().unwrap().len(), 1);
    // The 3D replay at 25 Hz of the 100 Hz /tf.
    assert_eq!(d["replay"]["stride"], 4);
    assert_eq!(
        d["replay"]["t"].as_array().unwrap().len(),
        count("/tf").div_ceil(4)
    );
}

#[test]
fn the_plotted_clearance_never_falls_below_the_verdicts_exact_minimum() {
    // The verdict's minimum is exact below 50 mm over every physics step; the page samples
    // the recorded /tf, so its minimum is the verdict's or above, and close to it.
    let d = report_data(&shipped()).unwrap();
    let exact = d.verdict.as_ref().unwrap()["steps"][0]["clearance"]["min_m"]
        .as_f64()
        .unwrap();
    let plotted = d.clearance.series[0]
        .1
        .iter()
        .flatten()
        .copied()
        .fold(f64::INFINITY, f64::min);
    assert!(
        plotted >= exact - 2e-4 && plotted < exact + 5e-3,
        "plotted {plotted}, exact {exact}"
    );
}

#[test]
fn a_cut_recording_gives_a_page_that_says_so_and_replay_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = std::fs::read(shipped()).unwrap();
    let cut = dir.path().join("run.partial.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let out = trussclimb(
        &["replay", "run.partial.mcap", "--html", "cut.html"],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(2));
    let html = std::fs::read_to_string(dir.path().join("cut.html")).unwrap();
    let d = page_data(&html);
    assert_eq!(d["truncated"], true);
    assert_eq!(d["complete"], false);
    assert!(d["verdict"].is_null());
    assert!(d["steps"][0]["end"].is_null());
    let t_end = d["t_end"].as_f64().unwrap();
    assert!(t_end > 0.5 && t_end < 7.0, "{t_end}");
    assert!(!d["replay"]["t"].as_array().unwrap().is_empty());
}

#[test]
fn a_missing_recording_is_bad_input_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = trussclimb(&["replay", "nope.mcap", "--html", "x.html"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope.mcap"));
    assert!(!dir.path().join("x.html").exists());
}

#[test]
fn verify_html_and_the_suites_html_dir_write_pages_of_failing_runs_and_an_index() {
    let dir = tempfile::tempdir().unwrap();
    common::straight_plan(dir.path());
    let out = trussclimb(
        &[
            "verify",
            "paper-5d",
            "--plan",
            "straight.json",
            "--record",
            "s.mcap",
            "--html",
            "s.html",
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(1));
    let d = page_data(&std::fs::read_to_string(dir.path().join("s.html")).unwrap());
    assert_eq!(d["verdict"]["pass"], false);
    let runs = d["contacts"].as_array().unwrap();
    assert!(!runs.is_empty());
    // Each verdict contact's first time is a run's start, and its deepest point a run's point.
    for c in d["verdict"]["steps"][0]["contacts"].as_array().unwrap() {
        let t = c["first_time"].as_f64().unwrap();
        assert!(
            runs.iter()
                .any(|r| (r["t0"].as_f64().unwrap() - t).abs() < 1e-3),
            "no run at {t}"
        );
        let p: Vec<f64> = serde_json::from_value(c["point"].clone()).unwrap();
        assert!(runs.iter().any(|r| {
            let q: Vec<f64> = serde_json::from_value(r["point"].clone()).unwrap();
            p.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-4)
        }));
    }
    // The suite: a failing case gets a page (and its recording, under --html-dir).
    let out = trussclimb(
        &[
            "verify",
            "paper-5d",
            "--plan",
            "straight.json",
            "--html-dir",
            "pages",
        ],
        dir.path(),
    );
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let index = std::fs::read_to_string(dir.path().join("pages/index.html")).unwrap();
    assert!(index.contains("1 cases, 0 pass, 1 fail"), "{index}");
    let href = index
        .split("<a href=\"")
        .nth(1)
        .and_then(|s| s.split('"').next())
        .unwrap();
    assert!(href.ends_with(".html"), "{href}");
    let page = std::fs::read_to_string(dir.path().join("pages").join(href)).unwrap();
    assert_eq!(page_data(&page)["verdict"]["pass"], false);
    assert!(index.contains(".mcap\">mcap</a>"));
    // A passing case is listed, without a page.
    let out = trussclimb(
        &[
            "verify",
            "paper-5d",
            "--step",
            "S1",
            "--seeds",
            "1",
            "--html-dir",
            "ok",
        ],
        dir.path(),
    );
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let index = std::fs::read_to_string(dir.path().join("ok/index.html")).unwrap();
    assert!(index.contains("1 cases, 1 pass, 0 fail"), "{index}");
    assert!(index.contains("<td class=\"PASS\">PASS</td>") && !index.contains("<a href"));
    // --html names one page: not for a suite.
    let out = trussclimb(
        &["verify", "paper-5d", "--seeds", "1", "--html", "x.html"],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(2));
}
