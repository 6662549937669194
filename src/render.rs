//! `curio render DIR`: pictures of a solved run, because people judge a plan by looking at it — a
//! strip of its states (`strip.png`), an animation of the whole solution (`solution.gif`) and,
//! with `--tree`, its search tree (`tree.png`).
//!
//! The animation re-simulates the recorded plan from the recorded scene (start state from the
//! run's seed, every state checked bit for bit against run.json, as `curio replay` does): the
//! arm moves along each step's recorded joint trajectories, a picked object rides in the gripper
//! while it is carried, and every physics step of the settling that follows is the engine's own,
//! shown at the frame rate — nothing is interpolated but the arm's joints between waypoints.

use crate::CliError;
use crate::atomic::write_atomic;
use curio::Simulator;
use curio_rapier::RapierWorld;
use curio_rapier::run::{RunFile, Task, parse_profile, start_seed};
use curio_sims::arm::{Arm, Fingers, StepMotion, Vec3};
use curio_sims::physics::{Physics, PhysicsError, StepParams, Velocity};
use curio_sims::render::{ArmModel, Camera, Model, Rasterizer};
use curio_sims::scene::{BodyId, JointId, Pose, Scene};
use curio_sims::{Expander, ManipSim, TaskOptions, TaskSpec, Teleport};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `curio render`.
#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    /// The run folder (holding run.json; tree.json too for `--tree`).
    pub dir: PathBuf,
    /// Output folder (default DIR/render).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// A named view: `oblique`, `front`, or `top` (the released state-estimation camera: 3 m
    /// straight above the origin). `--eye` and `--target` replace it.
    #[arg(long, value_enum, default_value_t = View::Oblique)]
    pub camera: View,
    /// The camera's position `x,y,z` (m), looking at `--target`.
    #[arg(long, value_parser = parse_vec3, requires = "target")]
    pub eye: Option<Vec3>,
    /// The point `x,y,z` (m) the camera looks at from `--eye`.
    #[arg(long, value_parser = parse_vec3, requires = "eye")]
    pub target: Option<Vec3>,
    /// Vertical field of view in degrees.
    #[arg(long, default_value_t = 60.0)]
    pub fov: f32,
    /// Size of each picture, `WIDTHxHEIGHT` in pixels.
    #[arg(long, default_value = "320x240", value_parser = parse_size)]
    pub size: (usize, usize),
    /// Frames per second of the animation (1–50; GIF delays are whole hundredths of a second).
    #[arg(long, default_value_t = 15, value_parser = clap::value_parser!(u32).range(1..=50))]
    pub fps: u32,
    /// Also draw the search tree (node depth against insertion order, coloured by the highest
    /// object's height) from the folder's tree.json into tree.png / tree.svg.
    #[arg(long)]
    pub tree: bool,
}

/// The named camera views of `--camera`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum View {
    /// From the front right, above the placement annulus: the arm and every object.
    Oblique,
    /// From +x at table height: how high things are stacked.
    Front,
    /// Straight down from 3 m (the released state-estimation camera).
    Top,
}

pub(crate) fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let v: Vec<f32> = s.split(',').map(|p| p.trim().parse::<f32>().map_err(|e| format!("'{p}': {e}"))).collect::<Result<_, _>>()?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(Vec3::new(x, y, z)),
        _ => Err(format!("'{s}' is not three finite numbers x,y,z")),
    }
}

pub(crate) fn parse_size(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("'{s}' is not WIDTHxHEIGHT with both in 8..=4096");
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let (w, h) = (w.trim().parse::<usize>().map_err(|_| bad())?, h.trim().parse::<usize>().map_err(|_| bad())?);
    if !(8..=4096).contains(&w) || !(8..=4096).contains(&h) {
        return Err(bad());
    }
    Ok((w, h))
}

