//! `curio plan --checkpoint-every N` and `--resume DIR` through the binary: a run stopped by a
//! smaller budget, by Ctrl-C or by `kill -9` at random moments (checkpoint writes included)
//! resumes to the plan, sample count and tree size of the uninterrupted run; a damaged or
//! foreign checkpoint is one error line, exit 2, and leaves the folder as it was.

mod common;

use common::{curio, one_error_line, run_json, tmp_in};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn tmp(name: &str) -> common::Tmp {
    tmp_in("curio-cli-ckpt-", name)
}

fn out_of(o: &std::process::Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// What a resumed run must reproduce: run.json's status, plan, samples, nodes, batches and best
/// node, and the bytes of batches.jsonl and tree.json (no file holds a wall time but run.json).
fn outcome(dir: &Path) -> Vec<serde_json::Value> {
    let r = run_json(dir);
    let mut v: Vec<serde_json::Value> = ["status", "plan", "samples", "nodes", "batches", "best"].iter().map(|k| r[*k].clone()).collect();
    for file in ["batches.jsonl", "tree.json"] {
        v.push(std::fs::read_to_string(dir.join(file)).unwrap_or_default().into());
    }
    v
}

/// Every file of `dir` with its bytes.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap()))
        .collect();
    v.sort();
    v
}

const BLOCKS: &[&str] = &["plan", "blocks-3", "--seed", "5", "--threads", "1", "--checkpoint-every", "128"];

