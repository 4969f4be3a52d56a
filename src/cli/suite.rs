//! `trussclimb verify` as a suite: worlds (files, built-in names, directories, glob
//! patterns) × their steps and climbs × seeds, each (world, step or climb, seed) one *case*
//! with a stable id (`paper-5d/S1/seed3`, which is `verify paper-5d --step S1 --seed 3`).
//! Everything that is bad input is found before any case runs; the cases then run on `-j N`
//! threads, each printed whole when it ends, with JUnit and JSON Lines reports, a recording
//! per case and shards for job-array engines. The exit code is the worst case's.

use std::fs::File;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{Map, Value, json};

use super::html;
use super::recording::Recording;
use super::report::{self, CaseRecord, Header};
use super::shard;
use super::verify::{
    self, CaseInput, Monitor, PlanSource, VerifyArgs, check, create_recording, execute, obtain,
    summarise,
};
use super::{Select, load, print_json};
use trussclimb::plan::PlanOptions;
use trussclimb::plan::climb::{Warnings, plan_steps};
use trussclimb::robot::Robot;
use trussclimb::sim::SimConfig;
use trussclimb::world::{DEFAULT_WORLD, World, builtin_names};

/// The options that make `verify` a suite (with more than one world, a directory or a glob).
#[derive(Args, Debug, Clone, Default)]
pub struct SuiteArgs {
    /// Seeds to run each case with: a range `1..20` (both ends included), a list `1,3,5`, or
    /// both `1..4,9` [default: --seed].
    #[arg(long, value_name = "SEEDS", conflicts_with_all = ["plan", "seed"])]
    pub seeds: Option<String>,
    /// Worker threads running cases [default: the number of cores].
    #[arg(short = 'j', long = "jobs", value_name = "N")]
    pub jobs: Option<usize>,
    /// Write a JUnit XML report here: one testsuite per world, one testcase per case.
    #[arg(long, value_name = "FILE.xml")]
    pub junit: Option<PathBuf>,
    /// Stream one JSON object per finished case here, after a header line (flushed per case).
    #[arg(long, value_name = "FILE.jsonl")]
    pub jsonl: Option<PathBuf>,
    /// Record failing cases here, one MCAP file per case named by its id.
    #[arg(long, value_name = "DIR")]
    pub record_dir: Option<PathBuf>,
    /// Write a report page of each failing case here (`<case id>.html`) and an index.html
    /// of every case; failing cases are recorded here too unless --record-dir says where.
    #[arg(long, value_name = "DIR")]
    pub html_dir: Option<PathBuf>,
    /// With --record-dir: record every case, not only the failing ones.
    #[arg(long, requires = "record_dir")]
    pub record_all: bool,
    /// Run part i of n (0 ≤ i < n) of the cases, split by a stable hash of the case id
    /// [default: from TRUSSCLIMB_SHARD, a Slurm array task or a Kubernetes Indexed Job].
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// The number of shards of a Kubernetes Indexed Job (its JOB_COMPLETION_INDEX is the
    /// index) [default: TRUSSCLIMB_SHARDS].
    #[arg(long, value_name = "N")]
    pub shard_count: Option<usize>,
    /// Print the ids of the cases (of this shard) and exit without running them.
    #[arg(long)]
    pub list: bool,
}

impl SuiteArgs {
    fn any(&self) -> bool {
        self.seeds.is_some()
            || self.jobs.is_some()
            || self.junit.is_some()
            || self.jsonl.is_some()
            || self.record_dir.is_some()
            || self.html_dir.is_some()
            || self.shard.is_some()
            || self.shard_count.is_some()
            || self.list
    }
}

fn is_pattern(spec: &str) -> bool {
    spec.contains(['*', '?', '['])
}

/// Whether `verify` runs a suite: more than one world, a directory or a glob pattern of
/// worlds, or a suite option.
pub fn wanted(args: &VerifyArgs) -> bool {
    args.worlds.len() > 1
        || args
            .worlds
            .iter()
            .any(|w| is_pattern(w) || Path::new(w).is_dir())
        || args.suite.any()
}