impl RenderArgs {
    pub(crate) fn camera(&self) -> Result<Camera, CliError> {
        let (eye, target) = match (self.eye, self.target, self.camera) {
            (Some(e), Some(t), _) => (e, t),
            (_, _, View::Oblique) => (Vec3::new(1.25, -1.25, 1.05), Vec3::new(0.1, 0.0, 0.3)),
            (_, _, View::Front) => (Vec3::new(1.8, 0.0, 0.6), Vec3::new(0.0, 0.0, 0.35)),
            (_, _, View::Top) => return Camera::top_down(Vec3::ZERO, 3.0, self.fov).map_err(|e| CliError::Input(format!("--fov: {e}"))),
        };
        Camera::look_at(eye, target, Vec3::Z, self.fov).map_err(|e| CliError::Input(format!("--eye/--target/--fov: {e}")))
    }
}

/// How fast the arm's joints move between recorded waypoints in the animation (rad/s, the
/// fastest joint): the recorded paths have no timing, so this is a choice for the viewer.
const JOINT_SPEED: f64 = 1.5;
/// Seconds the animation shows the start state before the first step and the goal after the last.
const HOLD_START_S: f32 = 0.5;
const HOLD_END_S: f32 = 1.0;

/// A physics engine that keeps every body's pose after every step, so the animation shows the
/// settling as the engine computed it. Otherwise it is the engine it wraps, call for call, so
/// the replay's states are bit for bit the planner's.
#[derive(Clone)]
struct Recorder<P> {
    inner: P,
    /// Every body's pose after each step, step after step.
    log: Vec<Pose>,
    /// Per expansion (the first step after a restore): where in `log` it starts and every body's
    /// pose just before its first step — after the macro-action moved what it moved.
    starts: Vec<(usize, Vec<Pose>)>,
    restored: bool,
}

impl<P: Physics> Recorder<P> {
    fn poses(&self) -> Vec<Pose> {
        BodyId::all(self.inner.body_count()).map(|b| self.inner.pose(b)).collect()
    }
}

impl<P: Physics> Physics for Recorder<P> {
    type Snapshot = P::Snapshot;
    fn build(scene: &Scene, params: StepParams) -> Result<Self, PhysicsError> {
        Ok(Recorder { inner: P::build(scene, params)?, log: Vec::new(), starts: Vec::new(), restored: false })
    }
    fn params(&self) -> StepParams {
        self.inner.params()
    }
    fn body_count(&self) -> usize {
        self.inner.body_count()
    }
    fn is_dynamic(&self, body: BodyId) -> bool {
        self.inner.is_dynamic(body)
    }
    fn pose(&self, body: BodyId) -> Pose {
        self.inner.pose(body)
    }
    fn set_pose(&mut self, body: BodyId, pose: Pose) {
        self.inner.set_pose(body, pose)
    }
    fn velocity(&self, body: BodyId) -> Velocity {
        self.inner.velocity(body)
    }
    fn set_velocity(&mut self, body: BodyId, velocity: Velocity) {
        self.inner.set_velocity(body, velocity)
    }
    fn wake_all(&mut self) {
        self.inner.wake_all()
    }
    fn add_link(&mut self, a: BodyId, b: BodyId) -> Result<(), PhysicsError> {
        self.inner.add_link(a, b)
    }
    fn remove_link(&mut self, a: BodyId, b: BodyId) -> bool {
        self.inner.remove_link(a, b)
    }
    fn has_link(&self, a: BodyId, b: BodyId) -> bool {
        self.inner.has_link(a, b)
    }
    fn remove_joint(&mut self, joint: JointId) -> bool {
        self.inner.remove_joint(joint)
    }
    fn has_joint(&self, joint: JointId) -> bool {
        self.inner.has_joint(joint)
    }
    fn step(&mut self) {
        if self.restored {
            self.restored = false;
            let before = self.poses();
            self.starts.push((self.log.len(), before));
        }
        self.inner.step();
        for b in BodyId::all(self.inner.body_count()) {
            self.log.push(self.inner.pose(b));
        }
    }
    fn snapshot(&self) -> Self::Snapshot {
        self.inner.snapshot()
    }
    fn restore(&mut self, snapshot: &Self::Snapshot) {
        self.restored = true;
        self.inner.restore(snapshot)
    }
    fn distance(&self, a: BodyId, b: BodyId) -> f32 {
        self.inner.distance(a, b)
    }
}