#[test]
fn a_blocks_run_stopped_by_its_budget_resumes_to_the_uninterrupted_plan() {
    let full = tmp("full");
    let o = curio(&[BLOCKS, &["--out", full.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", out_of(&o));
    assert!(!full.join("checkpoint.bin").exists(), "a solved run keeps no checkpoint");
    let want = outcome(&full);
    let samples = want[2].as_u64().unwrap();
    assert!(samples > 384, "seed 5 needs more than three batches ({samples})");
    // Stops on a batch boundary, inside the second batch (a budget that shortens the last batch)
    // and half-way; resumed on 1 and 2 threads.
    for (stop, threads) in [(128, "1"), (200, "2"), (samples / 2, "1")] {
        let dir = tmp("part");
        let o = curio(&[BLOCKS, &["--max-samples", &stop.to_string(), "--out", dir.to_str().unwrap()]].concat());
        assert_eq!(o.status.code(), Some(1), "{}", out_of(&o));
        assert_eq!(run_json(&dir)["status"], "budget:samples");
        assert!(dir.join("checkpoint.bin").exists());
        let o = curio(&["plan", "--resume", dir.to_str().unwrap(), "--threads", threads]);
        assert!(o.status.success(), "stopped at {stop}: {}", out_of(&o));
        assert_eq!(outcome(&dir), want, "stopped at {stop}, resumed on {threads} threads");
        let lines = std::fs::read_to_string(dir.join("batches.jsonl")).unwrap().lines().count() as u64;
        assert_eq!(Some(lines), want[4].as_u64(), "batches.jsonl describes the whole run");
    }
}

/// The checkpoint interval a run was started with, read from its checkpoint.
fn checkpoint_interval(dir: &Path) -> u64 {
    let bytes = std::fs::read(dir.join("checkpoint.bin")).unwrap();
    let mut r = curio::checkpoint::Reader::new(curio::checkpoint::open(&bytes).unwrap());
    let meta: serde_json::Value = serde_json::from_slice(r.bytes("meta").unwrap()).unwrap();
    meta["checkpoint_every"].as_u64().unwrap()
}

#[test]
fn regression_a_resume_without_the_flag_kept_checkpointing_at_the_tasks_default_not_the_runs_interval() {
    // blocks-3 is analytic, where the default is no checkpoints: a resume that forgot the run's
    // `--checkpoint-every 128` wrote none, so a second stop lost everything since the first.
    let dir = tmp("interval");
    let o = curio(&[BLOCKS, &["--max-samples", "128", "--out", dir.to_str().unwrap()]].concat());
    assert_eq!(o.status.code(), Some(1), "{}", out_of(&o));
    assert_eq!(checkpoint_interval(&dir), 128);
    let first = std::fs::read(dir.join("checkpoint.bin")).unwrap();
    // Seed 5 needs more than 384 samples (the test above), so each stop is a budget stop.
    let o = curio(&["plan", "--resume", dir.to_str().unwrap(), "--max-samples", "256"]);
    assert_eq!(o.status.code(), Some(1), "{}", out_of(&o));
    assert_ne!(std::fs::read(dir.join("checkpoint.bin")).unwrap(), first, "the resumed run checkpointed again");
    assert_eq!(checkpoint_interval(&dir), 128);
    // Given again, the flag wins.
    let o = curio(&["plan", "--resume", dir.to_str().unwrap(), "--max-samples", "384", "--checkpoint-every", "256"]);
    assert_eq!(o.status.code(), Some(1), "{}", out_of(&o));
    assert_eq!(checkpoint_interval(&dir), 256);
}

#[test]
fn a_damaged_or_foreign_checkpoint_is_one_error_line_and_changes_nothing() {
    let dir = tmp("part");
    let o = curio(&[BLOCKS, &["--max-samples", "256", "--out", dir.to_str().unwrap()]].concat());
    assert_eq!(o.status.code(), Some(1), "{}", out_of(&o));
    let path = dir.join("checkpoint.bin");
    let good = std::fs::read(&path).unwrap();
    let refused = |bytes: &[u8], want: &str| {
        std::fs::write(&path, bytes).unwrap();
        let before = snapshot(&dir);
        let o = curio(&["plan", "--resume", dir.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{}", out_of(&o));
        let line = one_error_line(&o);
        assert!(line.contains(want), "{line:?} should say {want:?}");
        assert_eq!(snapshot(&dir), before, "a refused resume leaves the folder as it was");
    };
    refused(&good[..good.len() / 3], "truncated");
    let mut flipped = good.clone();
    let n = flipped.len();
    flipped[n - 7] ^= 4;
    refused(&flipped, "checksum");
    refused(b"{\"not\": \"a checkpoint\"}", "not a curio checkpoint");
    // A checkpoint whose run description was edited: another curio build, another seed.
    let edit = |f: &dyn Fn(&mut serde_json::Value)| {
        let body = curio::checkpoint::open(&good).unwrap();
        let mut r = curio::checkpoint::Reader::new(body);
        let mut meta: serde_json::Value = serde_json::from_slice(r.bytes("meta").unwrap()).unwrap();
        f(&mut meta);
        let mut w = curio::checkpoint::Writer::new();
        w.bytes(&serde_json::to_vec(&meta).unwrap());
        w.buf.extend_from_slice(&body[body.len() - r.remaining()..]);
        curio::checkpoint::seal(&w.buf)
    };
    refused(&edit(&|m| m["curio"] = "0.0.1".into()), "written by curio 0.0.1");
    refused(&edit(&|m| m["seed"] = 6.into()), "seed");
    refused(&edit(&|m| m["batch_size"] = 64.into()), "config");
    refused(&edit(&|m| m["task"] = "blocks-4".into()), "another search");
    std::fs::write(&path, &good).unwrap();
    // The checkpoint covers the first bytes of batches.jsonl, which the run appends to: a file
    // cut shorter than that is refused too.
    let log = dir.join("batches.jsonl");
    let lines = std::fs::read(&log).unwrap();
    std::fs::write(&log, &lines[..lines.len() / 2]).unwrap();
    refused(&good, "fewer than");
    std::fs::write(&log, &lines).unwrap();
    let none = tmp("empty");
    std::fs::create_dir_all(&*none).unwrap();
    let o = curio(&["plan", "--resume", none.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_error_line(&o).contains("checkpoint.bin"));
    // Flags that fix what the run is are refused next to --resume.
    let o = curio(&["plan", "--resume", dir.to_str().unwrap(), "--seed", "3"]);
    assert_eq!(o.status.code(), Some(2), "{}", out_of(&o));
    assert!(curio(&["plan", "--resume", dir.to_str().unwrap()]).status.success());
}

/// A three-stack run (rapier, teleporting) checkpointing at every batch boundary.
const THREE: &[&str] = &["plan", "three-stack", "--no-arm", "--seed", "1", "--threads", "1", "--checkpoint-every", "1"];

fn spawn(args: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_curio")).args(args).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap()
}

/// The checkpoint in `dir` is whole (header, length, checksum) when there is one.
fn checkpoint_is_whole(dir: &Path) -> bool {
    std::fs::read(dir.join("checkpoint.bin")).map_or(true, |b| curio::checkpoint::open(&b).is_ok())
}

#[test]
fn kill_9_at_random_moments_then_resume_gives_the_uninterrupted_plan() {
    let full = tmp("full");
    let started = Instant::now();
    let o = curio(&[THREE, &["--max-samples", "5000", "--out", full.to_str().unwrap()]].concat());
    let uninterrupted = started.elapsed();
    assert!(o.status.success(), "{}", out_of(&o));
    let want = outcome(&full);
    let dir = tmp("killed");
    // Fixed "random" moments, as fractions of the uninterrupted run's time; a negative one is
    // "as soon as a checkpoint's temporary file appears", a kill in the middle of its write.
    let mut kills = 0;
    let mut mid_write = 0u32;
    let mut first = true;
    for frac in [0.15, -1.0, 0.1, -1.0, 0.12] {
        let args: Vec<&str> = if first {
            [THREE, &["--max-samples", "5000", "--out", dir.to_str().unwrap()]].concat()
        } else {
            vec!["plan", "--resume", dir.to_str().unwrap()]
        };
        let mut child = spawn(&args);
        if first {
            // The first kill waits for a checkpoint to exist, so there is always one to resume.
            while !dir.join("checkpoint.bin").exists() {
                assert!(child.try_wait().unwrap().is_none(), "the run ended before its first checkpoint");
                std::thread::sleep(Duration::from_millis(5));
            }
            first = false;
        }
        if frac < 0.0 {
            let t = Instant::now();
            while !std::fs::read_dir(&*dir).unwrap().flatten().any(|e| e.file_name().to_string_lossy().starts_with(".checkpoint.tmp-")) {
                // Best effort: on a fast file system the file lives for microseconds.
                if child.try_wait().unwrap().is_some() || t.elapsed() > uninterrupted.mul_f64(0.1) {
                    break;
                }
            }
        } else {
            std::thread::sleep(uninterrupted.mul_f64(frac));
        }
        if child.try_wait().unwrap().is_some() {
            break; // finished before the kill
        }
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        kills += 1;
        // A temporary file left behind is a kill in the middle of a checkpoint write.
        mid_write += snapshot(&dir).iter().any(|(n, _)| n.starts_with(".checkpoint.tmp-")) as u32;
        assert!(checkpoint_is_whole(&dir), "after kill {kills} the checkpoint is the previous or the new one, never torn");
        assert!(dir.join("checkpoint.bin").exists());
    }
    assert!(kills >= 4, "the test killed the run {kills} times");
    // One Ctrl-C too: the run stops at a sample boundary, writes its checkpoint and exits 130.
    let child = spawn(&["plan", "--resume", dir.to_str().unwrap()]);
    std::thread::sleep(uninterrupted.mul_f64(0.15));
    let _ = Command::new("kill").args(["-INT", &child.id().to_string()]).status();
    let o = child.wait_with_output().unwrap();
    eprintln!("killed {kills} times ({mid_write} during a checkpoint write); the Ctrl-C run exited {:?}", o.status.code());
    if run_json_solved(&dir) {
        // The run finished before the signal.
        assert_eq!(outcome(&dir), want);
        return;
    }
    assert_eq!(o.status.code(), Some(130), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(run_json(&dir)["status"], "aborted");
    assert!(checkpoint_is_whole(&dir) && dir.join("checkpoint.bin").exists());
    // What a kill in the middle of a write leaves, whether or not one of the kills above landed
    // there: the previous checkpoint and a partial temporary file, which the resume ignores and
    // removes.
    let partial = std::fs::read(dir.join("checkpoint.bin")).unwrap();
    std::fs::write(dir.join(".checkpoint.tmp-4194304.bin"), &partial[..partial.len() / 2]).unwrap();
    let o = curio(&["plan", "--resume", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", out_of(&o));
    assert_eq!(outcome(&dir), want, "after {kills} kills and a Ctrl-C");
    assert!(!dir.join("checkpoint.bin").exists());
    let stray: Vec<_> = snapshot(&dir).into_iter().map(|(n, _)| n).filter(|n| n.starts_with('.')).collect();
    assert!(stray.is_empty(), "temporary files of killed writes are cleaned up: {stray:?}");
}

fn run_json_solved(dir: &Path) -> bool {
    std::fs::read_to_string(dir.join("run.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|r| r["solved"] == true)
}

/// `curio sweep` killed with `kill -9` while a trial runs keeps every finished trial, and rerunning
/// the command runs only the unfinished one.
#[test]
fn a_sweep_killed_mid_trial_keeps_finished_trials_and_reruns_only_the_rest() {
    let log = tmp("sweep.jsonl");
    let args = [
        "sweep",
        "--tasks",
        "blocks-3,three-stack",
        "--algos",
        "csp-noarm",
        "--seeds",
        "1",
        "--jobs",
        "1",
        "--max-samples",
        "3000",
        "--out",
        log.to_str().unwrap(),
    ];
    let mut child = Command::new(env!("CARGO_BIN_EXE_curio")).args(args).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let started = Instant::now();
    // The blocks-3 trial finishes in moments; three-stack then runs for seconds.
    while std::fs::read_to_string(&*log).map_or(0, |t| t.lines().count()) < 1 {
        assert!(started.elapsed() < Duration::from_secs(60), "the blocks-3 trial did not finish");
        assert!(child.try_wait().unwrap().is_none(), "the sweep ended before the kill");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(500));
    assert!(child.try_wait().unwrap().is_none(), "three-stack finished before the kill");
    child.kill().unwrap();
    child.wait().unwrap();
    let kept = std::fs::read_to_string(&*log).unwrap();
    let first: Vec<&str> = kept.lines().collect();
    assert_eq!(first.len(), 1, "only the finished trial is logged: {kept}");
    assert!(first[0].contains("\"blocks-3\""));
    let o = curio(&args);
    assert!(o.status.success(), "{}", out_of(&o));
    let text = std::fs::read_to_string(&*log).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 2, "{text}");
    assert_eq!(lines[0], first[0], "the finished trial is kept as it was, not rerun");
    assert!(lines[1].contains("\"three-stack\""));
}

/// `--max-nodes` (a full tree) and `--max-memory` stop a run as exhausted, with a checkpoint.
#[test]
fn full_trees_and_memory_limits_stop_as_exhausted_with_a_checkpoint() {
    let full = tmp("full");
    assert!(curio(&[BLOCKS, &["--out", full.to_str().unwrap()]].concat()).status.success());
    for (flag, value, status) in [("--max-nodes", "12", "budget:tree-full"), ("--max-memory", "1K", "budget:memory")] {
        let dir = tmp("stopped");
        let o = curio(&[BLOCKS, &[flag, value, "--out", dir.to_str().unwrap()]].concat());
        assert_eq!(o.status.code(), Some(1), "{}", out_of(&o));
        assert_eq!(run_json(&dir)["status"], status);
        assert!(checkpoint_is_whole(&dir) && dir.join("checkpoint.bin").exists(), "{flag}");
        let o = curio(&["plan", "--resume", dir.to_str().unwrap()]);
        if flag == "--max-memory" {
            // The limit is a budget flag: the resumed run has none and finishes the search.
            assert!(o.status.success(), "{}", out_of(&o));
            assert_eq!(outcome(&dir), outcome(&full));
        } else {
            // The tree's size is part of the run: resumed, it is full again at once.
            assert_eq!(o.status.code(), Some(1), "{}", out_of(&o));
            assert_eq!(run_json(&dir)["status"], status);
        }
    }
}

/// A fresh folder on the build's own disk (the target directory), not the system's temporary
/// one, which may be a RAM file system: there a checkpoint's fsync takes real time, the window a
/// kill inside the write needs.
fn disk_tmp(name: &str) -> common::Tmp {
    common::tmp_under(env!("CARGO_TARGET_TMPDIR"), "curio-ckpt-disk-", name)
}

/// A blocks-4 run checkpointing at every batch, long enough for dozens of checkpoint writes
/// (seed 2 is solved after 4,895 samples, 38 batches).
const BLOCKS4: &[&str] = &["plan", "blocks-4", "--seed", "2", "--threads", "1", "--checkpoint-every", "1", "--max-samples", "12800"];

/// A file's identity: renaming another file over it gives a new one, writing into it does not
/// (`None` where the platform has no inode numbers, and for a missing file).
fn file_id(path: &Path) -> Option<u64> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        std::fs::metadata(path).ok().map(|m| m.ino())
    }
    #[cfg(not(unix))]
    {
        let _ = path;
        None
    }
}

#[test]
fn a_kill_inside_a_checkpoint_write_leaves_the_previous_checkpoint_and_resumes_to_the_uninterrupted_run() {
    let full = disk_tmp("full");
    let o = curio(&[BLOCKS4, &["--out", full.to_str().unwrap()]].concat());
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", out_of(&o));
    let code = o.status.code();
    let want = outcome(&full);
    let dir = disk_tmp("killed");
    // Each attempt kills the run the moment a checkpoint's temporary file appears; the kill
    // landed inside the write when the file is still there afterwards (the rename never came).
    let (mut landed, mut attempts) = (0, 0);
    while landed < 2 {
        attempts += 1;
        assert!(attempts <= 40, "no kill landed inside a checkpoint write in 40 attempts ({landed} did)");
        let resume = dir.join("checkpoint.bin").exists();
        let args: Vec<&str> = if resume {
            // --checkpoint-every is a flag a resume takes anew (analytic tasks default to none).
            vec!["plan", "--resume", dir.to_str().unwrap(), "--max-samples", "12800", "--checkpoint-every", "1"]
        } else {
            [BLOCKS4, &["--out", dir.to_str().unwrap()]].concat()
        };
        let before = std::fs::read(dir.join("checkpoint.bin")).ok();
        let before_id = file_id(&dir.join("checkpoint.bin"));
        let mut child = Command::new(env!("CARGO_BIN_EXE_curio")).args(&args).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
        let tmp_file = dir.join(format!(".checkpoint.tmp-{}.bin", child.id()));
        // Some attempts let one write through first, so that the kills fall at different sample
        // counts; each attempt moves the run on by at most two batches.
        let skip = attempts % 2;
        let (mut seen, mut killed) = (0, false);
        while child.try_wait().unwrap().is_none() {
            if tmp_file.exists() {
                if seen == skip {
                    child.kill().unwrap(); // SIGKILL
                    killed = true;
                    break;
                }
                seen += 1;
                while tmp_file.exists() {}
            }
        }
        child.wait().unwrap();
        assert!(killed, "attempt {attempts}: the run finished before the kill ({landed} kills landed inside a write)");
        assert!(checkpoint_is_whole(&dir), "attempt {attempts}: a kill leaves no torn checkpoint");
        if tmp_file.exists() {
            landed += 1;
            // Killed inside its first write: the checkpoint it started from (or none) is still
            // there, unchanged. On a loaded machine the polling can miss a whole write (its
            // temporary file came and went between two looks); that write renamed a new file
            // over the checkpoint, so a checkpoint with the same identity is one nothing
            // completed on, and only then must its bytes be the same.
            if skip == 0 && file_id(&dir.join("checkpoint.bin")) == before_id {
                assert_eq!(std::fs::read(dir.join("checkpoint.bin")).ok(), before, "attempt {attempts}");
            }
        }
    }
    let o = curio(&["plan", "--resume", dir.to_str().unwrap(), "--max-samples", "12800"]);
    assert_eq!(o.status.code(), code, "{}", out_of(&o));
    eprintln!("{landed} kills landed inside a checkpoint write in {attempts} attempts");
    assert_eq!(outcome(&dir), want, "after {attempts} kills, {landed} of them inside a checkpoint write");
    let stray: Vec<_> = snapshot(&dir).into_iter().map(|(n, _)| n).filter(|n| n.starts_with('.')).collect();
    assert!(stray.is_empty(), "the resumed run removed the killed writes' temporary files: {stray:?}");
}

/// Two processes on one run folder or one trial log: the second is refused with one line and
/// exit 2 before it touches anything, and the first goes on to the run it would have had alone.
#[test]
fn regression_a_second_process_on_a_live_run_folder_or_trial_log_is_refused() {
    let full = tmp("full");
    let o = curio(&[THREE, &["--max-samples", "5000", "--out", full.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", out_of(&o));
    let dir = tmp("live");
    let mut live = spawn(&[THREE, &["--max-samples", "5000", "--out", dir.to_str().unwrap()]].concat());
    while !dir.join("checkpoint.bin").exists() {
        assert!(live.try_wait().unwrap().is_none(), "the run ended before its first checkpoint");
        std::thread::sleep(Duration::from_millis(5));
    }
    for second in [vec!["plan", "--resume", dir.to_str().unwrap()], vec!["plan", "blocks-3", "--out", dir.to_str().unwrap()]] {
        let o = curio(&second);
        assert_eq!(o.status.code(), Some(2), "{second:?}: {}", out_of(&o));
        assert!(one_error_line(&o).contains("in use by another curio process"), "{second:?}");
    }
    assert!(live.try_wait().unwrap().is_none(), "the refusals came while the first run was live");
    let o = live.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(outcome(&dir), outcome(&full), "the live run was not disturbed");

    // A folder another process holds stays byte for byte as it was. The test process holds the
    // lock here, through its own open file, as a live run would.
    let held = std::fs::File::open(&*dir).unwrap();
    held.try_lock().unwrap();
    let before = snapshot(&dir);
    for second in [vec!["plan", "--resume", dir.to_str().unwrap()], vec!["plan", "blocks-3", "--out", dir.to_str().unwrap()]] {
        let o = curio(&second);
        assert_eq!(o.status.code(), Some(2), "{second:?}: {}", out_of(&o));
        assert!(one_error_line(&o).contains("in use by another curio process"), "{second:?}");
        assert_eq!(snapshot(&dir), before, "{second:?} changed nothing");
    }
    drop(held);
    assert!(curio(&["plan", "blocks-3", "--out", dir.to_str().unwrap()]).status.success(), "free again once released");

    // Two sweeps appending to one trial log.
    let log = tmp("sweep.jsonl");
    let args = [
        "sweep",
        "--tasks",
        "three-stack",
        "--algos",
        "csp-noarm",
        "--seeds",
        "1",
        "--jobs",
        "1",
        "--max-samples",
        "3000",
        "--out",
        log.to_str().unwrap(),
    ];
    let mut first = Command::new(env!("CARGO_BIN_EXE_curio")).args(args).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let started = Instant::now();
    while !log.exists() {
        assert!(started.elapsed() < Duration::from_secs(60) && first.try_wait().unwrap().is_none(), "the first sweep never opened its log");
        std::thread::sleep(Duration::from_millis(5));
    }
    let o = curio(&args);
    let still_live = first.try_wait().unwrap().is_none();
    assert_eq!(o.status.code(), Some(2), "{}", out_of(&o));
    assert!(one_error_line(&o).contains("in use by another curio process"));
    assert!(still_live, "the refusal came while the first sweep was live");
    assert!(first.wait().unwrap().success());
    assert_eq!(std::fs::read_to_string(&*log).unwrap().lines().count(), 1, "one trial, logged once");
}

/// `--algo rrt`, `ppo`, `a2c` and `ppo-rnd` checkpoint every N samples and resume, stopped at
/// several sample counts, to the run, run folder and plan of the uninterrupted one.
#[test]
fn the_baselines_stopped_at_any_sample_count_resume_to_the_uninterrupted_run() {
    for algo in ["rrt", "ppo", "a2c", "ppo-rnd"] {
        let base = ["plan", "blocks-3", "--seed", "3", "--algo", algo, "--checkpoint-every", "100"];
        let full = tmp("full");
        let o = curio(&[&base[..], &["--max-samples", "1500", "--out", full.to_str().unwrap()]].concat());
        assert!(matches!(o.status.code(), Some(0 | 1)), "{algo}: {}", out_of(&o));
        let want = outcome(&full);
        let samples = want[2].as_u64().unwrap();
        // On a checkpoint (100), where a report interval ends (128), between two checkpoints
        // (250) and half-way.
        let stops: Vec<u64> = [100, 128, 250, samples / 2].into_iter().filter(|&s| s > 0 && s < samples).collect();
        assert!(stops.len() >= 3, "{algo} needs more than {samples} samples for this test");
        for stop in stops {
            let dir = tmp("part");
            let o = curio(&[&base[..], &["--max-samples", &stop.to_string(), "--out", dir.to_str().unwrap()]].concat());
            assert_eq!(o.status.code(), Some(1), "{algo} stopped at {stop}: {}", out_of(&o));
            assert!(checkpoint_is_whole(&dir) && dir.join("checkpoint.bin").exists(), "{algo} stopped at {stop}");
            let o = curio(&["plan", "--resume", dir.to_str().unwrap(), "--max-samples", "1500"]);
            assert_eq!(o.status.code(), Some(if want[0] == "solved" { 0 } else { 1 }), "{algo} stopped at {stop}: {}", out_of(&o));
            assert_eq!(outcome(&dir), want, "{algo} stopped at {stop}");
            assert_eq!(run_json(&dir)["config"], run_json(&full)["config"], "{algo} stopped at {stop}");
        }
    }
}

/// `--algo her` checkpoints every N samples too, its replay buffer and episode included: stopped
/// inside an episode after several checkpoints and resumed with a larger budget, it ends with
/// the run, run folder and plan of the uninterrupted run.
#[test]
fn her_stopped_inside_an_episode_resumes_to_the_uninterrupted_run() {
    // 50-step episodes: checkpoints at 60 and 120 (after one and two episodes' training), the
    // stop at 130 inside the third.
    let base = ["plan", "blocks-3", "--seed", "3", "--algo", "her", "--batch-size", "32", "--checkpoint-every", "60"];
    let full = tmp("full");
    let o = curio(&[&base[..], &["--max-samples", "400", "--out", full.to_str().unwrap()]].concat());
    assert!(matches!(o.status.code(), Some(0 | 1)), "{}", out_of(&o));
    let want = outcome(&full);
    assert!(want[2].as_u64().unwrap() > 130, "her solved before the stop: {:?}", want[2]);
    let dir = tmp("part");
    let o = curio(&[&base[..], &["--max-samples", "130", "--out", dir.to_str().unwrap()]].concat());
    assert_eq!(o.status.code(), Some(1), "{}", out_of(&o));
    assert!(checkpoint_is_whole(&dir) && dir.join("checkpoint.bin").exists());
    let o = curio(&["plan", "--resume", dir.to_str().unwrap(), "--max-samples", "400"]);
    assert_eq!(o.status.code(), Some(if want[0] == "solved" { 0 } else { 1 }), "{}", out_of(&o));
    assert_eq!(outcome(&dir), want);
    assert_eq!(run_json(&dir)["config"], run_json(&full)["config"]);
    assert_eq!(run_json(&dir)["samples"], run_json(&full)["samples"]);
}
