//! `matmip batch-report`: the event logs of one or more batch runs (a
//! farm's shards) merged into one report: per shard what was built, skipped
//! and failed, and every material whose last event is a failure or a start
//! that never ended (a killed task).

use std::collections::BTreeMap;
use std::path::PathBuf;

use clap::Args;
use matmip::{Error, Result};

#[derive(Args)]
pub struct BatchReportArgs {
    /// Event logs written by `matmip batch --events`.
    #[arg(required = true)]
    events: Vec<PathBuf>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    json: bool,
}

/// One shard's counts (over each material's last event).
#[derive(Default, serde::Serialize)]
struct ShardCounts {
    built: usize,
    skipped: usize,
    failed: usize,
    unfinished: usize,
    /// Seconds spent building (sum over built materials).
    build_seconds: f64,
    /// First and last event time.
    first: f64,
    last: f64,
}

/// A material whose last event is not a success.
#[derive(serde::Serialize)]
struct Problem {
    material: String,
    shard: String,
    status: &'static str,
    kind: String,
    message: String,
}

/// Each material's latest event across the logs `paths`, and per shard the
/// span of its events' times.
fn read_events(
    paths: &[PathBuf],
) -> Result<(
    BTreeMap<String, serde_json::Value>,
    BTreeMap<String, ShardCounts>,
)> {
    let mut last: BTreeMap<String, serde_json::Value> = BTreeMap::new();
    let mut shards: BTreeMap<String, ShardCounts> = BTreeMap::new();
    for path in paths {
        let text = std::fs::read_to_string(path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => Error::NotFound { path: path.clone() },
            _ => Error::decode(path, e),
        })?;
        for (n, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let event: serde_json::Value = serde_json::from_str(line).map_err(|e| {
                Error::decode(path, format!("line {}: not a JSON event: {e}", n + 1))
            })?;
            let (Some(material), Some(time)) = (event["material"].as_str(), event["time"].as_f64())
            else {
                continue;
            };
            let shard = shards
                .entry(event["shard"].as_str().unwrap_or("?").to_owned())
                .or_insert(ShardCounts {
                    first: time,
                    last: time,
                    ..ShardCounts::default()
                });
            shard.first = shard.first.min(time);
            shard.last = shard.last.max(time);
            let newer = last
                .get(material)
                .is_none_or(|e| e["time"].as_f64().unwrap_or(0.0) <= time);
            if newer {
                last.insert(material.to_owned(), event);
            }
        }
    }
    Ok((last, shards))
}

/// Counts each material's latest event into its shard; returns the
/// materials that failed or never finished.
fn tally(
    last: &BTreeMap<String, serde_json::Value>,
    shards: &mut BTreeMap<String, ShardCounts>,
) -> Vec<Problem> {
    let mut problems = vec![];
    for (material, event) in last {
        let shard = event["shard"].as_str().unwrap_or("?").to_owned();
        let counts = shards.entry(shard.clone()).or_default();
        let problem = |status, kind: &str, message: &str| Problem {
            material: material.clone(),
            shard: shard.clone(),
            status,
            kind: kind.to_owned(),
            message: message.to_owned(),
        };
        match event["event"].as_str() {
            Some("done") => {
                counts.built += 1;
                counts.build_seconds += event["seconds"]["total"].as_f64().unwrap_or(0.0);
            }
            Some("skipped") => counts.skipped += 1,
            Some("failed") => {
                counts.failed += 1;
                problems.push(problem(
                    "failed",
                    event["error"]["kind"].as_str().unwrap_or("?"),
                    event["error"]["message"].as_str().unwrap_or(""),
                ));
            }
            _ => {
                counts.unfinished += 1;
                problems.push(problem(
                    "unfinished",
                    "",
                    "started, never finished (the task was killed or is still running)",
                ));
            }
        }
    }
    problems
}

fn print_tables(shards: &BTreeMap<String, ShardCounts>, problems: &[Problem]) {
    println!("| shard | built | skipped | failed | unfinished | build s | built per minute |");
    println!("|---|---|---|---|---|---|---|");
    for (name, c) in shards {
        let span = (c.last - c.first).max(1e-9);
        println!(
            "| {name} | {} | {} | {} | {} | {:.1} | {:.1} |",
            c.built,
            c.skipped,
            c.failed,
            c.unfinished,
            c.build_seconds,
            c.built as f64 / span * 60.0
        );
    }
    let sum = |f: fn(&ShardCounts) -> usize| shards.values().map(f).sum::<usize>();
    println!(
        "| all | {} | {} | {} | {} | {:.1} | |",
        sum(|c| c.built),
        sum(|c| c.skipped),
        sum(|c| c.failed),
        sum(|c| c.unfinished),
        shards.values().map(|c| c.build_seconds).sum::<f64>()
    );
    if !problems.is_empty() {
        println!("\n| material | shard | status | kind | message |\n|---|---|---|---|---|");
        for p in problems {
            println!(
                "| {} | {} | {} | {} | {} |",
                p.material,
                p.shard,
                p.status,
                p.kind,
                p.message.replace('|', "\\|")
            );
        }
    }
}

pub fn run(args: &BatchReportArgs) -> Result<()> {
    let (last, mut shards) = read_events(&args.events)?;
    let problems = tally(&last, &mut shards);
    if args.json {
        let report =
            serde_json::json!({"materials": last.len(), "shards": shards, "problems": problems});
        println!(
            "{}",
            serde_json::to_string_pretty(&report).unwrap_or_default()
        );
    } else {
        print_tables(&shards, &problems);
    }
    Ok(())
}