/// The world files and built-in names the arguments name: a directory gives its `*.toml`
/// files, a glob pattern its matching files, both sorted; either matching nothing is bad
/// input.
fn expand_worlds(specs: &[String]) -> Result<Vec<String>> {
    if specs.is_empty() {
        return Ok(vec![DEFAULT_WORLD.to_string()]);
    }
    let mut out = Vec::new();
    for spec in specs {
        let matched: Vec<PathBuf> = if builtin_names().contains(&spec.as_str()) {
            out.push(spec.clone());
            continue;
        } else if Path::new(spec).is_dir() {
            let pattern = Path::new(&glob::Pattern::escape(spec)).join("*.toml");
            glob_files(&pattern.to_string_lossy(), spec)?
        } else if is_pattern(spec) {
            glob_files(spec, spec)?
        } else {
            out.push(spec.clone());
            continue;
        };
        if matched.is_empty() {
            bail!("{spec}: no world file (*.toml) matches");
        }
        out.extend(matched.iter().map(|p| p.display().to_string()));
    }
    Ok(out)
}

fn glob_files(pattern: &str, spec: &str) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for entry in glob::glob(pattern).with_context(|| format!("{spec}: not a glob pattern"))? {
        let path = entry.with_context(|| format!("{spec}: cannot read a match"))?;
        if path.is_file() {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

/// The most seeds a suite takes: a range typed with one digit too many is a mistake.
const MAX_SEEDS: u64 = 100_000;

/// `--seeds`: ranges `a..b` (inclusive) and single seeds, comma-separated; repeats dropped.
pub fn parse_seeds(text: &str) -> Result<Vec<u64>> {
    let bad = || format!("--seeds \"{text}\": not a range a..b, a list a,b,c or both");
    let mut seeds = Vec::new();
    for part in text.split(',').map(str::trim) {
        let (a, b) = match part.split_once("..") {
            Some((a, b)) => (a.trim(), b.trim().trim_start_matches('=')),
            None => (part, part),
        };
        let (a, b): (u64, u64) = (a.parse().with_context(bad)?, b.parse().with_context(bad)?);
        if b < a {
            bail!("--seeds \"{text}\": the range {part} is empty");
        }
        if b - a >= MAX_SEEDS || seeds.len() as u64 + (b - a) >= MAX_SEEDS {
            bail!("--seeds \"{text}\": more than {MAX_SEEDS} seeds");
        }
        for s in a..=b {
            if !seeds.contains(&s) {
                seeds.push(s);
            }
        }
    }
    Ok(seeds)
}

/// A world of the suite and its robot, loaded once for all its cases.
struct Loaded {
    world: World,
    robot: Robot,
}

/// One case: its id, its world (an index into the loaded worlds) and its plan's source.
struct Case {
    id: String,
    world: usize,
    source: PlanSource,
    /// Steps to plan and run: the longest cases start first, so no thread is left with one
    /// at the end.
    weight: usize,
}

/// The selections a world's cases verify: `--step` or `--climb` if given, else every step
/// and every climb of the world.
fn targets(world: &World, select: &Select) -> Vec<(String, Select)> {
    if select.step.is_some() || select.climb.is_some() {
        let id = select
            .step
            .clone()
            .or(select.climb.clone())
            .unwrap_or_default();
        return vec![(id, select.clone())];
    }
    let step = |id: &str| Select {
        step: Some(id.into()),
        climb: None,
    };
    let climb = |id: &str| Select {
        step: None,
        climb: Some(id.into()),
    };
    let steps = world.steps.iter().map(|s| (s.id.clone(), step(&s.id)));
    let climbs = world.climbs.iter().map(|c| (c.id.clone(), climb(&c.id)));
    steps.chain(climbs).collect()
}

/// Every case of the suite, in order: worlds as given, each world's steps then climbs, each
/// with every seed. Unknown steps and climbs, climbs that do not chain and case ids given
/// twice (two worlds of one name) are bad input.
fn build_cases(loaded: &[Loaded], args: &VerifyArgs, seeds: &[u64]) -> Result<Vec<Case>> {
    let mut cases = Vec::new();
    for (w, l) in loaded.iter().enumerate() {
        if let Some(path) = &args.plan {
            let source = verify::plan_source(
                Some(path),
                &args.import,
                &args.select,
                &l.world,
                &l.robot,
                0,
            )?;
            let name = path.file_name().unwrap_or_default().to_string_lossy();
            let step = args.select.step.as_ref().map(|s| format!("/{s}"));
            cases.push(Case {
                id: format!("{}/{name}{}", l.world.name, step.unwrap_or_default()),
                world: w,
                weight: 1,
                source,
            });
            continue;
        }
        let targets = targets(&l.world, &args.select);
        if targets.is_empty() {
            bail!(
                "{}: the world has no [[steps]] and no [[climbs]]",
                l.world.path
            );
        }
        for (name, select) in targets {
            for &seed in seeds {
                let source =
                    verify::plan_source(None, &args.import, &select, &l.world, &l.robot, seed)?;
                let weight = match &source {
                    PlanSource::Planned { sel, .. } => sel.reqs.len(),
                    PlanSource::File { .. } => 1,
                };
                cases.push(Case {
                    id: format!("{}/{name}/seed{seed}", l.world.name),
                    world: w,
                    source,
                    weight,
                });
            }
        }
    }
    let mut ids: Vec<&str> = cases.iter().map(|c| c.id.as_str()).collect();
    ids.sort_unstable();
    if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
        bail!(
            "case {} is given twice: two worlds named \"{}\" (or one world given twice)",
            w[0],
            w[0].split('/').next().unwrap_or_default()
        );
    }
    Ok(cases)
}

/// What every case shares.
struct Ctx<'a> {
    loaded: &'a [Loaded],
    opts: PlanOptions,
    cfg: SimConfig,
    record_dir: Option<PathBuf>,
    record_all: bool,
    record_trees: bool,
    html_dir: Option<PathBuf>,
    interrupt: Arc<AtomicBool>,
}

