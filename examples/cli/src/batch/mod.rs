//! `matmip batch`: every material of a library, idempotent (a material
//! whose build key matches its manifest is skipped), all or nothing per
//! material, shardable over a farm's array tasks, with a JSON-lines event
//! log. docs/batch.md is the user's guide.

mod discover;
mod events;
mod key;
pub mod report;
mod shard;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use matmip::material::OutputSet;
use matmip::mip::Method;
use matmip::{Backend, Error, Result};

use crate::mips::{build_material, BuildArgs};
use discover::{discover, Entry};
use events::Events;
use key::{build_key, input_files, model_digest, Previous};
use shard::Shard;

#[derive(Args)]
pub struct BatchArgs {
    /// Folders searched for material folders (every folder `matmip mips` would load).
    roots: Vec<PathBuf>,
    /// A file naming material folders, one per line (relative to the file's folder).
    #[arg(long)]
    list: Option<PathBuf>,
    /// Output root: each material goes to OUT/<its path under its root>/.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    build: BuildArgs,
    /// Materials built at the same time (sharing one backend; peak memory
    /// grows with it).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..=256))]
    jobs: u16,
    /// Run only shard INDEX/COUNT (0-based) of the materials; by default
    /// read from the scheduler's environment (docs/batch.md).
    #[arg(long)]
    shard: Option<String>,
    /// The number of tasks, where the scheduler gives only the index
    /// (JOB_COMPLETION_INDEX, AWS_BATCH_JOB_ARRAY_INDEX).
    #[arg(long)]
    shard_count: Option<u64>,
    /// Append one JSON line per material event to this file.
    #[arg(long)]
    events: Option<PathBuf>,
    /// Rebuild materials whose outputs are up to date.
    #[arg(long)]
    force: bool,
    /// Print the summary as JSON on stdout (no progress bar).
    #[arg(long)]
    json: bool,
    /// No progress bar and no summary.
    #[arg(long, short)]
    quiet: bool,
}

/// How one material ended.
enum Outcome {
    Built,
    Skipped,
    Failed(Error),
    /// Not attempted: the run stopped (the backend could not be opened).
    Stopped,
}

/// What the workers share.
struct Run<'a> {
    args: &'a BatchArgs,
    method: Method,
    options: serde_json::Value,
    model: String,
    shard: Shard,
    events: Events,
    /// Opened when the first material needs building.
    backend: Mutex<Option<Arc<Backend>>>,
    /// Set when the backend cannot be opened: nothing more is started.
    fatal: Mutex<Option<Error>>,
    stop: AtomicBool,
}

impl Run<'_> {
    /// The shared backend, opened on first use. A failure to open it is the
    /// whole run's (it stops with that error), not a material's.
    fn backend(&self) -> Option<Arc<Backend>> {
        let mut slot = self.backend.lock().unwrap_or_else(|e| e.into_inner());
        if slot.is_none() && !self.stop.load(Ordering::SeqCst) {
            match self.args.build.open_backend(false) {
                Ok(b) => *slot = Some(Arc::new(b)),
                Err(e) => self.fail_all(e),
            }
        }
        slot.clone()
    }

    fn event(&self, kind: &str, entry: &Entry, mut fields: serde_json::Value) {
        fields["event"] = kind.into();
        fields["material"] = entry.name.clone().into();
        fields["source"] = entry.dir.to_string_lossy().into();
        fields["shard"] = self.shard.to_string().into();
        if let Err(e) = self.events.write(fields) {
            self.fail_all(e);
        }
    }

    fn fail_all(&self, e: Error) {
        self.stop.store(true, Ordering::SeqCst);
        let mut fatal = self.fatal.lock().unwrap_or_else(|e| e.into_inner());
        fatal.get_or_insert(e);
    }

    /// Builds `entry` unless its outputs are up to date.
    fn material(&self, entry: &Entry) -> Outcome {
        let started = Instant::now();
        let out = self.args.out.join(&entry.name);
        let previous = Previous::read(&out);
        let result = (|| -> Result<Outcome> {
            let inputs = input_files(&entry.maps, &previous.inputs)?;
            let key = build_key(&inputs, &self.options, &self.model);
            if !self.args.force
                && previous.batch_key.as_deref() == Some(key.as_str())
                && previous.files_present(&out)
            {
                return Ok(Outcome::Skipped);
            }
            let Some(backend) = self.backend() else {
                return Ok(Outcome::Stopped);
            };
            self.event("start", entry, serde_json::json!({}));
            // The parents are shared with other materials: made here, never
            // removed by a failed material's cleanup.
            if let Some(parent) = out.parent() {
                std::fs::create_dir_all(parent).map_err(|e| Error::output(parent, e))?;
            }
            let set = OutputSet::begin(&out)?;
            let mut extra = serde_json::Map::new();
            extra.insert("batch_key".into(), key.into());
            extra.insert("batch_name".into(), entry.name.clone().into());
            extra.insert(
                "inputs".into(),
                serde_json::to_value(&inputs).unwrap_or_default(),
            );
            let built = build_material(
                &entry.dir,
                set,
                &self.args.build,
                &self.method,
                &backend,
                extra,
                false,
                &mut |_, _| {},
            )?;
            self.event(
                "done",
                entry,
                serde_json::json!({"seconds": built.seconds, "files": built.files.len()}),
            );
            Ok(Outcome::Built)
        })();
        match result {
            Ok(Outcome::Skipped) => {
                self.event(
                    "skipped",
                    entry,
                    serde_json::json!({"reason": "up to date"}),
                );
                Outcome::Skipped
            }
            Ok(outcome) => outcome,
            Err(e) => {
                self.event(
                    "failed",
                    entry,
                    serde_json::json!({
                        "seconds": {"total": started.elapsed().as_secs_f64()},
                        "error": {"kind": format!("{:?}", e.kind()), "exit_code": crate::exit::code_of(e.kind()), "message": e.to_string()},
                    }),
                );
                Outcome::Failed(e)
            }
        }
    }
}

