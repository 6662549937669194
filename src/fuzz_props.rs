//! Hostile input to the command line, as bounded property tests (the stable-toolchain
//! counterpart of the cargo-fuzz targets in fuzz/): every numeric flag's parser on arbitrary
//! strings, whole `plan`/`render`/`sweep` command lines with hostile values, run.json as `curio
//! replay` reads it (random bytes and mangled valid files), and trial logs as a sweep resumes
//! from them and `curio report` reads them. Properties: no panic, a one-line error, and a folder
//! byte for byte unchanged after a failed command.

use crate::{Cli, CliError, Command};
use clap::Parser;
use proptest::prelude::*;
use std::sync::OnceLock;

use crate::mangle::{self, snapshot};

fn one_line_error(r: &Result<std::process::ExitCode, CliError>) -> Result<(), String> {
    match r {
        Err(CliError::Input(msg)) if !mangle::one_line(msg) => Err(format!("not a one-line error: {msg:?}")),
        _ => Ok(()),
    }
}

/// Strings a numeric flag may be handed: arbitrary text, number-like text with every sign,
/// exponent and unit, and the values that broke parsers before (1e20 seconds, NaN, 2^64).
fn flag_value() -> impl Strategy<Value = String> {
    prop_oneof![
        2 => any::<String>(),
        4 => "[-+ ]{0,2}[0-9]{0,25}(\\.[0-9]{0,6})?([eE][-+]?[0-9]{0,4})?[kKmMgGtTbBi]{0,3} ?",
        1 => "[0-9]{1,22}\\.\\.[0-9]{0,22}",
        1 => "[0-9]{1,6}[xX/,][0-9]{1,6}(,[-0-9.e]{1,8})?",
        2 => prop::sample::select(mangle::HOSTILE_NUMBERS.iter().map(|s| s.to_string()).collect::<Vec<_>>()),
    ]
}

/// What a parser answered: an error must be one line, a value must be one the flag allows.
fn check<T: std::fmt::Debug>(r: Result<T, String>, ok: impl Fn(&T) -> bool) -> Result<(), TestCaseError> {
    match r {
        Ok(v) => prop_assert!(ok(&v), "accepted {v:?}"),
        Err(e) => prop_assert!(mangle::one_line(&e), "{e:?}"),
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1500, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn every_flag_parser_accepts_a_valid_value_or_refuses_in_one_line(s in flag_value()) {
        check(crate::run::positive_u64(&s), |v| *v > 0)?;
        check(crate::run::positive_usize(&s), |v| *v > 0)?;
        check(crate::run::positive_f64(&s), |v| v.is_finite() && *v > 0.0)?;
        check(crate::run::unit_interval(&s), |v| (0.0..=1.0).contains(v))?;
        check(crate::run::byte_size(&s), |v| *v > 0)?;
        check(crate::sweep::parse_seeds(&s), |v| v.first <= v.last && v.last - v.first < crate::sweep::MAX_SEEDS)?;
        check(crate::sweep::shard::parse_shard(&s), |v| v.index < v.count)?;
        check(crate::render::parse_size(&s), |(w, h)| (8..=4096).contains(w) && (8..=4096).contains(h))?;
        check(crate::render::parse_vec3(&s), |v| v.is_finite())?;
        check(curio_rapier::run::parse_profile(&s), |_| true)?;
    }
}

#[test]
fn regression_seed_range_to_u64_max_is_refused_not_an_overflow() {
    // `--seeds 0..18446744073709551615` parsed, then the sweep computed `last - first + 1` (an
    // overflow panic in debug builds) and built a grid of 2^64 cells.
    assert!(crate::sweep::parse_seeds("0..18446744073709551615").is_err());
    assert!(crate::sweep::parse_seeds("18446744073709551615").is_err());
    assert!(crate::sweep::parse_seeds("5..1000004").is_ok());
    assert!(crate::sweep::parse_seeds("5..1000005").is_err());
}

/// Flags of `curio plan` whose values are numbers.
const PLAN_FLAGS: [&str; 9] =
    ["--max-samples", "--max-seconds", "--max-memory", "--batch-size", "--threads", "--max-nodes", "--seed", "--alpha", "--profile"];

proptest! {
    #![proptest_config(ProptestConfig { cases: 600, failure_persistence: None, ..ProptestConfig::default() })]

    /// A command line that parses must validate or be refused in one line, and its termination
    /// condition must build (the `--max-seconds 1e20` panic was there).
    #[test]
    fn plan_command_lines_with_hostile_values_validate_or_refuse(
        flags in prop::collection::vec((0..PLAN_FLAGS.len(), flag_value()), 1..4),
        task in prop::sample::select(vec!["blocks-3", "simple-2d", "two-stack", "nope", "blocks-99"]),
    ) {
        let mut argv = vec!["curio".to_string(), "plan".to_string(), task.to_string()];
        for (f, v) in &flags {
            argv.push(format!("{}={v}", PLAN_FLAGS[*f]));
        }
        if let Ok(Cli { command: Command::Plan(args) }) = Cli::try_parse_from(&argv) {
            match args.validate() {
                Ok(()) => {
                    let _ = crate::run::budget(&args);
                    let _ = args.threads();
                }
                Err(CliError::Input(msg)) => prop_assert!(mangle::one_line(&msg), "{msg:?}"),
            }
        }
    }

    #[test]
    fn render_command_lines_with_hostile_values_build_a_camera_or_refuse(
        size in flag_value(), eye in flag_value(), target in flag_value(), fov in flag_value(),
    ) {
        let argv = ["curio", "render", "dir", "--size", &size, "--eye", &eye, "--target", &target, "--fov", &fov];
        if let Ok(Cli { command: Command::Render(args) }) = Cli::try_parse_from(argv)
            && let Err(CliError::Input(msg)) = args.camera()
        {
            prop_assert!(mangle::one_line(&msg), "{msg:?}");
        }
    }
}

/// A solved blocks-3 run folder's run.json and tree.json, planned once per test process.
fn solved_blocks_run() -> &'static (String, String) {
    static RUN: OnceLock<(String, String)> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("run");
        let argv = ["curio", "plan", "blocks-3", "--seed", "3", "--max-samples", "20000", "--tree", "json", "--out", out.to_str().unwrap()];
        let Ok(Cli { command: Command::Plan(args) }) = Cli::try_parse_from(argv) else { panic!("plan arguments") };
        let run = crate::run::execute(&args, Some(&out), false).unwrap();
        assert!(run.solved, "blocks-3 seed 3 should solve within 20,000 samples");
        (std::fs::read_to_string(out.join("run.json")).unwrap(), std::fs::read_to_string(out.join("tree.json")).unwrap())
    })
}