/// A finished case: its record and what it prints.
struct Finished {
    record: CaseRecord,
    /// The human report of its steps and switches.
    text: String,
    warnings: Vec<String>,
}

/// A case's reports, kept until it ends so that cases running together do not interleave.
#[derive(Default)]
struct CaseLog(String);

impl Monitor for CaseLog {
    fn report(&mut self, text: &str) {
        self.0.push_str(text);
    }
}

/// The report page of case `id` under `dir`: beside its recording's name, as `.html`.
fn case_page(dir: &Path, id: &str) -> PathBuf {
    case_recording(dir, id).with_extension("html")
}

/// The recording of case `id` under `dir`: the id's parts as folders, each made safe as a
/// file name, and `.mcap` after the last (`paper-5d/S1/seed3.mcap`).
fn case_recording(dir: &Path, id: &str) -> PathBuf {
    let mut path = dir.to_path_buf();
    let parts: Vec<&str> = id.split('/').collect();
    for (k, part) in parts.iter().enumerate() {
        let safe: String = part
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "._-".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let safe = if safe.chars().all(|c| c == '.') {
            "_".to_string()
        } else {
            safe
        };
        path.push(if k + 1 == parts.len() {
            format!("{safe}.mcap")
        } else {
            safe
        });
    }
    path
}

/// Runs one case; an error (bad input found only now, an I/O error) is its verdict, exit 2.
fn run_case(case: &Case, index: usize, ctx: &Ctx) -> Finished {
    let start = Instant::now();
    let l = &ctx.loaded[case.world];
    let mut warnings = Warnings::default();
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        try_case(case, l, ctx, &mut warnings)
    }));
    let (exit_code, failures, verdict, text) = match outcome {
        Ok(Ok(done)) => done,
        Ok(Err(e)) => error_outcome(l, format!("{e:#}")),
        Err(_) => error_outcome(l, "internal error: the case panicked".into()),
    };
    let reasons = report::reasons(&failures);
    Finished {
        record: CaseRecord {
            id: case.id.clone(),
            index,
            suite: l.world.name.clone(),
            exit_code,
            reasons,
            failures: failures.into_iter().map(|f| f.detail).collect(),
            wall_time_s: start.elapsed().as_secs_f64(),
            verdict,
        },
        text,
        warnings: warnings.0.iter().map(|w| w.to_string()).collect(),
    }
}

type Outcome = (u8, Vec<report::Failure>, Map<String, Value>, String);

