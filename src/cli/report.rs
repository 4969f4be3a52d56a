//! The suite's reports: a finished case as one JSON Lines record, why it failed, JUnit XML,
//! the summary table, and `trussclimb report merge` of shard outputs.

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use quick_junit::{NonSuccessKind, Report, TestCase, TestCaseStatus, TestSuite};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value, json};

use super::shard::{Shard, fnv1a};
use super::verify::Executed;
use super::{print_json, write_atomic};
use trussclimb::sim::SimConfig;
use trussclimb::sim::contacts::Other;
use trussclimb::sim::verify::VerifyReport;

/// The `format` of a JSON Lines file's first line, its header.
pub const CASES_FORMAT: &str = "trussclimb.cases/1";

/// The first line of a suite's JSON Lines file: which shard of which case list it holds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Header {
    pub format: String,
    pub shard: Shard,
    /// Cases of the whole (unsharded) suite.
    pub total_cases: usize,
    /// FNV-1a of the whole suite's case ids, sorted, one per line: shards of one suite agree.
    pub case_list_fnv1a: String,
    /// The ids of this shard's cases, in suite order.
    pub cases: Vec<String>,
}

impl Header {
    pub fn new(shard: Shard, all_ids: &[&str], cases: Vec<String>) -> Header {
        let mut sorted = all_ids.to_vec();
        sorted.sort_unstable();
        Header {
            format: CASES_FORMAT.into(),
            shard,
            total_cases: all_ids.len(),
            case_list_fnv1a: format!("{:016x}", fnv1a(sorted.join("\n").as_bytes())),
            cases,
        }
    }
}

/// One finished case, as a line of `--jsonl`: its id, where it stands in the suite, its exit
/// code and why it failed, and every field of `verify --json` for that case.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CaseRecord {
    pub id: String,
    /// Position in the whole suite's case list.
    pub index: usize,
    /// The world's name: the JUnit testsuite.
    pub suite: String,
    /// 0 pass, 1 the check failed, 2 bad input or an error while running.
    pub exit_code: u8,
    /// Why it failed, one word each ("contact", "unsafe", "missed target", …), in order.
    pub reasons: Vec<String>,
    /// What failed, one line each: the contact's link, pole, time and depth, the UNSAFE
    /// disagreement, the missed target, the recording.
    pub failures: Vec<String>,
    pub wall_time_s: f64,
    #[serde(flatten)]
    pub verdict: Map<String, Value>,
}

/// Why a case failed: a reason (the summary's row) and the line that says what happened.
pub struct Failure {
    pub reason: &'static str,
    pub detail: String,
}

fn failure(reason: &'static str, detail: String) -> Failure {
    Failure { reason, detail }
}

/// Every way `r` (step `what`) failed its verdict (see docs/verification.md, the verdict).
fn step_failures(what: &str, r: &VerifyReport, cfg: &SimConfig, out: &mut Vec<Failure>) {
    if r.pass {
        return;
    }
    let before = out.len();
    for c in &r.contacts {
        let other = match &c.other {
            Other::Pole(id) => format!("pole {id}"),
            Other::Link(l) => format!("link {l}"),
        };
        let p = c.point;
        out.push(failure("contact", format!(
            "{what}: CONTACT {} vs {other} at t = {:.3}..{:.3} s, depth {:.1} mm at ({:.3}, {:.3}, {:.3}) m, {} physics steps",
            c.link, c.first_time, c.last_time, c.max_depth_m * 1e3, p.x, p.y, p.z, c.steps
        )));
    }
    if r.cross_check.unsafe_steps > 0 {
        out.push(failure("unsafe", format!(
            "{what}: UNSAFE: the planner judged free {} physics steps in which rapier found a contact or a clearance ≤ 0",
            r.cross_check.unsafe_steps
        )));
    }
    if r.contacts.is_empty() && r.clearance.min_m <= 0.0 {
        out.push(failure(
            "penetration",
            format!(
                "{what}: PENETRATION: clearance {:.2} mm ≤ 0 without a rapier contact",
                r.clearance.min_m * 1e3
            ),
        ));
    }
    for v in &r.joint_limit_violations {
        out.push(failure(
            "joint limit",
            format!(
                "{what}: JOINT LIMIT {}: {} plan samples outside [{:.2}°, {:.2}°], first at t = {:.3} s",
                v.joint,
                v.samples,
                v.lower_rad.to_degrees(),
                v.upper_rad.to_degrees(),
                v.first_time
            ),
        ));
    }
    for v in &r.rate_limit_violations {
        out.push(failure(
            "rate limit",
            format!("{what}: {}", super::trajectory::rate_violation_line(v)),
        ));
    }
    let t = &r.tracking;
    if t.final_position_error_m > cfg.final_position_tol
        || t.final_orientation_error_rad > cfg.final_orientation_tol
    {
        out.push(failure("missed target", format!(
            "{what}: MISSED TARGET: the swinging grasp frame ends {:.2} mm / {:.3}° from its foothold (pass ≤ {} mm, ≤ {}°)",
            t.final_position_error_m * 1e3,
            t.final_orientation_error_rad.to_degrees(),
            cfg.final_position_tol * 1e3,
            cfg.final_orientation_tol.to_degrees()
        )));
    }
    if out.len() == before {
        out.push(failure("fail", format!("{what}: FAIL")));
    }
}

