//! `curio render` end to end: a solved arm run gives a strip with one picture per state, a GIF
//! whose frames are the size asked for and as many as the command reports (more at a higher
//! frame rate, the same bytes every time), a tree picture; a corrupted, missing, tampered or
//! analytic run folder is one error line and exit 2.

mod common;

use common::{curio, one_error_line, run_json};
use std::path::Path;

fn tmp(name: &str) -> common::Tmp {
    common::tmp_in("curio-render-", name)
}

/// Frames and their (width, height), and the sum of their delays (hundredths of a second).
fn gif_frames(path: &Path) -> (Vec<(u16, u16)>, u32) {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::RGBA);
    let mut d = opts.read_info(std::fs::File::open(path).unwrap()).unwrap();
    let (w, h) = (d.width(), d.height());
    let mut sizes = Vec::new();
    let mut delay = 0;
    while let Some(f) = d.read_next_frame().unwrap() {
        assert_eq!((f.left, f.top), (0, 0));
        sizes.push((f.width, f.height));
        delay += f.delay as u32;
    }
    assert!(sizes.iter().all(|&s| s == (w, h)), "every frame covers the whole {w}×{h} screen");
    (sizes, delay)
}

fn png_size(path: &Path) -> (u32, u32) {
    let d = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let r = d.read_info().unwrap();
    let info = r.info();
    (info.width, info.height)
}

/// The frame count `curio render` reports on stdout.
fn reported_frames(stdout: &[u8]) -> usize {
    let s = String::from_utf8_lossy(stdout);
    let before = s.split(" frames").next().unwrap();
    before.rsplit(' ').next().unwrap().parse().unwrap_or_else(|_| panic!("no frame count in {s:?}"))
}

#[test]
fn a_solved_arm_run_renders_a_strip_a_gif_and_its_tree() {
    let run = tmp("run");
    let o = curio(&["plan", "two-stack", "--seed", "1", "--max-samples", "20000", "--out", run.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let steps = run_json(&run)["plan"].as_array().unwrap().len();
    assert!(steps >= 1 && run_json(&run)["arm"] == true);
    let out = tmp("pictures");
    let render = |out: &Path, size: &str, fps: &str, extra: &[&str]| {
        let mut args = vec!["render", run.to_str().unwrap(), "--out", out.to_str().unwrap(), "--size", size, "--fps", fps];
        args.extend_from_slice(extra);
        let o = curio(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        o
    };
    let o = render(&out, "64x48", "5", &["--tree"]);
    let frames = reported_frames(&o.stdout);
    let (sizes, delay) = gif_frames(&out.join("solution.gif"));
    assert_eq!(sizes.len(), frames, "the GIF holds the frames the command reports");
    assert!(sizes.iter().all(|&s| s == (64, 48)));
    assert_eq!(delay, 20 * frames as u32, "5 frames per second");
    // Held start (0.5 s) and goal (1 s), and for each step at least the arm's approach, carry and
    // the settling.
    assert!(frames >= 3 + 5 + 3 * steps, "{frames} frames for {steps} steps");
    // The start, each step's end (the last is the goal), side by side 4 pixels apart.
    assert_eq!(png_size(&out.join("strip.png")), ((steps as u32 + 1) * 64 + steps as u32 * 4, 48));
    assert_eq!(png_size(&out.join("tree.png")), (900, 540));
    // The same run renders to the same bytes; twice the frame rate, about twice the frames.
    let again = tmp("again");
    render(&again, "64x48", "5", &[]);
    assert_eq!(std::fs::read(out.join("solution.gif")).unwrap(), std::fs::read(again.join("solution.gif")).unwrap());
    assert!(!again.join("tree.png").exists());
    let fast = tmp("fast");
    let o = render(&fast, "84x84", "10", &["--camera", "top"]);
    let (sizes, _) = gif_frames(&fast.join("solution.gif"));
    assert_eq!(sizes.len(), reported_frames(&o.stdout));
    assert!(sizes.len() as f32 > 1.6 * frames as f32, "{} frames at 10 fps, {frames} at 5", sizes.len());
    assert!(sizes.iter().all(|&s| s == (84, 84)));
    // An explicit camera, into the default folder DIR/render.
    let o = curio(&["render", run.to_str().unwrap(), "--eye", "0,-2,1", "--target", "0,0,0.2", "--size", "32x32", "--fps", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(png_size(&run.join("render").join("strip.png")).1, 32);

    // A tampered recorded state does not re-simulate: refused, not drawn.
    let mut tampered = run_json(&run);
    let v = tampered["plan"][0]["state"][0].as_f64().unwrap();
    tampered["plan"][0]["state"][0] = serde_json::json!(v + 1e-3);
    let bad = tmp("tampered");
    std::fs::create_dir_all(&*bad).unwrap();
    std::fs::write(bad.join("run.json"), serde_json::to_string(&tampered).unwrap()).unwrap();
    let o = curio(&["render", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_error_line(&o).contains("different state"), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!bad.join("render").exists(), "nothing is written for a refused run");
}

#[test]
fn a_corrupted_missing_or_analytic_run_folder_is_one_error_line() {
    let dir = tmp("corrupt");
    std::fs::create_dir_all(&*dir).unwrap();
    std::fs::write(dir.join("run.json"), "{\"task\": \"two-stack\", \"plan\": [").unwrap();
    let o = curio(&["render", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_error_line(&o).contains("is not a curio run file"));

    let missing = tmp("missing");
    let o = curio(&["render", missing.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_error_line(&o).contains("cannot read"));

    let blocks = tmp("blocks");
    assert!(curio(&["plan", "blocks-3", "--seed", "3", "--out", blocks.to_str().unwrap()]).status.success());
    let o = curio(&["render", blocks.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(one_error_line(&o).contains("analytic"));

    for bad in [&["--size", "64"][..], &["--fps", "0"], &["--eye", "1,2"], &["--eye", "1,1,1"]] {
        let mut args = vec!["render", blocks.to_str().unwrap()];
        args.extend_from_slice(bad);
        let o = curio(&args);
        assert_eq!(o.status.code(), Some(2), "{bad:?}");
        one_error_line(&o);
    }
}
