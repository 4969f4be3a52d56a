//! Shards of a suite for job-array engines: the i-th of n disjoint parts of the case list,
//! chosen by a stable hash of each case id, so the parts cover every case exactly once
//! whatever the order of the arguments. The index and count come from `--shard i/n` or the
//! environment of the engine that started the process.

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

/// Part `index` of `count` (0 ≤ index < count).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

/// The whole suite.
pub const WHOLE: Shard = Shard { index: 0, count: 1 };

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    fn new(index: usize, count: usize, what: &str) -> Result<Shard> {
        if count == 0 || index >= count {
            bail!("{what}: shard {index}/{count} is not one of 0/{count} … {count}-1/{count}");
        }
        Ok(Shard { index, count })
    }

    /// Parses `i/n`.
    pub fn parse(text: &str, what: &str) -> Result<Shard> {
        let (i, n) = text
            .split_once('/')
            .with_context(|| format!("{what}: \"{text}\" is not i/n (e.g. 0/4)"))?;
        let num = |s: &str| {
            s.trim()
                .parse::<usize>()
                .with_context(|| format!("{what}: \"{text}\" is not i/n (e.g. 0/4)"))
        };
        Shard::new(num(i)?, num(n)?, what)
    }

    /// Whether the case `id` belongs to this shard.
    pub fn holds(&self, id: &str) -> bool {
        (case_hash(id) % self.count as u64) as usize == self.index
    }
}

/// FNV-1a (64 bit) of the id's UTF-8 bytes, mixed by MurmurHash3's 64-bit finaliser so that
/// ids differing in one trailing character spread over all shards. Fixed forever: shards of
/// one suite made by different versions must agree.
pub fn case_hash(id: &str) -> u64 {
    let mut h = fnv1a(id.as_bytes());
    h ^= h >> 33;
    h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
    h ^= h >> 33;
    h = h.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
    h ^ (h >> 33)
}

/// FNV-1a, 64 bit.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Where the shard came from, for the message saying which part runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Source {
    Whole,
    Option,
    Matrix,
    Slurm,
    Kubernetes,
}

impl Source {
    pub fn describe(self) -> &'static str {
        match self {
            Source::Whole => "the whole suite",
            Source::Option => "--shard",
            Source::Matrix => "TRUSSCLIMB_SHARD",
            Source::Slurm => "SLURM_ARRAY_TASK_ID",
            Source::Kubernetes => "JOB_COMPLETION_INDEX",
        }
    }
}