/// One macro-action as the animation shows it.
struct StepFrames {
    /// Every body's pose before it (the previous step's end).
    before: Vec<Pose>,
    /// Every body's pose after the macro-action moved what it moved, before physics ran.
    moved: Vec<Pose>,
    /// Every body's poses after each physics step of its settling (and hold test).
    settle: Vec<Vec<Pose>>,
    /// Every body's pose at its end.
    after: Vec<Pose>,
    /// The recorded arm motion.
    motion: Option<StepMotion>,
}

/// The run re-simulated: the poses at the start, and each step's frames.
struct Replay {
    start: Vec<Pose>,
    steps: Vec<StepFrames>,
    goal_reached: bool,
}

/// The scene, the arm (when the run used one), and the re-simulated plan of `run`.
struct Rendered {
    spec: TaskSpec,
    arm: Option<(Arm, Fingers)>,
    replay: Replay,
}

fn load_run(dir: &Path) -> Result<RunFile, CliError> {
    let path = dir.join("run.json");
    let text = std::fs::read_to_string(&path).map_err(|e| CliError::Input(format!("cannot read '{}': {e}", path.display())))?;
    serde_json::from_str(&text).map_err(|e| CliError::Input(format!("'{}' is not a curio run file: {e}", path.display())))
}

/// The task `run` was planned on, as a scene.
fn task_spec(run: &RunFile) -> Result<TaskSpec, String> {
    let options = TaskOptions::profile(parse_profile(&run.profile)?);
    if let Some(scene) = &run.scene {
        return scene.load(&options);
    }
    match Task::by_name(&run.task)? {
        Task::Physical(name) => curio_sims::task_spec(name, &options).map_err(|e| e.to_string()),
        Task::Simple2d | Task::Blocks(_) => Err(format!("task '{}' is analytic and has no scene to render", run.task)),
    }
}

fn resimulate(run: &RunFile) -> Result<Rendered, String> {
    if run.solved != (run.status == "solved") {
        return Err(format!("the run file contradicts itself: solved is {} but status is '{}'", run.solved, run.status));
    }
    if !run.solved || run.plan.is_empty() {
        return Err(format!("the run holds no plan to render (status {})", run.status));
    }
    let spec = task_spec(run)?;
    // The animation follows the recorded arm motions, which the replay below does not re-plan:
    // a run is drawn only if `curio replay` accepts it, motions included, so an edited motion
    // (a deleted waypoint, a joint value of 1e300) is refused rather than animated.
    if run.arm || run.plan.iter().any(|s| s.motion.is_some()) {
        curio_rapier::run::replay_run(run).map_err(|e| e.to_string())?;
    }
    if run.arm {
        let mut expander = curio_rapier::run::arm_expander(&spec, run.robot.as_deref())?;
        let planner = expander.planner();
        let arm = planner.arm().clone();
        // The fingers open as for the tasks' 0.1 m cubes: wide enough to read as a gripper.
        let fingers = planner.fingers(0.1 * arm.scale() as f32);
        let replay = replay_on(&spec, expander, run)?;
        Ok(Rendered { spec, arm: Some((arm, fingers)), replay })
    } else {
        let replay = replay_on(&spec, Teleport, run)?;
        Ok(Rendered { spec, arm: None, replay })
    }
}