/// Every way an executed case failed; empty when it passed. `selected` is how many steps
/// were to run.
pub fn failures(executed: &Executed, selected: usize, cfg: &SimConfig) -> Vec<Failure> {
    let mut out = Vec::new();
    for r in &executed.reports {
        step_failures(&format!("step {}", r.step), r, cfg, &mut out);
    }
    for s in executed.switches.iter().flatten().filter(|s| !s.pass) {
        let what = format!("switch {} -> {}", s.from_step, s.to_step);
        out.push(failure(
            "switch",
            format!(
                "{what}: FAIL: links move {:.3} mm / {:.4}° (worst {}), pass ≤ {} mm, ≤ {}°",
                s.max_link_jump_m * 1e3,
                s.max_link_rotation_jump_rad.to_degrees(),
                s.worst_link,
                cfg.final_position_tol * 1e3,
                cfg.final_orientation_tol.to_degrees()
            ),
        ));
        step_failures(&format!("{what} hold"), &s.hold, cfg, &mut out);
    }
    if executed.interrupted {
        out.push(failure("interrupted", "interrupted".into()));
    } else if executed.reports.len() < selected {
        out.push(failure(
            "not run",
            format!(
                "{} of {selected} steps not run: the climb stops at a failure",
                selected - executed.reports.len()
            ),
        ));
    }
    out
}

/// The distinct reasons of `failures`, in order.
pub fn reasons(failures: &[Failure]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for f in failures {
        if !out.iter().any(|r| r == f.reason) {
            out.push(f.reason.to_string());
        }
    }
    out
}

/// JUnit XML: one `testsuite` per world (in order of first appearance), one `testcase` per
/// case with its wall time; a failed case's `<failure>` (an error's `<error>`) carries its
/// reasons as the type, its first failure as the message and every failure line, with the
/// recording's path, as the text.
pub fn junit(records: &[CaseRecord]) -> Report {
    let mut suites: Vec<TestSuite> = Vec::new();
    for r in records {
        let suite = match suites.iter().position(|s| s.name.as_str() == r.suite) {
            Some(k) => &mut suites[k],
            None => {
                suites.push(TestSuite::new(r.suite.as_str()));
                suites.last_mut().expect("just pushed")
            }
        };
        let mut case = TestCase::new(r.id.as_str(), status(r));
        case.set_classname(r.suite.as_str());
        case.set_time(Duration::from_secs_f64(r.wall_time_s.max(0.0)));
        suite.add_test_case(case);
        let time = suite.time.unwrap_or_default() + Duration::from_secs_f64(r.wall_time_s.max(0.0));
        suite.set_time(time);
    }
    let mut report = Report::new("trussclimb verify");
    let total: Duration = suites.iter().filter_map(|s| s.time).sum();
    report.set_time(total);
    report.add_test_suites(suites);
    report
}