/// The shard to run: `--shard i/n`; else `TRUSSCLIMB_SHARD=i/n` (a CI matrix); else a Slurm
/// job array's task (`SLURM_ARRAY_TASK_ID` − `SLURM_ARRAY_TASK_MIN`, divided by
/// `SLURM_ARRAY_TASK_STEP`, of `SLURM_ARRAY_TASK_COUNT`); else a Kubernetes Indexed Job's
/// `JOB_COMPLETION_INDEX` of `--shard-count` or `TRUSSCLIMB_SHARDS`; else the whole suite.
/// `env` looks a variable up (the process environment, or a test's).
pub fn resolve(
    option: Option<&str>,
    shard_count: Option<usize>,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<(Shard, Source)> {
    if let Some(s) = option {
        return Ok((Shard::parse(s, "--shard")?, Source::Option));
    }
    if let Some(s) = env("TRUSSCLIMB_SHARD") {
        return Ok((Shard::parse(&s, "TRUSSCLIMB_SHARD")?, Source::Matrix));
    }
    if let Some(id) = env("SLURM_ARRAY_TASK_ID") {
        return Ok((slurm(&id, env)?, Source::Slurm));
    }
    if let Some(index) = env("JOB_COMPLETION_INDEX") {
        let index = number(&index, "JOB_COMPLETION_INDEX")?;
        let count = match (shard_count, env("TRUSSCLIMB_SHARDS")) {
            (Some(n), _) => n,
            (None, Some(n)) => number(&n, "TRUSSCLIMB_SHARDS")?,
            (None, None) => bail!(
                "JOB_COMPLETION_INDEX is set: give the number of shards with --shard-count N or TRUSSCLIMB_SHARDS (the Job's completions)"
            ),
        };
        return Ok((
            Shard::new(index, count, "JOB_COMPLETION_INDEX")?,
            Source::Kubernetes,
        ));
    }
    if shard_count.is_some() {
        bail!(
            "--shard-count is the count of a Kubernetes Indexed Job: JOB_COMPLETION_INDEX is not set"
        );
    }
    Ok((WHOLE, Source::Whole))
}

fn number(text: &str, what: &str) -> Result<usize> {
    text.trim()
        .parse()
        .with_context(|| format!("{what}=\"{text}\" is not a non-negative integer"))
}

/// The shard of a Slurm array task: arrays `--array=A-B` or `A-B:S` number their tasks A,
/// A+S, …; the index is the task's position in that list.
fn slurm(id: &str, env: &dyn Fn(&str) -> Option<String>) -> Result<Shard> {
    let id = number(id, "SLURM_ARRAY_TASK_ID")?;
    let count = env("SLURM_ARRAY_TASK_COUNT")
        .context("SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not")?;
    let count = number(&count, "SLURM_ARRAY_TASK_COUNT")?;
    let min = match env("SLURM_ARRAY_TASK_MIN") {
        Some(m) => number(&m, "SLURM_ARRAY_TASK_MIN")?,
        None => 0,
    };
    let step = match env("SLURM_ARRAY_TASK_STEP") {
        Some(s) => number(&s, "SLURM_ARRAY_TASK_STEP")?.max(1),
        None => 1,
    };
    if id < min || (id - min) % step != 0 {
        bail!(
            "SLURM_ARRAY_TASK_ID={id} is not in an array from {min} in steps of {step}; use --array=0-N or --shard"
        );
    }
    Shard::new((id - min) / step, count, "SLURM_ARRAY_TASK_ID")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(vars: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let vars: Vec<(String, String)> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| vars.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone())
    }

    fn shard(option: Option<&str>, count: Option<usize>, vars: &[(&str, &str)]) -> Result<Shard> {
        resolve(option, count, &env(vars)).map(|(s, _)| s)
    }

    #[test]
    fn the_shard_comes_from_the_option_then_each_engine_in_turn() {
        let s = |index, count| Shard { index, count };
        assert_eq!(shard(None, None, &[]).unwrap(), WHOLE);
        assert_eq!(shard(Some("2/5"), None, &[]).unwrap(), s(2, 5));
        let slurm = [
            ("SLURM_ARRAY_TASK_ID", "7"),
            ("SLURM_ARRAY_TASK_MIN", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert_eq!(shard(None, None, &slurm).unwrap(), s(2, 4));
        assert_eq!(
            shard(Some("0/2"), None, &slurm).unwrap(),
            s(0, 2),
            "the option wins"
        );
        let mut stepped = slurm.to_vec();
        stepped.push(("SLURM_ARRAY_TASK_STEP", "2"));
        assert_eq!(shard(None, None, &stepped).unwrap(), s(1, 4));
        let k8s = [("JOB_COMPLETION_INDEX", "3")];
        assert_eq!(shard(None, Some(4), &k8s).unwrap(), s(3, 4));
        let k8s_env = [("JOB_COMPLETION_INDEX", "1"), ("TRUSSCLIMB_SHARDS", "3")];
        assert_eq!(shard(None, None, &k8s_env).unwrap(), s(1, 3));
        let matrix = [("TRUSSCLIMB_SHARD", "1/4"), ("SLURM_ARRAY_TASK_ID", "0")];
        assert_eq!(shard(None, None, &matrix).unwrap(), s(1, 4));
    }

    #[test]
    fn shards_out_of_range_or_half_given_are_errors() {
        for (option, count, vars) in [
            (Some("4/4"), None, vec![]),
            (Some("0/0"), None, vec![]),
            (Some("1"), None, vec![]),
            (Some("a/b"), None, vec![]),
            (None, None, vec![("JOB_COMPLETION_INDEX", "1")]),
            (None, Some(2), vec![("JOB_COMPLETION_INDEX", "2")]),
            (None, Some(2), vec![]),
            (None, None, vec![("SLURM_ARRAY_TASK_ID", "1")]),
            (
                None,
                None,
                vec![
                    ("SLURM_ARRAY_TASK_ID", "9"),
                    ("SLURM_ARRAY_TASK_COUNT", "4"),
                ],
            ),
            (None, None, vec![("TRUSSCLIMB_SHARD", "-1/4")]),
        ] {
            assert!(
                shard(option, count, &vars).is_err(),
                "{option:?} {count:?} {vars:?}"
            );
        }
    }

    #[test]
    fn the_case_hash_is_fixed() {
        // FNV-1a's published test vectors (the empty string and "a"), then the mixed hash of
        // one case id (computed independently with Python's integers): a change here would
        // re-deal every suite's shards.
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(case_hash("paper-5d/S1/seed1"), 0x397b_618e_e79a_cedc);
        let spread: std::collections::BTreeSet<u64> = (1..=40)
            .map(|k| case_hash(&format!("paper-5d/S1/seed{k}")) % 4)
            .collect();
        assert_eq!(
            spread.len(),
            4,
            "40 seeds of one step fall into all 4 shards"
        );
    }
}