fn progress(visible: bool, len: usize) -> ProgressBar {
    if !visible {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} batch [{bar:30}] {pos}/{len} {elapsed} (ETA {eta}) {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar
}

/// Builds `mine` with `args.jobs` workers; returns each material's outcome,
/// in order.
fn run_workers(run: &Run, mine: &[Entry], bar: &ProgressBar) -> Vec<Outcome> {
    let next = AtomicUsize::new(0);
    let outcomes: Mutex<Vec<(usize, Outcome)>> = Mutex::new(vec![]);
    std::thread::scope(|scope| {
        for _ in 0..(run.args.jobs as usize).min(mine.len().max(1)) {
            scope.spawn(|| {
                while !run.stop.load(Ordering::SeqCst) {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(entry) = mine.get(i) else { break };
                    bar.set_message(entry.name.clone());
                    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        run.material(entry)
                    }))
                    .unwrap_or_else(|_| {
                        Outcome::Failed(Error::Internal(format!(
                            "a panic while building {}",
                            entry.dir.display()
                        )))
                    });
                    bar.inc(1);
                    outcomes
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .push((i, outcome));
                }
            });
        }
    });
    let mut outcomes = outcomes.into_inner().unwrap_or_else(|e| e.into_inner());
    outcomes.sort_by_key(|(i, _)| *i);
    outcomes.into_iter().map(|(_, o)| o).collect()
}

/// What a run did, for the summary.
struct Summary<'a> {
    found: usize,
    shard: Shard,
    materials: usize,
    built: usize,
    skipped: usize,
    failures: Vec<(&'a Entry, &'a Error)>,
    seconds: f64,
    device: Option<String>,
}

impl Summary<'_> {
    fn built_per_minute(&self) -> f64 {
        self.built as f64 / self.seconds.max(1e-9) * 60.0
    }

    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "found": self.found,
            "shard": self.shard.to_string(),
            "materials": self.materials,
            "built": self.built,
            "skipped": self.skipped,
            "failed": self.failures.len(),
            "seconds": self.seconds,
            "built_per_minute": self.built_per_minute(),
            "device": self.device,
            "failures": self.failures.iter().map(|(entry, e)| serde_json::json!({"material": entry.name, "source": entry.dir.to_string_lossy(), "kind": format!("{:?}", e.kind()), "message": e.to_string()})).collect::<Vec<_>>(),
        })
    }

    fn print(&self) {
        for (entry, e) in &self.failures {
            eprintln!("failed: {}: {e}", entry.name);
        }
        println!(
            "{} of {} materials in shard {}: {} built, {} skipped, {} failed in {:.1} s ({:.1} built per minute{})",
            self.materials,
            self.found,
            self.shard,
            self.built,
            self.skipped,
            self.failures.len(),
            self.seconds,
            self.built_per_minute(),
            self.device.as_ref().map(|b| format!(" on {b}")).unwrap_or_default()
        );
    }
}

/// Runs the batch; returns the exit code (0, or
/// [`crate::exit::BATCH_FAILURES`] when some materials failed).
pub fn run(args: &BatchArgs) -> Result<u8> {
    let started = Instant::now();
    if args.roots.is_empty() && args.list.is_none() {
        return Err(Error::InvalidArgument(
            "name material roots or give --list FILE".into(),
        ));
    }
    let method = args.build.method()?;
    let shard = Shard::resolve(args.shard.as_deref(), args.shard_count, &|name| {
        std::env::var(name).ok()
    })?;
    std::fs::create_dir_all(&args.out).map_err(|e| Error::output(&args.out, e))?;
    let found = discover(&args.roots, args.list.as_deref(), &args.out)?;
    let total = found.len();
    let mine: Vec<Entry> = found.into_iter().filter(|e| shard.owns(&e.name)).collect();
    let run = Run {
        args,
        options: args.build.output_options(),
        model: model_digest(&method),
        method,
        shard,
        events: Events::open(args.events.as_deref())?,
        backend: Mutex::new(None),
        fatal: Mutex::new(None),
        stop: AtomicBool::new(false),
    };
    let bar = progress(!args.quiet && !args.json, mine.len());
    let outcomes = run_workers(&run, &mine, &bar);
    bar.finish_and_clear();
    if let Some(e) = run.fatal.into_inner().unwrap_or_else(|e| e.into_inner()) {
        return Err(e);
    }
    let count = |f: fn(&Outcome) -> bool| outcomes.iter().filter(|o| f(o)).count();
    let summary = Summary {
        found: total,
        shard,
        materials: mine.len(),
        built: count(|o| matches!(o, Outcome::Built)),
        skipped: count(|o| matches!(o, Outcome::Skipped)),
        failures: mine
            .iter()
            .zip(&outcomes)
            .filter_map(|(entry, o)| match o {
                Outcome::Failed(e) => Some((entry, e)),
                _ => None,
            })
            .collect(),
        seconds: started.elapsed().as_secs_f64(),
        device: run
            .backend
            .into_inner()
            .unwrap_or_else(|e| e.into_inner())
            .map(|b| b.description()),
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&summary.json()).unwrap_or_default()
        );
    } else if !args.quiet {
        summary.print();
    }
    Ok(if summary.failures.is_empty() {
        0
    } else {
        crate::exit::BATCH_FAILURES
    })
}
