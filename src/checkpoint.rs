//! `curio plan --checkpoint-every N` and `curio plan --resume DIR`: the run folder's
//! `checkpoint.bin` (the kernel's [`curio::Planner::checkpoint`] with this run's description in
//! its metadata), written atomically, and the command line a resumed run is rebuilt from.

use crate::CliError;
use crate::atomic::write_atomic;
use crate::run::{PlanArgs, Transfer, TreeFiles};
use clap::ValueEnum;
use curio::Profile;
use std::fs;
use std::path::{Path, PathBuf};

/// The checkpoint's file name inside a run folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";

/// Default `--checkpoint-every` on physical tasks: 10,000 samples, 10–60 s of search on
/// three-stack (with or without the arm), so a killed run loses at most that much, while a
/// checkpoint costs milliseconds: 0.68 MB, 5 ms to encode and 3 ms to write and fsync at 4,000
/// nodes (debug build, `adapters/rapier/tests/checkpoint_cost.rs`).
pub const DEFAULT_EVERY_PHYSICAL: u64 = 10_000;

/// The largest checkpoint `--resume` reads: far above any tree `--max-nodes` allows on the
/// largest task, and a bound on what a wrong path (a device, a huge file) makes curio read.
pub const MAX_CHECKPOINT_FILE: u64 = 16 << 30;

/// What a run is, as the command line gave it: everything a resumed run is rebuilt from (the
/// budget flags, `--threads` and `--checkpoint-every` may be given anew), plus what the run
/// folder records about the time before the checkpoint.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub struct Identity {
    /// The `curio` build that wrote the checkpoint.
    pub curio: String,
    /// Task name (empty with a scene file).
    pub task: String,
    /// The scene file's content.
    pub scene: Option<curio_rapier::run::SceneSource>,
    /// Master seed.
    #[serde(with = "curio::json_u64")]
    pub seed: u64,
    /// `--algo`.
    pub algo: String,
    /// `--curiosity`.
    pub curiosity: Option<String>,
    /// `--policy`.
    pub policy: Option<String>,
    /// `--profile`.
    pub profile: Profile,
    /// `--batch-size`.
    pub batch_size: Option<usize>,
    /// `--max-nodes`.
    pub max_nodes: usize,
    /// `--no-arm`.
    pub no_arm: bool,
    /// `--robot`.
    pub robot: Option<PathBuf>,
    /// `--load-nets` (recorded in run.json; the networks themselves are in the checkpoint).
    pub load_nets: Option<PathBuf>,
    /// `--transfer`.
    pub transfer: String,
    /// `--save-nets`.
    pub save_nets: Option<PathBuf>,
    /// `--tree`.
    pub tree: String,
    /// The interval this run checkpoints at (`--checkpoint-every`, or its default when the flag
    /// was not given): a resumed run keeps it unless `--checkpoint-every` is given again.
    pub checkpoint_every: u64,
    /// Wall time of the run before this checkpoint, in seconds.
    pub wall_s: f64,
    /// Bytes of the run folder's batches.jsonl the checkpoint covers (the file is appended to:
    /// [`crate::progress::BatchLog`]).
    pub batches_bytes: u64,
    /// [`curio::checkpoint::fnv1a64`] of those bytes.
    #[serde(with = "curio::json_u64")]
    pub batches_checksum: u64,
}

fn value_name<V: ValueEnum>(v: V) -> String {
    v.to_possible_value().map(|p| p.get_name().to_string()).unwrap_or_default()
}

impl Identity {
    /// The identity of the run `args` describes, `wall_s` seconds into it, whose batches.jsonl
    /// holds `batches` (length, checksum: [`crate::progress::BatchLog::flush`]).
    pub fn of(args: &PlanArgs, wall_s: f64, (batches_bytes, batches_checksum): (u64, u64)) -> Self {
        Self {
            curio: env!("CARGO_PKG_VERSION").into(),
            checkpoint_every: crate::run::checkpoint_every(args),
            task: args.task.clone(),
            scene: args.scene_source.clone(),
            seed: args.seed,
            algo: args.algo.clone(),
            curiosity: args.curiosity.clone(),
            policy: args.policy.clone(),
            profile: args.profile,
            batch_size: args.batch_size,
            max_nodes: args.max_nodes,
            no_arm: args.no_arm,
            robot: args.robot.clone(),
            load_nets: args.load_nets.clone(),
            transfer: value_name(args.transfer),
            save_nets: args.save_nets.clone(),
            tree: value_name(args.tree),
            wall_s,
            batches_bytes,
            batches_checksum,
        }
    }
}

/// What `--resume DIR` continues from: the command line rebuilt from the checkpoint, and the
/// checkpoint's bytes and recorded history.
pub struct Resume {
    /// The resumed run's arguments.
    pub args: PlanArgs,
    /// The checkpoint file's bytes.
    pub bytes: Vec<u8>,
    /// Wall time before the checkpoint.
    pub wall_s: f64,
    /// Bytes of batches.jsonl before the checkpoint, and their checksum.
    pub batches: (u64, u64),
}