fn status(r: &CaseRecord) -> TestCaseStatus {
    let kind = match r.exit_code {
        0 => return TestCaseStatus::success(),
        1 => NonSuccessKind::Failure,
        _ => NonSuccessKind::Error,
    };
    let mut s = TestCaseStatus::non_success(kind);
    s.set_type(r.reasons.join(", "));
    s.set_message(r.failures.first().cloned().unwrap_or_else(|| "FAIL".into()));
    let mut text = r.failures.join("\n");
    if let Some(Value::String(p)) = r.verdict.get("recording") {
        let _ = write!(text, "\nrecording: {p}");
    }
    s.set_description(text);
    s
}

/// Writes the JUnit XML of `records` to `path` atomically.
pub fn write_junit(path: &Path, records: &[CaseRecord]) -> Result<()> {
    let xml = junit(records)
        .to_string()
        .context("cannot serialise the JUnit report")?;
    write_atomic(path, xml.as_bytes())
}

/// The suite's outcome in numbers: cases, passed, failed by reason, slowest.
pub fn summary_json(records: &[CaseRecord]) -> Value {
    let mut by_reason: BTreeMap<&str, usize> = BTreeMap::new();
    for r in records {
        for reason in &r.reasons {
            *by_reason.entry(reason).or_default() += 1;
        }
    }
    let mut slowest: Vec<&CaseRecord> = records.iter().collect();
    slowest.sort_by(|a, b| b.wall_time_s.total_cmp(&a.wall_time_s));
    json!({
        "cases": records.len(),
        "passed": records.iter().filter(|r| r.exit_code == 0).count(),
        "failed": records.iter().filter(|r| r.exit_code == 1).count(),
        "errors": records.iter().filter(|r| r.exit_code > 1).count(),
        "failed_by_reason": by_reason,
        "slowest": slowest.iter().take(5).map(|r| json!({"id": r.id, "wall_time_s": r.wall_time_s})).collect::<Vec<_>>(),
    })
}

/// The summary as a table.
pub fn summary_text(records: &[CaseRecord]) -> String {
    let s = summary_json(records);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<32} {:>6}\n{:<32} {:>6}\n{:<32} {:>6}\n{:<32} {:>6}",
        "cases",
        s["cases"],
        "passed",
        s["passed"],
        "failed",
        s["failed"],
        "errors (exit 2)",
        s["errors"]
    );
    if let Some(by) = s["failed_by_reason"].as_object().filter(|m| !m.is_empty()) {
        let _ = writeln!(out, "failed by reason (cases)");
        for (reason, n) in by {
            let _ = writeln!(out, "  {reason:<30} {n:>6}");
        }
    }
    let _ = writeln!(out, "slowest (wall time)");
    for r in s["slowest"].as_array().into_iter().flatten() {
        let _ = writeln!(
            out,
            "  {:<30} {:>6.2} s",
            r["id"].as_str().unwrap_or_default(),
            r["wall_time_s"].as_f64().unwrap_or_default()
        );
    }
    out
}

/// The worst exit code of `records` (0 when there are none).
pub fn worst(records: &[CaseRecord]) -> u8 {
    records.iter().map(|r| r.exit_code).max().unwrap_or(0)
}