/// `curio replay` on a run folder holding `run_json` (and the valid tree.json): it succeeds, or
/// fails with a one-line message and leaves the folder as it was.
fn replay_folder(run_json: &[u8]) -> Result<(), String> {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("run.json"), run_json).unwrap();
    std::fs::write(dir.path().join("tree.json"), &solved_blocks_run().1).unwrap();
    let before = snapshot(dir.path());
    let r = crate::run::replay(dir.path());
    one_line_error(&r)?;
    if r.is_err() && snapshot(dir.path()) != before {
        return Err("a failed replay changed the run folder".into());
    }
    // An analytic run has no scene: render refuses it in one line, before creating anything.
    let argv = ["curio", "render", dir.path().to_str().unwrap(), "--tree"];
    let Ok(Cli { command: Command::Render(args) }) = Cli::try_parse_from(argv) else { return Err("render arguments".into()) };
    let r = crate::render::render(&args);
    one_line_error(&r)?;
    if r.is_err() && snapshot(dir.path()) != before {
        return Err("a failed render changed the run folder".into());
    }
    Ok(())
}

#[test]
fn the_valid_run_file_replays() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("run.json"), &solved_blocks_run().0).unwrap();
    assert!(crate::run::replay(dir.path()).is_ok());
}

#[test]
fn every_number_of_a_run_file_swapped_for_a_hostile_value_replays_or_fails_cleanly() {
    // The plan's numbers (raw actions, states, seeds) and the header's: each one swapped for each
    // hostile value. Bounded: the first 60 numbers of the file.
    let text = &solved_blocks_run().0;
    let spans = mangle::number_spans(text.as_bytes());
    let n = spans.len().min(60);
    let mut tried = 0;
    for (a, b) in spans.into_iter().take(n) {
        for w in mangle::HOSTILE_NUMBERS {
            let mangled = format!("{}{w}{}", &text[..a], &text[b..]);
            replay_folder(mangled.as_bytes()).unwrap();
            tried += 1;
        }
    }
    assert!(tried >= 60, "{tried}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mangled_run_files_replay_or_fail_leaving_the_folder_unchanged(edits in mangle::edits()) {
        let mangled = mangle::apply(solved_blocks_run().0.as_bytes(), &edits);
        replay_folder(&mangled).map_err(TestCaseError::fail)?;
    }

    #[test]
    fn random_bytes_as_run_json_fail_cleanly(bytes in prop::collection::vec(any::<u8>(), 0..300)) {
        replay_folder(&bytes).map_err(TestCaseError::fail)?;
    }
}

/// A small valid trial log (three configurations of blocks-3).
const LOG: &str = include_str!("../tests/data/sweep-small.jsonl");