fn error_outcome(l: &Loaded, message: String) -> Outcome {
    let verdict =
        json!({"pass": false, "world": l.world.path, "robot": l.robot.name, "error": message});
    let failure = report::Failure {
        reason: "error",
        detail: message.clone(),
    };
    let map = verdict.as_object().cloned().unwrap_or_default();
    (2, vec![failure], map, format!("  error: {message}\n"))
}

/// The stages of [`verify`] for one case, quietly: plan (a failure is the case's verdict,
/// exit 1), check, execute, summarise; recorded under `--record-dir` when it fails (or with
/// `--record-all`), else the recording is discarded.
fn try_case(case: &Case, l: &Loaded, ctx: &Ctx, warnings: &mut Warnings) -> Result<Outcome> {
    let input = CaseInput {
        world: &l.world,
        robot: &l.robot,
        opts: &ctx.opts,
        source: &case.source,
        record_trees: ctx.record_trees,
    };
    let obtained = match obtain(&input, |sel, seed| {
        let chained = sel.climb.is_some();
        plan_steps(
            &l.world, &l.robot, &sel.reqs, chained, &ctx.opts, seed, warnings,
        )
    }) {
        Ok(o) => o,
        Err(e) => {
            let detail = format!("NO PLAN: {e}");
            let verdict = json!({"pass": false, "world": l.world.path, "robot": l.robot.name, "error": e.to_string()});
            let f = report::Failure {
                reason: "no plan",
                detail: detail.clone(),
            };
            let map = verdict.as_object().cloned().unwrap_or_default();
            return Ok((1, vec![f], map, format!("  {detail}\n")));
        }
    };
    let checked = check(&input, &obtained.plan, &ctx.cfg)?;
    let path = ctx.record_dir.as_ref().map(|d| case_recording(d, &case.id));
    let mut rec = match &path {
        Some(p) => create_recording(p, &input, &checked, ctx.interrupt.clone())?,
        None => Recording::disabled(&l.robot),
    };
    rec.trees = obtained.trees;
    let mut log = CaseLog::default();
    let executed = execute(
        &input,
        &checked,
        &ctx.cfg,
        &mut rec,
        &mut log,
        &ctx.interrupt,
    )?;
    let summary = summarise(&input, &checked, &executed);
    let mut verdict = summary.doc.as_object().cloned().unwrap_or_default();
    let keep = path.is_some() && (!summary.pass || ctx.record_all);
    let recording = if !keep {
        rec.discard()?;
        None
    } else if executed.interrupted {
        // Interrupted: the recording stays as its .partial.mcap, never under its final name.
        rec.finish(&summary.recorded_verdict).ok()
    } else {
        Some(rec.finish(&summary.recorded_verdict)?)
    };
    if let (Some(dir), Some(p), false) = (&ctx.html_dir, &recording, summary.pass) {
        html::write_page(p, &case_page(dir, &case.id))?;
    }
    verdict.insert(
        "recording".into(),
        json!(recording.map(|p| p.display().to_string())),
    );
    let failures = report::failures(&executed, checked.steps.len(), &ctx.cfg);
    Ok((u8::from(!summary.pass), failures, verdict, log.0))
}

/// Where finished cases go: the JSON Lines file (a line per case, flushed), stdout (each
/// case whole), the progress bar, and the records for the reports at the end.
struct Sink {
    jsonl: Option<(PathBuf, File)>,
    bar: ProgressBar,
    json_out: bool,
    failed: usize,
    records: Vec<CaseRecord>,
    error: Option<anyhow::Error>,
}