fn replay_on<E: Expander>(spec: &TaskSpec, expander: E, run: &RunFile) -> Result<Replay, String> {
    let mut sim = ManipSim::<Recorder<RapierWorld>, E>::with_expander(spec.clone(), expander).map_err(|e| e.to_string())?;
    let root = sim.start_state(start_seed(run.seed)).map_err(|e| e.to_string())?;
    let mut obs = vec![0.0; sim.spec().obs_dim];
    sim.observe(&root, &mut obs);
    if run.start_state.len() != obs.len() || run.start_state.iter().zip(&obs).any(|(a, b)| a.to_bits() != b.to_bits()) {
        return Err(format!("the recorded start state does not match task '{}' with seed {}", run.task, run.seed));
    }
    sim.load(&root);
    let start = sim.world().poses();
    let mut motions = Vec::with_capacity(run.plan.len());
    for (k, step) in run.plan.iter().enumerate() {
        motions.push(match &step.motion {
            None => None,
            Some(m) => Some(serde_json::from_value::<StepMotion>(m.clone()).map_err(|e| format!("step {k}'s recorded arm motion: {e}"))?),
        });
    }
    let n = sim.world().inner.body_count();
    let mut steps: Vec<StepFrames> = Vec::with_capacity(run.plan.len());
    let mut seen = sim.world().log.len();
    let mut before = start.clone();
    let replayed = curio::replay_records(&mut sim, root, &run.plan, |sim, k| {
        let world = sim.world();
        let after = world.poses();
        let (first, moved) =
            world.starts.last().filter(|(at, _)| *at >= seen).map_or((world.log.len(), before.clone()), |(at, p)| (*at, p.clone()));
        let settle = world.log[first..].chunks_exact(n).map(<[Pose]>::to_vec).collect();
        seen = world.log.len();
        steps.push(StepFrames { before: std::mem::replace(&mut before, after.clone()), moved, settle, after, motion: motions[k].take() });
    })
    .map_err(|e| format!("plan {e}"))?;
    Ok(Replay { start, steps, goal_reached: replayed.goal_reached })
}

/// One frame of the animation: every body's pose and, with an arm, its joint values.
struct Frame {
    poses: Vec<Pose>,
    q: Option<Vec<f64>>,
}

/// The most frames one recorded arm path gets: a minute at 50 fps. An arm path the planner
/// recorded takes seconds; the cap keeps a path whose joint values were edited to 1e300 from
/// asking for more frames than memory holds.
const MAX_PATH_FRAMES: usize = 3000;

/// Joint values along `path` (waypoints, each a configuration) at `fps`, moving the fastest joint
/// at [`JOINT_SPEED`] (faster on a path longer than [`MAX_PATH_FRAMES`] frames); the last frame
/// is the last waypoint. At least one frame for a path with a waypoint.
pub(crate) fn along(path: &[Vec<f64>], fps: u32) -> Vec<Vec<f64>> {
    let Some(last) = path.last() else { return Vec::new() };
    let seg: Vec<f64> = path.windows(2).map(|w| w[0].iter().zip(&w[1]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)).collect();
    let total: f64 = seg.iter().sum();
    // `as usize` saturates (and maps NaN to 0), so the cap bounds every total.
    let n = ((total / JOINT_SPEED * fps as f64).ceil() as usize).clamp(1, MAX_PATH_FRAMES);
    (1..=n)
        .map(|k| {
            let mut s = total * k as f64 / n as f64;
            for (i, &len) in seg.iter().enumerate() {
                if s <= len && len > 0.0 {
                    let t = s / len;
                    return path[i].iter().zip(&path[i + 1]).map(|(a, b)| a + (b - a) * t).collect();
                }
                s -= len;
            }
            last.clone()
        })
        .collect()
}

fn rows(path: &[Vec<f32>]) -> Vec<Vec<f64>> {
    path.iter().map(|q| q.iter().map(|&v| v as f64).collect()).collect()
}

