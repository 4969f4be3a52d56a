//! Golden corpus: the plans and verdicts of every shipped world, held fixed.
//!
//! Every step of the four shipped worlds is planned and verified with seeds 1–5 in task and
//! joint space, and every world's climb C1 with seeds 1–3. Each plan is reduced to its
//! deterministic content (everything but `planning_time_s`, with the samples as a digest of
//! their exact bits plus the first and last sample in full) and each `verify --json` verdict to
//! everything but wall-clock fields; both must equal `tests/data/golden.json` exactly. A
//! refactor that changes one sample or one clearance by one bit fails here.
//!
//! After a change that is meant to alter plans or verdicts, regenerate the corpus with
//! `TRUSSCLIMB_GOLDEN_WRITE=1 cargo test --release --test golden` and review the diff.

use serde_json::{Map, Value, json};
use std::path::Path;
use std::process::Command;

const WORLDS: [&str; 4] = ["paper-5d", "paper-6d", "climb-5d", "climb-6d"];
const STEP_SEEDS: std::ops::RangeInclusive<u64> = 1..=5;
const CLIMB_SEEDS: std::ops::RangeInclusive<u64> = 1..=3;
const GOLDEN: &str = "tests/data/golden.json";

/// One golden case: the arguments that select it after the world.
struct Case {
    id: String,
    world: &'static str,
    args: Vec<String>,
}

fn cases() -> Vec<Case> {
    let mut out = Vec::new();
    for world in WORLDS {
        for space in ["task", "joint"] {
            for seed in STEP_SEEDS {
                out.push(Case {
                    id: format!("{world}/{space}/seed{seed}"),
                    world,
                    args: vec![
                        "--space".into(),
                        space.into(),
                        "--seed".into(),
                        seed.to_string(),
                    ],
                });
            }
        }
        for seed in CLIMB_SEEDS {
            out.push(Case {
                id: format!("{world}/C1/seed{seed}"),
                world,
                args: vec![
                    "--climb".into(),
                    "C1".into(),
                    "--seed".into(),
                    seed.to_string(),
                ],
            });
        }
    }
    out
}

fn run(args: &[&str], extra: &[String]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .args(args)
        .args(extra)
        .output()
        .expect("run trussclimb");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).expect("utf-8 stdout"),
    )
}

/// FNV-1a over the bits of every sample's time and joint values: equal iff every sample is
/// equal bit for bit (up to a 2⁻⁶⁴ collision).
fn samples_digest(samples: &[Value]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: f64| {
        for b in x.to_bits().to_le_bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    };
    for s in samples {
        eat(s["t"].as_f64().expect("sample t"));
        for q in s["q"].as_array().expect("sample q") {
            eat(q.as_f64().expect("joint value"));
        }
    }
    format!("{h:016x}")
}

fn plan_digest(plan: &Value) -> Value {
    let mut top = plan.as_object().expect("plan object").clone();
    let steps: Vec<Value> = top["steps"]
        .as_array()
        .expect("plan steps")
        .iter()
        .map(|s| {
            let mut s = s.as_object().expect("step object").clone();
            let samples = s.remove("samples").expect("samples");
            let samples = samples.as_array().expect("samples array");
            if let Some(Value::Object(stats)) = s.get_mut("stats") {
                stats.remove("planning_time_s");
            }
            s.insert("n_samples".into(), json!(samples.len()));
            s.insert("samples_fnv1a".into(), json!(samples_digest(samples)));
            s.insert("first_sample".into(), samples[0].clone());
            s.insert("last_sample".into(), samples[samples.len() - 1].clone());
            Value::Object(s)
        })
        .collect();
    top.insert("steps".into(), Value::Array(steps));
    Value::Object(top)
}

/// The verdict without the fields that depend on the wall clock or the output path.
fn verdict_digest(v: &mut Value) {
    match v {
        Value::Object(m) => {
            for k in ["wall_time_s", "realtime_factor", "recording"] {
                m.remove(k);
            }
            m.values_mut().for_each(verdict_digest);
        }
        Value::Array(a) => a.iter_mut().for_each(verdict_digest),
        _ => {}
    }
}

fn case_result(case: &Case, dir: &Path) -> Value {
    let plan_path = dir.join(format!("{}.json", case.id.replace('/', "_")));
    let rec_path = dir.join(format!("{}.mcap", case.id.replace('/', "_")));
    let plan_path_s = plan_path.to_str().unwrap();
    let (code, _) = run(&["plan", case.world, "--out", plan_path_s], &case.args);
    assert_eq!(code, 0, "{}: plan failed", case.id);
    let plan: Value =
        serde_json::from_str(&std::fs::read_to_string(&plan_path).unwrap()).expect("plan JSON");
    let (code, stdout) = run(
        &[
            "verify",
            case.world,
            "--json",
            "--record",
            rec_path.to_str().unwrap(),
        ],
        &case.args,
    );
    let mut verdict: Value = serde_json::from_str(&stdout).expect("verify JSON");
    verdict_digest(&mut verdict);
    json!({ "plan": plan_digest(&plan), "verify_exit": code, "verify": verdict })
}

/// Runs every case on all cores; results keyed by case id in case order.
fn corpus() -> Map<String, Value> {
    let dir = tempfile::tempdir().unwrap();
    let cases = cases();
    let workers = std::thread::available_parallelism().map_or(2, |n| n.get());
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut results: Vec<Option<Value>> = vec![None; cases.len()];
    let slots: Vec<std::sync::Mutex<&mut Option<Value>>> =
        results.iter_mut().map(std::sync::Mutex::new).collect();
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(case) = cases.get(i) else { break };
                    **slots[i].lock().unwrap() = Some(case_result(case, dir.path()));
                }
            });
        }
    });
    drop(slots);
    cases
        .iter()
        .zip(results)
        .map(|(c, r)| (c.id.clone(), r.expect("case ran")))
        .collect()
}

#[test]
fn every_shipped_plan_and_verdict_equals_the_golden_corpus() {
    let now = corpus();
    if std::env::var_os("TRUSSCLIMB_GOLDEN_WRITE").is_some() {
        let text = serde_json::to_string_pretty(&Value::Object(now)).unwrap() + "\n";
        std::fs::write(GOLDEN, text).unwrap();
        return;
    }
    let golden: Map<String, Value> =
        serde_json::from_str(&std::fs::read_to_string(GOLDEN).expect("golden corpus"))
            .expect("golden JSON");
    let ids: Vec<&String> = now.keys().collect();
    assert_eq!(
        ids,
        golden.keys().collect::<Vec<_>>(),
        "the case list changed"
    );
    let differing: Vec<&String> = now
        .iter()
        .filter(|(id, v)| golden.get(*id) != Some(v))
        .map(|(id, _)| id)
        .collect();
    for id in &differing {
        for part in ["plan", "verify_exit", "verify"] {
            if now[*id][part] != golden[*id][part] {
                eprintln!(
                    "{id}: {part} differs\n  golden: {}\n  now:    {}",
                    golden[*id][part], now[*id][part]
                );
            }
        }
    }
    assert!(
        differing.is_empty(),
        "{} cases differ: {differing:?}",
        differing.len()
    );
}
