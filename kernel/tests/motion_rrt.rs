//! RRT-Connect and shortcutting on configuration spaces with box obstacles: paths are found,
//! are valid when re-checked finely, are reproducible from the seed, and bad input is an error.

use curio::motion::{Bounds, MotionError, Path, RrtConfig, RrtConnect};
use curio::rng::stream;

/// Axis-aligned boxes (lo, hi) in n dimensions; a configuration is valid outside all of them.
struct Boxes(Vec<(Vec<f32>, Vec<f32>)>);

impl Boxes {
    /// Valid against the true boxes.
    fn valid(&self, q: &[f32]) -> bool {
        self.valid_padded(q, 0.0)
    }

    /// Valid against boxes grown by `pad`: the planner checks motions at its resolution `r`, so
    /// growing obstacles by `r / 2` makes every point between two checked samples safe too.
    fn valid_padded(&self, q: &[f32], pad: f32) -> bool {
        !self.0.iter().any(|(lo, hi)| q.iter().zip(lo.iter().zip(hi)).all(|(v, (l, h))| *v >= l - pad && *v <= h + pad))
    }
}

/// A 2-D maze in the unit square: three staggered walls with alternating gaps plus blocks.
fn maze() -> Boxes {
    Boxes(vec![
        (vec![0.2, 0.0], vec![0.25, 0.8]),
        (vec![0.45, 0.2], vec![0.5, 1.0]),
        (vec![0.7, 0.0], vec![0.75, 0.8]),
        (vec![0.05, 0.85], vec![0.15, 0.95]),
        (vec![0.55, 0.05], vec![0.65, 0.12]),
    ])
}

/// Half the 2-D planners' check resolution.
const PAD: f32 = 0.0025;

fn config_2d() -> RrtConfig {
    RrtConfig { step: 0.05, resolution: 0.005, max_iterations: 5000, max_nodes: 8000, shortcut_iterations: 50 }
}

/// Every segment of `path` checked at `res` (much finer than the planner's resolution).
fn path_valid(path: &Path, res: f32, valid: &dyn Fn(&[f32]) -> bool) -> bool {
    let dim = path.dim();
    let mut q = vec![0.0; dim];
    for w in 0..path.len().saturating_sub(1) {
        let (a, b) = (path.waypoint(w), path.waypoint(w + 1));
        let d: f32 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f32>().sqrt();
        let n = (d / res).ceil().max(1.0) as usize;
        for k in 0..=n {
            let t = k as f32 / n as f32;
            for i in 0..dim {
                q[i] = a[i] + (b[i] - a[i]) * t;
            }
            if !valid(&q) {
                return false;
            }
        }
    }
    true
}

#[test]
fn finds_valid_paths_through_a_2d_maze() {
    let world = maze();
    let bounds = Bounds::new(vec![0.0, 0.0], vec![1.0, 1.0]).unwrap();
    let mut rrt = RrtConnect::new(2, config_2d()).unwrap();
    let mut path = Path::new(2);
    let (start, goal) = ([0.05, 0.05], [0.95, 0.05]);
    for seed in 0..10 {
        let mut rng = stream(seed, 1);
        let mut valid = |q: &[f32]| world.valid_padded(q, PAD);
        let stats = rrt.plan(&bounds, &start, &goal, &mut valid, &mut rng, &mut path).unwrap();
        assert!(stats.iterations > 0, "the maze has no straight-line solution");
        assert_eq!(path.waypoint(0), &start);
        assert_eq!(path.waypoint(path.len() - 1), &goal);
        assert!(path.waypoints().all(|w| bounds.contains(w)));
        assert!(path_valid(&path, 0.0002, &|q| world.valid(q)), "seed {seed}: path crosses an obstacle");
        // The maze forces the path over the first wall's top (y > 0.8) and under the second (y < 0.2).
        assert!(path.waypoints().any(|w| w[1] > 0.8) && path.length() > 2.0);
    }
}