/// One shard's JSON Lines file: its header and its case records, every line checked.
fn read_shard(path: &Path) -> Result<(Header, Vec<CaseRecord>)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let (_, first) = lines.next().with_context(|| {
        format!(
            "{}: empty; a suite's --jsonl starts with its header",
            path.display()
        )
    })?;
    let header: Header = serde_json::from_str(first)
        .ok()
        .filter(|h: &Header| h.format == CASES_FORMAT)
        .with_context(|| {
            format!(
                "{}:1: not a {CASES_FORMAT} header (is it a suite's --jsonl?)",
                path.display()
            )
        })?;
    let records = lines
        .map(|(k, l)| {
            serde_json::from_str::<CaseRecord>(l)
                .with_context(|| format!("{}:{}: not a case record", path.display(), k + 1))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((header, records))
}

/// The shards of one suite, each once, every case of each with exactly one record.
fn check_shards(shards: &[(PathBuf, Header, Vec<CaseRecord>)]) -> Result<()> {
    let (p0, h0, _) = &shards[0];
    let mut seen: HashMap<usize, &Path> = HashMap::new();
    for (path, h, records) in shards {
        if h.shard.count != h0.shard.count
            || h.total_cases != h0.total_cases
            || h.case_list_fnv1a != h0.case_list_fnv1a
        {
            bail!(
                "{}: shard {} of a suite of {} cases ({}) is not of the suite of {} ({}, {} cases, shards of {})",
                path.display(),
                h.shard,
                h.total_cases,
                h.case_list_fnv1a,
                p0.display(),
                h0.case_list_fnv1a,
                h0.total_cases,
                h0.shard.count
            );
        }
        if let Some(other) = seen.insert(h.shard.index, path) {
            bail!(
                "shard {} is given twice: {} and {}",
                h.shard,
                other.display(),
                path.display()
            );
        }
        check_cases(path, h, records)?;
    }
    let missing: Vec<String> = (0..h0.shard.count)
        .filter(|i| !seen.contains_key(i))
        .map(|i| format!("{i}/{}", h0.shard.count))
        .collect();
    if !missing.is_empty() {
        bail!(
            "shard {} missing: the merge needs every shard of {}",
            missing.join(", "),
            h0.shard.count
        );
    }
    let listed: usize = shards.iter().map(|(_, h, _)| h.cases.len()).sum();
    if listed != h0.total_cases {
        bail!(
            "the shards list {listed} cases, the suite has {}",
            h0.total_cases
        );
    }
    Ok(())
}

/// One shard's records are its header's cases, each exactly once.
fn check_cases(path: &Path, h: &Header, records: &[CaseRecord]) -> Result<()> {
    let mut count: HashMap<&str, usize> = h.cases.iter().map(|c| (c.as_str(), 0)).collect();
    for r in records {
        match count.get_mut(r.id.as_str()) {
            None => bail!(
                "{}: case {} is not one of shard {}'s cases",
                path.display(),
                r.id,
                h.shard
            ),
            Some(n) if *n > 0 => bail!("{}: case {} is there twice", path.display(), r.id),
            Some(n) => *n = 1,
        }
    }
    if let Some(c) = h.cases.iter().find(|c| count[c.as_str()] == 0) {
        let missing = h.cases.iter().filter(|c| count[c.as_str()] == 0).count();
        bail!(
            "{}: case {c} has no result ({missing} of shard {}'s {} cases missing: the shard did not finish)",
            path.display(),
            h.shard,
            h.cases.len()
        );
    }
    Ok(())
}

/// `trussclimb report merge`: the shards' JSON Lines merged, checked for missing and
/// duplicated shards and cases (bad input, exit 2), summarised; the worst case's exit code.
pub fn merge(files: &[PathBuf], junit_out: Option<&Path>, json_out: bool) -> Result<ExitCode> {
    let mut shards = Vec::new();
    for f in files {
        let (h, records) = read_shard(f)?;
        shards.push((f.clone(), h, records));
    }
    if shards.is_empty() {
        bail!("report merge: no shard files given");
    }
    check_shards(&shards)?;
    let mut records: Vec<CaseRecord> = shards.into_iter().flat_map(|(_, _, r)| r).collect();
    records.sort_by_key(|r| r.index);
    if let Some(path) = junit_out {
        write_junit(path, &records)?;
    }
    let code = worst(&records);
    if json_out {
        print_json(
            &json!({"pass": code == 0, "exit_code": code, "summary": summary_json(&records), "cases": records}),
        );
    } else {
        print!("{}", summary_text(&records));
        println!(
            "{}: {} cases merged",
            if code == 0 { "PASS" } else { "FAIL" },
            records.len()
        );
    }
    Ok(ExitCode::from(code))
}
