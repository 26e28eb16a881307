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

pub fn run(args: &BatchReportArgs) -> Result<()> {
    // The last event of each material, across every log, by time.
    let mut last: BTreeMap<String, serde_json::Value> = BTreeMap::new();
    let mut shards: BTreeMap<String, ShardCounts> = BTreeMap::new();
    for path in &args.events {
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
    let mut problems = vec![];
    for (material, event) in &last {
        let shard = event["shard"].as_str().unwrap_or("?").to_owned();
        let counts = shards.entry(shard.clone()).or_default();
        match event["event"].as_str() {
            Some("done") => {
                counts.built += 1;
                counts.build_seconds += event["seconds"]["total"].as_f64().unwrap_or(0.0);
            }
            Some("skipped") => counts.skipped += 1,
            Some("failed") => {
                counts.failed += 1;
                problems.push(Problem {
                    material: material.clone(),
                    shard,
                    status: "failed",
                    kind: event["error"]["kind"].as_str().unwrap_or("?").to_owned(),
                    message: event["error"]["message"].as_str().unwrap_or("").to_owned(),
                });
            }
            _ => {
                counts.unfinished += 1;
                problems.push(Problem {
                    material: material.clone(),
                    shard,
                    status: "unfinished",
                    kind: String::new(),
                    message: "started, never finished (the task was killed or is still running)"
                        .into(),
                });
            }
        }
    }
    if args.json {
        let report =
            serde_json::json!({"materials": last.len(), "shards": shards, "problems": problems});
        println!(
            "{}",
            serde_json::to_string_pretty(&report).unwrap_or_default()
        );
        return Ok(());
    }
    println!("| shard | built | skipped | failed | unfinished | build s | built per minute |");
    println!("|---|---|---|---|---|---|---|");
    for (name, c) in &shards {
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
        for p in &problems {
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
    Ok(())
}
