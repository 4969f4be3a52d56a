//! `trussclimb bench --runs 2 --json paper-5d` prints one JSON document carrying every
//! figure of Table 1, the paper's row and ratio, the time split and the rrt baseline.
//! No timing is asserted, only presence, types and internal consistency.

use std::process::Command;

use serde_json::Value;

fn has_summary(v: &Value, key: &str) {
    for s in ["median", "mean", "p95"] {
        assert!(v[key][s].is_number(), "{key}.{s} missing or null in {v}");
    }
    let (m, p) = (v[key]["median"].as_f64(), v[key]["p95"].as_f64());
    assert!(m <= p, "{key}: median above p95");
}

#[test]
fn bench_json_has_every_table1_field_for_both_planners_and_the_rrt_baseline() {
    let out = Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .args(["bench", "paper-5d", "--runs", "2", "--json"])
        .output()
        .expect("run trussclimb");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: Value = serde_json::from_slice(&out.stdout).expect("one JSON document on stdout");
    assert_eq!(doc["format"], "trussclimb.bench/1");
    assert_eq!(doc["runs_per_planner"], 2);
    for k in ["nproc", "wall_time_s"] {
        assert!(doc[k].is_number(), "{k}");
    }
    let worlds = doc["worlds"].as_array().expect("worlds");
    assert_eq!(worlds.len(), 1);
    let w = &worlds[0];
    assert_eq!(w["robot"], "climbot5d");
    assert!(w["steps"].as_array().is_some_and(|s| !s.is_empty()));
    let planners = w["planners"].as_array().expect("planners");
    let names: Vec<_> = planners.iter().map(|p| p["planner"].as_str()).collect();
    assert_eq!(names, [Some("task"), Some("joint")]);
    for p in planners {
        assert_eq!(p["runs"], 2);
        assert!(p["successes"].as_u64().is_some_and(|s| s >= 1), "{p}");
        assert!(p["success_rate"].is_number());
        for k in [
            "planning_time_s",
            "iterations",
            "tree_nodes",
            "path_length_m",
            "raw_path_length_m",
            "state_checks",
        ] {
            has_summary(p, k);
        }
        assert!(p["state_checks_per_s"].is_number());
        for k in ["sampling", "nearest", "ik", "collision", "smoothing"] {
            assert!(p["time_split_mean_s"][k].is_number(), "time split {k}");
        }
        // The paper's Table 1 row for Climbot-5D, and our median over it.
        assert_eq!(p["paper"]["planning_time_s"], 4.46);
        assert_eq!(p["paper"]["iterations"], 130.0);
        assert_eq!(p["paper"]["tree_nodes"], 104.0);
        assert_eq!(p["paper"]["path_length_m"], 2.93);
        for k in ["planning_time", "iterations", "tree_nodes", "path_length"] {
            let r = p["median_over_paper"][k].as_f64().expect(k);
            let ours = p[match k {
                "planning_time" => "planning_time_s",
                "path_length" => "path_length_m",
                _ => k,
            }]["median"]
                .as_f64()
                .unwrap();
            let paper = p["paper"][match k {
                "planning_time" => "planning_time_s",
                "path_length" => "path_length_m",
                _ => k,
            }]
            .as_f64()
            .unwrap();
            assert!((r - ours / paper).abs() <= 1e-12 * r.abs().max(1.0), "{k}");
        }
    }
    let b = &w["baseline"];
    assert_eq!(b["planner"], "rrt::dual_rrt_connect");
    assert_eq!(b["space"], "joint");
    assert!(b["extend_length_rad"].as_f64().is_some_and(|e| e > 0.0));
    assert_eq!(b["runs"], 2);
    for k in ["successes", "success_rate", "max_try"] {
        assert!(b[k].is_number(), "baseline {k}");
    }
    if b["successes"].as_u64() > Some(0) {
        has_summary(b, "planning_time_s");
        has_summary(b, "path_length_m");
        assert!(b["state_checks_per_s"].is_number());
    }
    for name in ["task", "joint"] {
        let r = &b["ours_over_theirs_median"][name];
        for k in ["planning_time", "success_rate", "path_length"] {
            assert!(r.get(k).is_some(), "ours_over_theirs_median.{name}.{k}");
        }
    }
}