/// The animation's frames: the start held, then per step the arm's approach, its carry (the
/// moved bodies riding in the gripper), and the settling shown at `fps` while the arm returns
/// home, then the goal held.
fn timeline(r: &Rendered, fps: u32) -> Vec<Frame> {
    let dt = r.spec.settle.params.dt;
    // Physics steps per animation frame.
    let stride = (1.0 / (fps as f32 * dt)).max(1.0);
    let home = r.arm.as_ref().map(|(a, _)| a.home().to_vec());
    let mut frames = Vec::new();
    let hold = |frames: &mut Vec<Frame>, poses: &[Pose], secs: f32| {
        for _ in 0..((secs * fps as f32).ceil() as usize).max(1) {
            frames.push(Frame { poses: poses.to_vec(), q: home.clone() });
        }
    };
    hold(&mut frames, &r.replay.start, HOLD_START_S);
    let mut fk_model = r.arm.as_ref().map(|(arm, fingers)| {
        let mut m = Model::new();
        ArmModel::add_to(&mut m, arm, *fingers).map(|am| (am, m))
    });
    for step in &r.replay.steps {
        let (approach, carry, back) = match (&step.motion, &home) {
            (Some(StepMotion::PickPlace { approach, carry, retreat }), Some(_)) => (rows(approach), rows(carry), rows(retreat)),
            (Some(StepMotion::Link { q, .. }), Some(h)) => {
                let q: Vec<f64> = q.iter().map(|&v| v as f64).collect();
                (vec![h.clone(), q.clone()], Vec::new(), vec![q, h.clone()])
            }
            _ => (Vec::new(), Vec::new(), Vec::new()),
        };
        for q in along(&approach, fps) {
            frames.push(Frame { poses: step.before.clone(), q: Some(q) });
        }
        // The bodies the macro-action moved ride in the gripper, fixed relative to the TCP where
        // the carry starts.
        let moved: Vec<usize> = r
            .spec
            .objects
            .iter()
            .map(|b| b.index())
            .filter(|&b| step.moved.get(b).is_some_and(|m| Some(m) != step.before.get(b)))
            .collect();
        if let (Some((arm, _)), Some(Ok((am, model))), Some(q0)) = (&r.arm, &mut fk_model, carry.first()) {
            let mut scratch = vec![Pose::IDENTITY; model.len()];
            let tcp0 = am.place(arm, q0, &mut scratch);
            let grip: Vec<(usize, Pose)> = moved.iter().map(|&b| (b, tcp0.inverse() * step.before[b])).collect();
            for q in along(&carry, fps) {
                let tcp = am.place(arm, &q, &mut scratch);
                let mut poses = step.before.clone();
                for &(b, rel) in &grip {
                    poses[b] = tcp * rel;
                }
                frames.push(Frame { poses, q: Some(q) });
            }
        }
        let back = along(&back, fps);
        let settle_frames = (step.settle.len() as f32 / stride).ceil() as usize;
        let n = settle_frames.max(back.len()).max(1);
        for k in 0..n {
            let poses = if step.settle.is_empty() {
                step.after.clone()
            } else {
                let i = (((k + 1) as f32 * stride).round() as usize).clamp(1, step.settle.len()) - 1;
                if k + 1 >= settle_frames { step.after.clone() } else { step.settle[i].clone() }
            };
            let q = back.get(k).or(back.last()).cloned().or_else(|| home.clone());
            frames.push(Frame { poses, q });
        }
    }
    let end = r.replay.steps.last().map_or(&r.replay.start, |s| &s.after).clone();
    hold(&mut frames, &end, HOLD_END_S);
    frames
}

/// Draws pictures of a scene (and arm) for frames.
struct Painter {
    model: Model,
    arm: Option<(Arm, ArmModel)>,
    bodies: usize,
    raster: Rasterizer,
    camera: Camera,
    poses: Vec<Pose>,
}