#[test]
fn finds_valid_paths_in_7d_clutter() {
    let dim = 7;
    let mut boxes = Vec::new();
    let mut rng = stream(99, 0);
    // A slab across dimension 0 with a window, plus random blocks.
    boxes.push((vec![-0.2, -3.0, -3.0, -3.0, -3.0, -3.0, -3.0], vec![0.2, 1.0, 3.0, 3.0, 3.0, 3.0, 3.0]));
    for _ in 0..40 {
        let c: Vec<f32> = (0..dim).map(|_| curio::rng::uniform_f32(&mut rng, -2.5, 2.5)).collect();
        boxes.push((c.iter().map(|v| v - 0.35).collect(), c.iter().map(|v| v + 0.35).collect()));
    }
    let mut world = Boxes(boxes);
    let start = vec![-2.0f32; dim];
    let goal = vec![2.0f32; dim];
    world.0.retain(|(lo, hi)| {
        let inside = |q: &[f32]| q.iter().zip(lo.iter().zip(hi)).all(|(v, (l, h))| v >= l && v <= h);
        !inside(&start) && !inside(&goal)
    });
    let bounds = Bounds::new(vec![-3.0; dim], vec![3.0; dim]).unwrap();
    let cfg = RrtConfig { step: 0.4, resolution: 0.02, max_iterations: 4000, max_nodes: 8000, shortcut_iterations: 40 };
    let mut rrt = RrtConnect::new(dim, cfg).unwrap();
    let mut path = Path::new(dim);
    for seed in 0..3 {
        let mut valid = |q: &[f32]| world.valid_padded(q, 0.01);
        let stats = rrt.plan(&bounds, &start, &goal, &mut valid, &mut stream(seed, 2), &mut path).unwrap();
        assert!(stats.iterations > 0);
        assert!(path_valid(&path, 0.0005, &|q| world.valid(q)));
        assert_eq!(path.waypoint(path.len() - 1), goal.as_slice());
    }
}

#[test]
fn same_seed_same_path_different_seed_different_path() {
    let world = maze();
    let bounds = Bounds::new(vec![0.0, 0.0], vec![1.0, 1.0]).unwrap();
    let mut rrt = RrtConnect::new(2, config_2d()).unwrap();
    let mut a = Path::new(2);
    let mut b = Path::new(2);
    let mut c = Path::new(2);
    let mut valid = |q: &[f32]| world.valid_padded(q, PAD);
    rrt.plan(&bounds, &[0.05, 0.05], &[0.95, 0.05], &mut valid, &mut stream(5, 0), &mut a).unwrap();
    // A query in between must not influence the next one.
    rrt.plan(&bounds, &[0.05, 0.5], &[0.6, 0.9], &mut valid, &mut stream(6, 0), &mut c).unwrap();
    let mut rrt2 = RrtConnect::new(2, config_2d()).unwrap();
    rrt2.plan(&bounds, &[0.05, 0.05], &[0.95, 0.05], &mut valid, &mut stream(5, 0), &mut b).unwrap();
    assert_eq!(a, b);
    rrt.plan(&bounds, &[0.05, 0.05], &[0.95, 0.05], &mut valid, &mut stream(5, 0), &mut b).unwrap();
    assert_eq!(a, b);
    rrt.plan(&bounds, &[0.05, 0.05], &[0.95, 0.05], &mut valid, &mut stream(7, 0), &mut c).unwrap();
    assert_ne!(a, c);
}

#[test]
fn straight_line_when_free() {
    let bounds = Bounds::new(vec![0.0; 3], vec![1.0; 3]).unwrap();
    let mut rrt = RrtConnect::new(3, RrtConfig::default()).unwrap();
    let mut path = Path::new(3);
    let stats = rrt.plan(&bounds, &[0.1; 3], &[0.9; 3], &mut |_: &[f32]| true, &mut stream(0, 0), &mut path).unwrap();
    assert_eq!(stats.iterations, 0);
    assert_eq!(path.len(), 2);
}

#[test]
fn bad_input_is_an_error() {
    let world = maze();
    let bounds = Bounds::new(vec![0.0, 0.0], vec![1.0, 1.0]).unwrap();
    let mut rrt = RrtConnect::new(2, config_2d()).unwrap();
    let mut path = Path::new(2);
    let mut rng = stream(1, 0);
    let mut valid = |q: &[f32]| world.valid_padded(q, PAD);
    let r = rrt.plan(&bounds, &[f32::NAN, 0.1], &[0.9, 0.1], &mut valid, &mut rng, &mut path);
    assert_eq!(r, Err(MotionError::NonFinite("start")));
    let r = rrt.plan(&bounds, &[0.1, 0.1], &[0.9, f32::INFINITY], &mut valid, &mut rng, &mut path);
    assert_eq!(r, Err(MotionError::NonFinite("goal")));
    let r = rrt.plan(&bounds, &[0.1, 0.1, 0.1], &[0.9, 0.1], &mut valid, &mut rng, &mut path);
    assert_eq!(r, Err(MotionError::Dimension { expected: 2, got: 3 }));
    // Inside a wall, and outside the bounds.
    let r = rrt.plan(&bounds, &[0.22, 0.5], &[0.9, 0.1], &mut valid, &mut rng, &mut path);
    assert_eq!(r, Err(MotionError::InvalidStart));
    let r = rrt.plan(&bounds, &[0.1, 0.1], &[1.5, 0.1], &mut valid, &mut rng, &mut path);
    assert_eq!(r, Err(MotionError::InvalidGoal));
    assert!(Bounds::new(vec![1.0], vec![0.0]).is_err());
    assert!(Bounds::new(vec![f32::NAN], vec![0.0]).is_err());
    assert!(RrtConnect::new(0, RrtConfig::default()).is_err());
    assert!(RrtConnect::new(2, RrtConfig { step: 0.0, ..RrtConfig::default() }).is_err());
    assert!(RrtConnect::new(2, RrtConfig { resolution: f32::NAN, ..RrtConfig::default() }).is_err());
}