/// Reads `dir`'s checkpoint and rebuilds the run's arguments from it, taking the budget,
/// `--threads` and `--checkpoint-every` from `given`. Reads only: a failure leaves the folder as
/// it was.
pub fn load(given: &PlanArgs, dir: &Path) -> Result<Resume, CliError> {
    use std::io::Read;
    let path = dir.join(CHECKPOINT_FILE);
    let fail = |m: String| CliError::Input(format!("cannot resume from '{}': {m}", dir.display()));
    if let Ok(text) = fs::read_to_string(dir.join("run.json"))
        && let Ok(run) = serde_json::from_str::<serde_json::Value>(&text)
        && run.get("solved") == Some(&serde_json::Value::Bool(true))
    {
        return Err(fail("the run is already solved".into()));
    }
    let mut bytes = Vec::new();
    let file = fs::File::open(&path).map_err(|e| fail(format!("{}: {e}", path.display())))?;
    file.take(MAX_CHECKPOINT_FILE + 1).read_to_end(&mut bytes).map_err(|e| fail(format!("{}: {e}", path.display())))?;
    if bytes.len() as u64 > MAX_CHECKPOINT_FILE {
        return Err(fail(format!("{} is larger than any checkpoint", path.display())));
    }
    let meta = curio::checkpoint::caller_meta(&bytes).map_err(|e| fail(e.to_string()))?;
    let id: Identity = serde_json::from_slice(meta).map_err(|e| fail(format!("its run description is unreadable: {e}")))?;
    if id.curio != env!("CARGO_PKG_VERSION") {
        return Err(fail(format!("it was written by curio {}, this is curio {}", id.curio, env!("CARGO_PKG_VERSION"))));
    }
    let log = dir.join(crate::progress::BATCHES_FILE);
    // The lines the checkpoint covers must be the ones it was written after: a file cut short or
    // changed since (another run into this folder) would give the resumed run another history.
    let mut lines = Vec::new();
    let file = fs::File::open(&log).map_err(|e| fail(format!("{}: {e}", log.display())))?;
    file.take(id.batches_bytes).read_to_end(&mut lines).map_err(|e| fail(format!("{}: {e}", log.display())))?;
    if (lines.len() as u64) < id.batches_bytes {
        return Err(fail(format!(
            "{} holds {} bytes, fewer than the {} the checkpoint covers",
            log.display(),
            lines.len(),
            id.batches_bytes
        )));
    }
    if curio::checkpoint::fnv1a64(&lines) != id.batches_checksum {
        return Err(fail(format!("{} has changed since the checkpoint was written", log.display())));
    }
    let transfer = Transfer::from_str(&id.transfer, false).map_err(|_| fail(format!("unknown transfer '{}'", id.transfer)))?;
    let tree = TreeFiles::from_str(&id.tree, false).map_err(|_| fail(format!("unknown tree files '{}'", id.tree)))?;
    let args = PlanArgs {
        task: id.task,
        scene: None,
        scene_source: id.scene,
        seed: id.seed,
        algo: id.algo,
        alpha: given.alpha,
        curiosity: id.curiosity,
        policy: id.policy,
        profile: id.profile,
        max_samples: given.max_samples,
        max_seconds: given.max_seconds,
        max_memory: given.max_memory,
        threads: given.threads,
        batch_size: id.batch_size,
        out: Some(dir.to_path_buf()),
        save_nets: id.save_nets,
        load_nets: id.load_nets,
        transfer,
        no_arm: id.no_arm,
        max_nodes: id.max_nodes,
        robot: id.robot,
        tree,
        checkpoint_every: given.checkpoint_every.or(Some(id.checkpoint_every)),
        resume: Some(dir.to_path_buf()),
    };
    Ok(Resume { args, bytes, wall_s: id.wall_s, batches: (id.batches_bytes, id.batches_checksum) })
}

/// Writes `bytes` as `dir`'s checkpoint: temporary file, fsync, rename, fsync of the folder, so
/// the folder holds the previous checkpoint or this one whenever the process dies.
pub fn write(dir: &Path, bytes: &[u8]) -> Result<(), CliError> {
    write_atomic(&dir.join(CHECKPOINT_FILE), bytes)
}

/// Removes a solved run's checkpoint (and stale temporary files), only once run.json holds the
/// plan: a kill before that leaves the checkpoint.
pub fn remove_if_solved(out: Option<&Path>, run: &curio_rapier::run::RunFile) {
    if let Some(dir) = out.filter(|_| run.solved) {
        remove(dir);
    }
}

/// Removes a finished run's checkpoint and any temporary file a killed write left behind.
fn remove(dir: &Path) {
    let _ = fs::remove_file(dir.join(CHECKPOINT_FILE));
    remove_stale(dir);
}

/// Removes temporary checkpoint files of writes that a killed process never finished.
pub fn remove_stale(dir: &Path) {
    let Ok(entries) = fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        if e.file_name().to_string_lossy().starts_with(".checkpoint.tmp-") {
            let _ = fs::remove_file(e.path());
        }
    }
}
