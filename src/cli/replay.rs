//! `trussclimb replay`: what a recording holds (topics, counts, verdict), for people and CI.
//! A truncated recording is read up to its last complete chunk, shown, and then reported as
//! bad input (exit 2). `--html` also writes its report page (a cut one's too).

use std::path::Path;
use std::process::ExitCode;

use anyhow::Result;

use super::print_json;
use trussclimb::record::replay_summary;

pub fn run(path: &Path, json_out: bool, html: Option<&Path>) -> Result<ExitCode> {
    let s = replay_summary(path)?;
    if let Some(out) = html {
        super::html::write_page(path, out)?;
        eprintln!("report page: {}", out.display());
    }
    if json_out {
        print_json(&serde_json::to_value(&s)?);
    } else {
        println!(
            "{}: {} messages in {} chunks{}{}",
            path.display(),
            s.message_count,
            s.chunk_count,
            if s.truncated {
                ", TRUNCATED (read up to the last complete chunk)"
            } else {
                ""
            },
            if s.complete {
                ""
            } else {
                ", not finished by the recorder (partial)"
            }
        );
        for t in &s.topics {
            println!(
                "  {:<20} {:>7} msgs  {:.3}..{:.3} s  {} ({})",
                t.topic,
                t.message_count,
                t.first_time_s,
                t.last_time_s,
                t.schema_name,
                t.message_encoding
            );
        }
        println!(
            "  attachments: {}",
            s.attachments
                .iter()
                .map(|a| a.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
        println!("  contacts: {}", s.contact_count);
        match s
            .verdict
            .as_ref()
            .and_then(|v| v.get("pass"))
            .and_then(|p| p.as_bool())
        {
            Some(true) => println!("  verdict: PASS"),
            Some(false) => println!("  verdict: FAIL"),
            None => println!("  verdict: none recorded"),
        }
    }
    if s.truncated {
        // Bad input (exit 2), but everything readable was read and shown above.
        eprintln!(
            "error: {} is truncated or corrupt{}: replayed up to its last complete chunk ({} messages)",
            path.display(),
            s.stopped_by
                .as_deref()
                .map(|w| format!(" ({w})"))
                .unwrap_or_default(),
            s.message_count
        );
        return Ok(ExitCode::from(2));
    }
    Ok(ExitCode::SUCCESS)
}