/// `read_log` (a sweep resuming) on a log holding `bytes`: an error leaves the file as it was;
/// success leaves it as it was, or cuts only a torn last line (the start of a trial line), or
/// adds only the missing line break of a finished last trial.
fn resume_log(bytes: &[u8]) -> Result<(), String> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("log.jsonl");
    std::fs::write(&path, bytes).unwrap();
    let r = crate::sweep::log::read_log(&path);
    let after = std::fs::read(&path).unwrap();
    match r {
        Err(CliError::Input(msg)) => {
            if !mangle::one_line(&msg) {
                return Err(format!("not one line: {msg:?}"));
            }
            if after != bytes {
                return Err(format!("a refused log was changed: {msg}"));
            }
        }
        Ok(trials) => {
            if after != bytes {
                let cut = bytes.iter().rposition(|&c| c == b'\n').map_or(0, |i| i + 1);
                let torn = after == bytes[..cut] && bytes[cut..].starts_with(b"{");
                let completed = after.len() == bytes.len() + 1 && after.starts_with(bytes) && after.ends_with(b"\n");
                if !(torn || completed) {
                    return Err(format!("the log was changed beyond its last line ({} -> {} bytes)", bytes.len(), after.len()));
                }
            }
            // What was read back is what a reader of the repaired file reads.
            let again = crate::sweep::log::read_log(&path).map_err(|CliError::Input(e)| e)?;
            if again.len() != trials.len() {
                return Err("the repaired log reads differently".into());
            }
        }
    }
    Ok(())
}

/// `curio report` on a log holding `bytes`: a report or a one-line error; the log is never
/// changed and a refused report writes nothing.
fn report_log(bytes: &[u8]) -> Result<(), String> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("log.jsonl");
    std::fs::write(&path, bytes).unwrap();
    let out = dir.path().join("report");
    let args = crate::report::ReportArgs { inputs: vec![path.clone()], run: None, out: out.clone() };
    let r = crate::report::report(&args);
    one_line_error(&r)?;
    if std::fs::read(&path).unwrap() != bytes {
        return Err("report changed its input".into());
    }
    if r.is_err() && out.exists() {
        return Err("a refused report created its folder".into());
    }
    Ok(())
}

#[test]
fn regression_a_log_without_line_breaks_is_refused_not_emptied() {
    // A sweep resuming on a file with no line break cut it to nothing (all of it was "a torn last
    // line"): a file that is not a log, or a log whose last trial lost its newline, was lost.
    resume_log(b"my notes, no newline").unwrap();
    let first = LOG.lines().next().unwrap();
    resume_log(first.as_bytes()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("log.jsonl");
    std::fs::write(&path, first).unwrap();
    assert_eq!(crate::sweep::log::read_log(&path).unwrap().len(), 1, "the finished trial is kept");
    assert_eq!(std::fs::read_to_string(&path).unwrap(), format!("{first}\n"));
}

#[test]
fn every_number_of_a_trial_swapped_for_a_hostile_value_resumes_or_fails_cleanly() {
    let first = format!("{}\n", LOG.lines().next().unwrap());
    for mangled in mangle::each_number_swapped(&first) {
        resume_log(mangled.as_bytes()).unwrap();
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mangled_logs_resume_or_fail_without_losing_lines(edits in mangle::edits()) {
        resume_log(&mangle::apply(LOG.as_bytes(), &edits)).map_err(TestCaseError::fail)?;
    }

    #[test]
    fn random_bytes_as_a_log_resume_or_fail_cleanly(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        resume_log(&bytes).map_err(TestCaseError::fail)?;
    }
}

proptest! {
    // Each report draws its figures: fewer cases.
    #![proptest_config(ProptestConfig { cases: 40, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mangled_logs_report_or_fail_in_one_line(edits in mangle::edits()) {
        report_log(&mangle::apply(LOG.as_bytes(), &edits)).map_err(TestCaseError::fail)?;
    }
}

#[test]
fn hostile_numbers_in_a_trial_report_or_fail_in_one_line() {
    // Every number of one trial (samples, wall time, budget, ...) swapped for each hostile value,
    // beside the other valid trials; bounded to the numbers of the first line's head.
    let mut lines = LOG.lines();
    let first = lines.next().unwrap();
    let rest: String = lines.map(|l| format!("{l}\n")).collect();
    let spans = mangle::number_spans(first.as_bytes());
    for (a, b) in spans.into_iter().take(12) {
        for w in ["-1", "0", "1e308", "18446744073709551615", "0.5", "1e-300"] {
            let mangled = format!("{}{w}{}\n{rest}", &first[..a], &first[b..]);
            report_log(mangled.as_bytes()).unwrap();
        }
    }
}