#[test]
fn enclosed_goal_reports_no_path() {
    // The goal sits inside a closed ring.
    let ring = Boxes(vec![
        (vec![0.6, 0.6], vec![0.9, 0.65]),
        (vec![0.6, 0.85], vec![0.9, 0.9]),
        (vec![0.6, 0.6], vec![0.65, 0.9]),
        (vec![0.85, 0.6], vec![0.9, 0.9]),
    ]);
    let bounds = Bounds::new(vec![0.0, 0.0], vec![1.0, 1.0]).unwrap();
    let cfg = RrtConfig { max_iterations: 300, ..config_2d() };
    let mut rrt = RrtConnect::new(2, cfg).unwrap();
    let mut path = Path::new(2);
    let mut valid = |q: &[f32]| ring.valid_padded(q, PAD);
    let r = rrt.plan(&bounds, &[0.1, 0.1], &[0.75, 0.75], &mut valid, &mut stream(3, 0), &mut path);
    assert_eq!(r, Err(MotionError::NoPath { iterations: 300 }));
}

#[test]
fn shortcutting_keeps_validity_and_never_lengthens() {
    let world = maze();
    let bounds = Bounds::new(vec![0.0, 0.0], vec![1.0, 1.0]).unwrap();
    let raw_cfg = RrtConfig { shortcut_iterations: 0, ..config_2d() };
    let mut rrt = RrtConnect::new(2, raw_cfg).unwrap();
    let mut path = Path::new(2);
    let mut valid = |q: &[f32]| world.valid_padded(q, PAD);
    rrt.plan(&bounds, &[0.05, 0.05], &[0.95, 0.05], &mut valid, &mut stream(11, 0), &mut path).unwrap();
    let before = (path.length(), path.len());
    let checks = rrt.shortcut(&mut path, &mut valid, 200, &mut stream(12, 0)).unwrap();
    assert!(checks > 0);
    assert!(path.length() <= before.0 + 1e-5);
    assert!(path.len() < before.1, "200 shortcut attempts removed no waypoint of a raw RRT path");
    assert!(path_valid(&path, 0.0002, &|q| world.valid(q)));
    assert_eq!(path.waypoint(0), &[0.05, 0.05]);
    assert_eq!(path.waypoint(path.len() - 1), &[0.95, 0.05]);
}

#[test]
fn raw_plan_has_the_verdict_of_the_shortcut_one_and_is_its_prefix() {
    // `plan` is `plan_raw` then shortcutting on the same stream: the same verdict on every
    // query, and the shortcut of the raw path is `plan`'s path.
    let world = maze();
    let bounds = Bounds::new(vec![0.0, 0.0], vec![1.0, 1.0]).unwrap();
    let cfg = RrtConfig { max_iterations: 60, max_nodes: 200, ..config_2d() };
    let mut rrt = RrtConnect::new(2, cfg).unwrap();
    let (mut full, mut raw) = (Path::new(2), Path::new(2));
    let mut valid = |q: &[f32]| world.valid_padded(q, PAD);
    let (mut found, mut failed) = (0, 0);
    for seed in 0..40 {
        let mut r = stream(seed, 3);
        let start = [curio::rng::uniform_f32(&mut r, 0.0, 1.0), curio::rng::uniform_f32(&mut r, 0.0, 1.0)];
        let goal = [curio::rng::uniform_f32(&mut r, 0.0, 1.0), curio::rng::uniform_f32(&mut r, 0.0, 1.0)];
        let (mut a, mut b) = (stream(seed, 4), stream(seed, 4));
        let planned = rrt.plan(&bounds, &start, &goal, &mut valid, &mut a, &mut full);
        let raw_planned = rrt.plan_raw(&bounds, &start, &goal, &mut valid, &mut b, &mut raw);
        assert_eq!(planned.is_ok(), raw_planned.is_ok(), "seed {seed}");
        match (planned, raw_planned) {
            (Ok(p), Ok(q)) => {
                found += 1;
                assert_eq!((p.iterations, p.nodes), (q.iterations, q.nodes));
                rrt.shortcut(&mut raw, &mut valid, cfg.shortcut_iterations, &mut b).unwrap();
                assert_eq!(raw, full, "seed {seed}");
                assert_eq!(a, b, "seed {seed}: the streams end in the same state");
            }
            (Err(e), Err(f)) => {
                failed += 1;
                assert_eq!(e, f);
            }
            _ => unreachable!(),
        }
    }
    assert!(found > 0 && failed > 0, "both verdicts occur ({found} found, {failed} failed)");
}