impl Painter {
    fn new(r: &Rendered, camera: Camera, (w, h): (usize, usize)) -> Result<Painter, String> {
        let mut model = Model::from_scene(&r.spec.scene).map_err(|e| e.to_string())?;
        let bodies = model.len();
        let arm = match &r.arm {
            Some((arm, fingers)) => Some((arm.clone(), ArmModel::add_to(&mut model, arm, *fingers).map_err(|e| e.to_string())?)),
            None => None,
        };
        let raster = Rasterizer::new(w, h).map_err(|e| e.to_string())?;
        let poses = vec![Pose::IDENTITY; model.len()];
        Ok(Painter { model, arm, bodies, raster, camera, poses })
    }

    fn paint(&mut self, body_poses: &[Pose], q: Option<&[f64]>, out: &mut [u8]) -> Result<(), String> {
        self.poses[..self.bodies].copy_from_slice(&body_poses[..self.bodies]);
        if let Some((arm, am)) = &mut self.arm {
            am.place(arm, q.unwrap_or(arm.home()), &mut self.poses);
        }
        self.raster.render(&self.model, &self.poses, &self.camera, out).map_err(|e| e.to_string())
    }
}

/// Gap between the strip's pictures (px).
const STRIP_GAP: usize = 4;
/// Outline of the goal's picture in the strip.
const GOAL_OUTLINE: [u8; 3] = [40, 170, 60];

fn strip(painter: &mut Painter, r: &Rendered, (w, h): (usize, usize)) -> Result<(Vec<u8>, usize), String> {
    let home = r.arm.as_ref().map(|(a, _)| a.home().to_vec());
    let states: Vec<&Vec<Pose>> = std::iter::once(&r.replay.start).chain(r.replay.steps.iter().map(|s| &s.after)).collect();
    let sw = states.len() * w + (states.len() - 1) * STRIP_GAP;
    let mut img = vec![255u8; sw * h * 3];
    let mut pic = vec![0u8; w * h * 3];
    for (k, poses) in states.iter().enumerate() {
        painter.paint(poses, home.as_deref(), &mut pic)?;
        let goal = k + 1 == states.len() && r.replay.goal_reached;
        let x0 = k * (w + STRIP_GAP);
        for y in 0..h {
            let row = &mut img[(y * sw + x0) * 3..(y * sw + x0 + w) * 3];
            row.copy_from_slice(&pic[y * w * 3..(y + 1) * w * 3]);
            if goal {
                // A 3-pixel outline marks the state the goal holds in.
                for x in 0..w {
                    if y < 3 || y + 3 >= h || x < 3 || x + 3 >= w {
                        row[x * 3..x * 3 + 3].copy_from_slice(&GOAL_OUTLINE);
                    }
                }
            }
        }
    }
    Ok((img, sw))
}

fn gif_of(painter: &mut Painter, frames: &[Frame], (w, h): (usize, usize), fps: u32, bar: &ProgressBar) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    {
        let mut enc = gif::Encoder::new(&mut out, w as u16, h as u16, &[]).map_err(|e| e.to_string())?;
        enc.set_repeat(gif::Repeat::Infinite).map_err(|e| e.to_string())?;
        let delay = ((100.0 / fps as f32).round() as u16).max(2);
        let mut rgb = vec![0u8; w * h * 3];
        for f in frames {
            painter.paint(&f.poses, f.q.as_deref(), &mut rgb)?;
            // The pictures are flat-shaded, so most frames have few colours: gif keeps them exactly
            // when there are at most 256, and quantises (NeuQuant) otherwise.
            let mut frame = gif::Frame::from_rgb_speed(w as u16, h as u16, &rgb, 10);
            frame.delay = delay;
            enc.write_frame(&frame).map_err(|e| e.to_string())?;
            bar.inc(1);
        }
        // Writes the trailer; dropping the encoder would do so too but could not report a failure.
        enc.into_inner().map_err(|e| e.to_string())?;
    }
    Ok(out)
}