impl Sink {
    fn new(jsonl: Option<&Path>, header: &Header, json_out: bool) -> Result<Sink> {
        let jsonl = match jsonl {
            Some(p) => {
                let mut f =
                    File::create(p).with_context(|| format!("cannot write {}", p.display()))?;
                writeln!(f, "{}", serde_json::to_string(header)?)
                    .with_context(|| format!("cannot write {}", p.display()))?;
                Some((p.to_path_buf(), f))
            }
            None => None,
        };
        let bar = ProgressBar::new(header.cases.len() as u64);
        bar.set_style(
            ProgressStyle::with_template("{bar:30} cases: {msg} [{elapsed_precise}, {eta} left]")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        let sink = Sink {
            jsonl,
            bar,
            json_out,
            failed: 0,
            records: Vec::new(),
            error: None,
        };
        sink.count();
        Ok(sink)
    }

    fn count(&self) {
        let done = self.records.len() as u64;
        let left = self.bar.length().unwrap_or(0).saturating_sub(done);
        self.bar.set_message(format!(
            "{} done, {} failed, {left} left",
            done, self.failed
        ));
    }

    /// Takes a finished case: its JSON line written and flushed in one write, its report
    /// printed whole.
    fn finish(&mut self, f: Finished) {
        if let Some((path, file)) = &mut self.jsonl {
            let line = serde_json::to_string(&f.record).map(|l| l + "\n");
            let written = line
                .map_err(anyhow::Error::new)
                .and_then(|l| Ok(file.write_all(l.as_bytes())?));
            if let Err(e) = written {
                self.error
                    .get_or_insert(e.context(format!("cannot write {}", path.display())));
            }
        }
        let (r, json_out) = (&f.record, self.json_out);
        self.bar.suspend(|| {
            for w in &f.warnings {
                eprintln!("warning: {}: {w}", r.id);
            }
            if !json_out {
                print_case(r, &f.text);
            }
        });
        self.failed += usize::from(f.record.exit_code != 0);
        self.records.push(f.record);
        self.bar.inc(1);
        self.count();
    }
}

/// A case's line, and its report indented below it when it did not pass.
fn print_case(r: &CaseRecord, text: &str) {
    let verdict = match r.exit_code {
        0 => "PASS",
        1 => "FAIL",
        _ => "ERROR",
    };
    let why = if r.reasons.is_empty() {
        String::new()
    } else {
        format!(": {}", r.reasons.join(", "))
    };
    println!("{verdict} {} ({:.2} s){why}", r.id, r.wall_time_s);
    if r.exit_code != 0 {
        for line in text.lines() {
            println!("  {line}");
        }
        if let Some(Value::String(p)) = r.verdict.get("recording") {
            println!("  recorded {p}");
        }
    }
}

/// The worlds of the suite, loaded (bad input: exit 2 before anything runs).
fn load_worlds(args: &VerifyArgs) -> Result<Vec<Loaded>> {
    let specs = match &args.plan {
        Some(p) => vec![
            verify::world_spec(args.worlds.first().map(String::as_str), Some(p))
                .unwrap_or(DEFAULT_WORLD.into()),
        ],
        None => expand_worlds(&args.worlds)?,
    };
    specs
        .into_iter()
        .map(|s| {
            let (world, robot) = load(&Some(s))?;
            Ok(Loaded { world, robot })
        })
        .collect()
}

/// Options that belong to one run, not to a suite, and a suite's files that cannot be
/// written: bad input before anything runs.
fn check_options(args: &VerifyArgs) -> Result<()> {
    if args.record.is_some() {
        bail!("--record names one recording; a suite records each case under --record-dir DIR");
    }
    if args.html.is_some() {
        bail!("--html names one page; a suite writes a page per failing case under --html-dir DIR");
    }
    if args.plan.is_some() && args.worlds.len() > 1 {
        bail!("--plan verifies one plan in one world; name at most one world");
    }
    if args.suite.jobs == Some(0) {
        bail!("-j/--jobs must be at least 1");
    }
    if let Some(dir) = &args.suite.record_dir {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the record directory {}", dir.display()))?;
    }
    if let Some(dir) = &args.suite.html_dir {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the HTML directory {}", dir.display()))?;
    }
    if let Some(p) = &args.suite.junit {
        let dir = p.parent().filter(|d| !d.as_os_str().is_empty());
        if dir.is_some_and(|d| !d.is_dir()) {
            bail!("--junit {}: its folder does not exist", p.display());
        }
    }
    Ok(())
}

/// `trussclimb verify` as a suite.
pub fn run(args: &VerifyArgs) -> Result<ExitCode> {
    check_options(args)?;
    let opts = args.planner.options()?;
    let seeds = match &args.suite.seeds {
        Some(s) => parse_seeds(s)?,
        None => vec![args.planner.seed],
    };
    let loaded = load_worlds(args)?;
    let all = build_cases(&loaded, args, &seeds)?;
    let env = |k: &str| std::env::var(k).ok();
    let (shard, from) = shard::resolve(args.suite.shard.as_deref(), args.suite.shard_count, &env)?;
    let all_ids: Vec<&str> = all.iter().map(|c| c.id.as_str()).collect();
    let mine: Vec<(usize, &Case)> = all
        .iter()
        .enumerate()
        .filter(|(_, c)| shard.holds(&c.id))
        .collect();
    if args.suite.list {
        for (_, c) in &mine {
            println!("{}", c.id);
        }
        return Ok(ExitCode::SUCCESS);
    }
    if shard != shard::WHOLE {
        eprintln!(
            "shard {shard} (from {}): {} of {} cases",
            from.describe(),
            mine.len(),
            all.len()
        );
    }
    let header = Header::new(
        shard,
        &all_ids,
        mine.iter().map(|(_, c)| c.id.clone()).collect(),
    );
    let mut sink = Sink::new(args.suite.jsonl.as_deref(), &header, args.json)?;
    let ctx = Ctx {
        loaded: &loaded,
        opts,
        cfg: verify::sim_config(&opts),
        record_dir: args
            .suite
            .record_dir
            .clone()
            .or_else(|| args.suite.html_dir.clone()),
        record_all: args.suite.record_all,
        record_trees: args.record_trees,
        html_dir: args.suite.html_dir.clone(),
        interrupt: verify::interrupt_flag(),
    };
    let threads = args
        .suite
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let start = Instant::now();
    run_all(&mine, &ctx, threads, &mut sink)?;
    sink.bar.finish_and_clear();
    finish(args, sink, &ctx, threads, start)
}

/// Runs the cases on `threads` workers, longest first; each finished case goes to the sink.
fn run_all(cases: &[(usize, &Case)], ctx: &Ctx, threads: usize, sink: &mut Sink) -> Result<()> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("cannot start the worker threads")?;
    let mut order: Vec<&(usize, &Case)> = cases.iter().collect();
    order.sort_by_key(|(_, c)| std::cmp::Reverse(c.weight));
    let sink = Mutex::new(sink);
    pool.scope_fifo(|s| {
        for (index, case) in order {
            let sink = &sink;
            s.spawn_fifo(move |_| {
                if ctx.interrupt.load(Ordering::SeqCst) {
                    return;
                }
                let finished = run_case(case, *index, ctx);
                if let Ok(mut sink) = sink.lock() {
                    sink.finish(finished);
                }
            });
        }
    });
    Ok(())
}

