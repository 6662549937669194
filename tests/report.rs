//! `curio report` end to end on a committed trial log (`tests/data/sweep-small.jsonl`, written by
//! `curio sweep`): every figure exists as a PNG and an SVG of the stated size, report.md's table
//! equals a direct computation from the log, the output is the same bytes on a second run, and
//! bad input is one error line that leaves an earlier report alone.

mod common;

use common::curio;
use std::collections::BTreeMap;
use std::path::Path;

/// The committed log; how it was made is in tests/data/README.md.
const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/sweep-small.jsonl");
/// The sizes report.md's figures are drawn at (src/report/plots.rs).
const SAMPLES_SIZE: (u32, u32) = (900, 540);
const WELCH_SIZE: (u32, u32) = (680, 620);

fn tmp(name: &str) -> common::Tmp {
    common::tmp_in("curio-report-", name)
}

fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{} is not a PNG", path.display());
    assert_eq!(&b[12..16], b"IHDR", "{}: the first chunk is not IHDR", path.display());
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

fn assert_svg(path: &Path, (w, h): (u32, u32)) {
    let s = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(s.starts_with(&format!("<svg width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\"")), "{}: {}", path.display(), &s[..80]);
    assert!(s.trim_end().ends_with("</svg>"), "{} is not a whole SVG", path.display());
    assert!(s.contains("<text"), "{} has no labels", path.display());
}

/// One trial as the report counts it: seed, samples at cap (unsolved at the budget), solved, wall s.
type Counted = (u64, f64, bool, f64);

/// The trials of the log per (task, algo).
fn groups() -> BTreeMap<(String, String), Vec<Counted>> {
    let mut g: BTreeMap<(String, String), Vec<Counted>> = BTreeMap::new();
    for line in std::fs::read_to_string(DATA).unwrap().lines() {
        let t: serde_json::Value = serde_json::from_str(line).unwrap();
        let solved = t["solved"].as_bool().unwrap();
        let v = if solved { t["samples"].as_u64().unwrap() } else { t["max_samples"].as_u64().unwrap() };
        let key = (t["task"].as_str().unwrap().to_string(), t["algo"].as_str().unwrap().to_string());
        g.entry(key).or_default().push((t["seed"].as_u64().unwrap(), v.max(1) as f64, solved, t["wall_s"].as_f64().unwrap()));
    }
    g
}

/// The report's row for one group, computed here from the definitions report.md states.
fn expected_row(algo: &str, trials: &mut [Counted]) -> String {
    trials.sort_by_key(|t| t.0);
    let wall = trials.iter().map(|t| t.3).sum::<f64>() / trials.len() as f64;
    let mut v: Vec<f64> = trials.iter().map(|t| t.1).collect();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let median = if n % 2 == 1 { v[n / 2] } else { (v[n / 2 - 1] + v[n / 2]) / 2.0 };
    let mean = v.iter().sum::<f64>() / n as f64;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    let geo = (v.iter().map(|x| x.ln()).sum::<f64>() / n as f64).exp();
    let solved = trials.iter().filter(|t| t.2).count();
    format!(
        "| {algo} | {n} | {solved} | {:.3} | {median:.1} | {mean:.1} | {:.1} | {geo:.1} | {wall:.4} |",
        solved as f64 / n as f64,
        sd / (n as f64).sqrt()
    )
}

#[test]
fn the_report_draws_every_figure_and_states_the_numbers() {
    let out = tmp("full");
    let o = curio(&["report", DATA, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let mut groups = groups();
    let tasks: std::collections::BTreeSet<String> = groups.keys().map(|k| k.0.clone()).collect();
    assert!(tasks.len() >= 2 && groups.len() >= 4, "the committed log covers several tasks and configurations");
    assert!(groups.values().flatten().any(|t| !t.2), "the committed log has an unsolved trial to draw at its cap");
    for task in &tasks {
        for (kind, size) in [("samples", SAMPLES_SIZE), ("welch", WELCH_SIZE)] {
            let stem = format!("{kind}-{task}");
            assert_eq!(png_size(&out.join(format!("{stem}.png"))), size, "{stem}.png");
            assert_svg(&out.join(format!("{stem}.svg")), size);
            assert!(md.contains(&format!("]({stem}.png)")), "report.md embeds {stem}.png");
        }
    }
    for ((_, algo), trials) in groups.iter_mut() {
        let row = expected_row(algo, trials);
        assert!(md.lines().any(|l| l == row), "report.md lacks the row {row}\n{md}");
    }
    assert!(md.contains("(t = "), "the Welch p-values are stated with t and df");

    // Same input, same bytes.
    let again = tmp("again");
    assert!(curio(&["report", DATA, "--out", again.to_str().unwrap()]).status.success());
    let mut files: Vec<_> = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name()).collect();
    files.sort();
    assert_eq!(files.len(), 1 + 4 * tasks.len(), "{files:?}");
    for f in &files {
        assert_eq!(std::fs::read(out.join(f)).unwrap(), std::fs::read(again.join(f)).unwrap(), "{f:?} differs between runs");
    }

    // Bad input is one line and leaves the earlier report as it was.
    let notes = out.join("notes.jsonl");
    std::fs::write(&notes, "my notes\n").unwrap();
    let empty = out.join("empty.jsonl");
    std::fs::write(&empty, "").unwrap();
    for (input, says) in [(&notes, "not a sweep trial"), (&empty, "no trials"), (&out.join("missing.jsonl"), "cannot read")] {
        let o = curio(&["report", input.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
        assert!(lines.len() == 1 && lines[0].starts_with("error: ") && lines[0].contains(says), "{err:?}");
        assert_eq!(std::fs::read_to_string(out.join("report.md")).unwrap(), md);
    }
    std::fs::remove_dir_all(&out).unwrap();
    std::fs::remove_dir_all(&again).unwrap();
}

#[test]
fn a_run_folder_gives_its_search_tree_figure() {
    let run = tmp("run");
    let o = curio(&["plan", "blocks-3", "--seed", "3", "--out", run.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let tree: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(run.join("tree.json")).unwrap()).unwrap();
    let depths: Vec<u64> = tree["nodes"].as_array().unwrap().iter().map(|n| n["depth"].as_u64().unwrap()).collect();
    let out = tmp("tree");
    let o = curio(&["report", "--run", run.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(png_size(&out.join("tree.png")), (900, 540));
    assert_svg(&out.join("tree.svg"), (900, 540));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let deepest = depths.iter().max().unwrap();
    assert!(md.contains(&format!("{} nodes, deepest at depth {deepest}, from", depths.len())), "{md}");
    assert!(md.contains("](tree.png)") && !md.contains("trials from"), "{md}");

    // Logs and a run together: both sections, one report.
    let o = curio(&["report", DATA, "--run", run.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let both = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(both.contains("trials from") && both.contains("](tree.png)"), "{both}");

    // A folder without a tree is one error line and changes nothing.
    let o = curio(&["report", "--run", out.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).starts_with("error: cannot read"), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(out.join("report.md")).unwrap(), both);
    assert_eq!(curio(&["report", "--out", out.to_str().unwrap()]).status.code(), Some(2), "neither logs nor a run");
    std::fs::remove_dir_all(&run).unwrap();
    std::fs::remove_dir_all(&out).unwrap();
}