/// Runs `curio render`.
pub fn render(args: &RenderArgs) -> Result<ExitCode, CliError> {
    let camera = args.camera()?;
    let run = load_run(&args.dir)?;
    let path = args.dir.join("run.json");
    let fail = |e: String| CliError::Input(format!("'{}': {e}", path.display()));
    let out = args.out.clone().unwrap_or_else(|| args.dir.join("render"));
    let tree = if args.tree { Some(read_tree(&args.dir)?) } else { None };
    let rendered = resimulate(&run).map_err(fail)?;
    crate::run::ensure_writable(&out)?;
    let frames = timeline(&rendered, args.fps);
    let mut painter = Painter::new(&rendered, camera, args.size).map_err(fail)?;
    let bar = ProgressBar::with_draw_target(Some(frames.len() as u64), ProgressDrawTarget::hidden());
    if std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::stderr());
    }
    if let Ok(style) = ProgressStyle::with_template("{msg} {bar:40} {pos}/{len} frames, {elapsed}") {
        bar.set_style(style);
    }
    bar.set_message("render");
    let (img, sw) = strip(&mut painter, &rendered, args.size).map_err(fail)?;
    let png = crate::report::encode_png(&img, (sw as u32, args.size.1 as u32)).map_err(fail)?;
    write_atomic(&out.join("strip.png"), &png)?;
    let gif = gif_of(&mut painter, &frames, args.size, args.fps, &bar).map_err(fail)?;
    bar.finish_and_clear();
    write_atomic(&out.join("solution.gif"), &gif)?;
    if let Some((depths, heights)) = tree {
        let title = format!("search tree of {} (colour: highest object, m)", args.dir.display());
        crate::report::tree_figure(&out.join("tree"), &title, &depths, Some(&heights))?;
    }
    let secs = frames.len() as f32 / args.fps as f32;
    println!(
        "{}: {} states in strip.png, {} frames ({secs:.1} s) in solution.gif{} -> {}",
        run.task,
        rendered.replay.steps.len() + 1,
        frames.len(),
        if args.tree { ", tree.png" } else { "" },
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Node depths and the highest movable object's height (z of its centre) per node, in insertion
/// order, from a run folder's tree.json and run.json.
fn read_tree(dir: &Path) -> Result<(Vec<u32>, Vec<f32>), CliError> {
    let run = load_run(dir)?;
    let spec = task_spec(&run).map_err(|e| CliError::Input(format!("'{}': {e}", dir.join("run.json").display())))?;
    let path = dir.join("tree.json");
    let text = std::fs::read_to_string(&path).map_err(|e| CliError::Input(format!("cannot read '{}': {e}", path.display())))?;
    let tree = curio::TreeData::from_json(&text).map_err(|e| CliError::Input(format!("'{}': {e}", path.display())))?;
    let (w, k) = (spec.row_len(), spec.k());
    let height = |obs: &[f32]| (0..k).filter_map(|i| obs.get(w * i + 2).copied()).fold(f32::NEG_INFINITY, f32::max);
    Ok((tree.nodes.iter().map(|n| n.depth).collect(), tree.nodes.iter().map(|n| height(&n.obs)).collect()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regression_a_huge_recorded_joint_path_gets_a_bounded_number_of_frames() {
        // A run.json whose arm motion was edited to a joint value of 1e300 asked `along` for
        // usize::MAX frames (an allocation failure, after minutes of trying).
        for end in [1e300, f64::MAX, 1e12] {
            let frames = along(&[vec![0.0, 0.0], vec![end, 0.0]], 50);
            assert!(!frames.is_empty() && frames.len() <= MAX_PATH_FRAMES, "{end}: {}", frames.len());
            assert_eq!(frames.last(), Some(&vec![end, 0.0]));
        }
        assert_eq!(along(&[vec![0.0], vec![1.5]], 10).len(), 10, "an ordinary path keeps its speed");
    }
}