/// The reports and the summary after the run; the exit code is the worst case's (1 at least
/// when interrupted).
fn finish(
    args: &VerifyArgs,
    sink: Sink,
    ctx: &Ctx,
    threads: usize,
    start: Instant,
) -> Result<ExitCode> {
    let Sink {
        mut records, error, ..
    } = sink;
    if let Some(e) = error {
        return Err(e);
    }
    records.sort_by_key(|r| r.index);
    if let Some(path) = &args.suite.junit {
        report::write_junit(path, &records)?;
    }
    if let Some(dir) = &args.suite.html_dir {
        let index = html::write_index(dir, &records, |id| case_page(dir, id))?;
        if !args.json {
            println!("report pages: {}", index.display());
        }
    }
    let interrupted = ctx.interrupt.load(Ordering::SeqCst);
    let mut code = report::worst(&records);
    if interrupted {
        code = code.max(1);
    }
    let wall = start.elapsed().as_secs_f64();
    if args.json {
        print_json(
            &json!({"pass": code == 0, "exit_code": code, "interrupted": interrupted,
            "threads": threads, "wall_time_s": wall, "summary": report::summary_json(&records),
            "cases": records}),
        );
    } else {
        println!();
        print!("{}", report::summary_text(&records));
        println!(
            "{}: {} of {} cases pass in {wall:.1} s on {threads} threads{}",
            if code == 0 { "PASS" } else { "FAIL" },
            records.iter().filter(|r| r.exit_code == 0).count(),
            records.len(),
            if interrupted { " (interrupted)" } else { "" }
        );
    }
    Ok(ExitCode::from(code))
}
