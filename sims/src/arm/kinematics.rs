//! Forward kinematics, the geometric Jacobian and damped-least-squares inverse kinematics for a
//! [`Chain`], in f64 so that IK converges to 1e-4 m / 1e-3 rad without f32 round-off stalls.

use super::chain::{Chain, Frame, JointKind};
use curio::PlanRng;
use curio::rng::unit_f64;
use glam::{DQuat, DVec3};

/// FK output and workspace: every link frame in the world (the chain's mount, [`Chain::mount`],
/// is the base link's frame), plus each moving joint's world axis and anchor (what the Jacobian
/// needs). Sized once per chain.
#[derive(Debug, Clone)]
pub struct Fk {
    /// `frames[0]` is the base link (at the chain's mount), `frames[k + 1]` the child link of
    /// joint `k`.
    pub frames: Vec<Frame>,
    /// Per moving joint: (anchor point, unit axis) in the world.
    pub axes: Vec<(DVec3, DVec3)>,
}

impl Fk {
    /// Workspace for `chain`.
    pub fn new(chain: &Chain) -> Self {
        Self { frames: vec![Frame::IDENTITY; chain.joints().len() + 1], axes: vec![(DVec3::ZERO, DVec3::Z); chain.dof()] }
    }

    /// The tip link's frame (after [`Chain::forward`]).
    pub fn tip(&self) -> &Frame {
        self.frames.last().unwrap_or(&Frame::IDENTITY)
    }
}

impl Chain {
    /// Forward kinematics: fills `fk` with all link frames for joint values `q` (`dof()` long).
    /// Values are used as given (no clamping); `q` shorter than `dof()` leaves the rest at 0.
    pub fn forward(&self, q: &[f64], fk: &mut Fk) {
        self.forward_with::<true>(q, fk);
    }

    /// [`Chain::forward`] for the link frames only, leaving `fk.axes` as they were: the
    /// collision checks place capsules and need no Jacobian.
    pub fn forward_frames(&self, q: &[f64], fk: &mut Fk) {
        self.forward_with::<false>(q, fk);
    }

    #[inline]
    fn forward_with<const AXES: bool>(&self, q: &[f64], fk: &mut Fk) {
        // An unmoved chain's mount is the identity, the frame this walk always started from, so
        // its frames are bit for bit what they were before chains had mounts.
        let mut t = *self.mount();
        fk.frames[0] = t;
        let mut m = 0;
        for (k, j) in self.joints().iter().enumerate() {
            let jf = t.mul(&j.origin);
            t = match j.kind {
                JointKind::Fixed => jf,
                JointKind::Revolute => {
                    let v = q.get(m).copied().unwrap_or(0.0);
                    if AXES {
                        fk.axes[m] = (jf.translation, jf.rotation * j.axis);
                    }
                    m += 1;
                    if j.axis == DVec3::Z {
                        turn_about_z(&jf, v)
                    } else {
                        jf.mul(&Frame::new(DVec3::ZERO, DQuat::from_axis_angle(j.axis, v)))
                    }
                }
                JointKind::Prismatic => {
                    let v = q.get(m).copied().unwrap_or(0.0);
                    if AXES {
                        fk.axes[m] = (jf.translation, jf.rotation * j.axis);
                    }
                    m += 1;
                    jf.mul(&Frame::new(j.axis * v, DQuat::IDENTITY))
                }
            };
            fk.frames[k + 1] = t;
        }
    }

    /// The geometric Jacobian at the point `p` (usually the tip), after [`Chain::forward`]:
    /// column `i` = (linear; angular) velocity of a point rigidly at `p` per unit of joint `i`.
    pub fn jacobian(&self, fk: &Fk, p: DVec3, out: &mut [[f64; 6]]) {
        for ((col, &(anchor, axis)), &ji) in out.iter_mut().zip(&fk.axes).zip(self.moving()) {
            *col = match self.joints()[ji].kind {
                JointKind::Prismatic => [axis.x, axis.y, axis.z, 0.0, 0.0, 0.0],
                _ => {
                    let v = axis.cross(p - anchor);
                    [v.x, v.y, v.z, axis.x, axis.y, axis.z]
                }
            };
        }
    }
}

/// `f * Rz(v)` for a joint turning about its own z (every iiwa joint, most URDF arms): FK runs
/// for every IK iteration and every motion check, and the general product spends most of its
/// work multiplying by the zeros of the axis and rotating a zero translation. The terms kept
/// are exactly those of `DQuat::mul_quat` with `x1 = y1 = 0` in the same order, so the result
/// is the general product's bit for bit (up to the sign of an exact zero).
#[inline]
fn turn_about_z(f: &Frame, v: f64) -> Frame {
    // The same sine and cosine glam's own constructor takes (whichever math backend it uses).
    let turn = DQuat::from_axis_angle(DVec3::Z, v);
    let (s, c) = (turn.z, turn.w);
    let (x0, y0, z0, w0) = f.rotation.into();
    let rotation = DQuat::from_xyzw(x0 * c + y0 * s, -(x0 * s) + y0 * c, w0 * s + z0 * c, w0 * c - z0 * s);
    Frame { rotation, translation: f.translation }
}

/// What the IK target constrains.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IkMode {
    /// Position and orientation of the tip frame.
    Pose,
    /// Position only (reachability probes).
    Position,
}

/// What IK should achieve: a pose (or position) for one frame of the chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkTarget {
    /// The target pose in the world (the frame the chain's mount is given in).
    pub pose: Frame,
    /// The frame to place ([`Chain::frame_of`]); past the end means the chain's tip.
    pub frame: usize,
    /// Whether orientation counts.
    pub mode: IkMode,
}

impl IkTarget {
    /// The chain's tip at `pose`, position and orientation.
    pub fn tip(pose: Frame) -> Self {
        Self { pose, frame: usize::MAX, mode: IkMode::Pose }
    }
}

/// Damped-least-squares IK budgets and tolerances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkConfig {
    /// Iterations per attempt.
    pub max_iterations: u32,
    /// Random restarts after the seeded attempt fails (0 = seeded attempt only).
    pub restarts: u32,
    /// Position tolerance (m).
    pub position_tolerance: f64,
    /// Orientation tolerance (rad).
    pub rotation_tolerance: f64,
    /// Damping λ of `Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e`.
    pub damping: f64,
    /// Largest joint change per iteration (rad or m, max-norm); larger steps are scaled down.
    pub max_step: f64,
}

impl Default for IkConfig {
    fn default() -> Self {
        Self { max_iterations: 80, restarts: 8, position_tolerance: 1e-4, rotation_tolerance: 1e-3, damping: 0.02, max_step: 0.4 }
    }
}

/// Why IK gave up.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IkError {
    /// A target or seed value is NaN or infinite, or the seed has the wrong length.
    #[error("invalid IK input: {0}")]
    InvalidInput(&'static str),
    /// No attempt converged; the best residual is reported.
    #[error("IK did not converge (best position error {position_error} m, rotation error {rotation_error} rad)")]
    NoSolution {
        /// Smallest position error reached (m).
        position_error: f64,
        /// Rotation error at that attempt (rad).
        rotation_error: f64,
    },
}

/// Reusable IK workspace for one chain.
#[derive(Debug, Clone)]
pub struct IkSolver {
    fk: Fk,
    q: Vec<f64>,
    best: Vec<f64>,
    jac: Vec<[f64; 6]>,
    dq: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

/// The error between the target and the current tip: (position error, rotation vector).
fn pose_error(target: &Frame, tip: &Frame) -> (DVec3, DVec3) {
    let dp = target.translation - tip.translation;
    let mut dr = target.rotation * tip.rotation.conjugate();
    if dr.w < 0.0 {
        dr = -dr;
    }
    (dp, dr.to_scaled_axis())
}

impl IkSolver {
    /// Workspace for `chain`.
    pub fn new(chain: &Chain) -> Self {
        let n = chain.dof();
        Self {
            fk: Fk::new(chain),
            q: vec![0.0; n],
            best: vec![0.0; n],
            jac: vec![[0.0; 6]; n],
            dq: vec![0.0; n],
            lower: chain.lower().collect(),
            upper: chain.upper().collect(),
        }
    }

    /// The FK workspace (holds the frames of the last evaluated configuration).
    pub fn fk(&self) -> &Fk {
        &self.fk
    }

    /// Solves for joint values that put frame `target.frame` of `chain` at `target.pose`,
    /// within joint limits. The first attempt starts at `seed`, each restart at a uniformly
    /// random configuration from `rng`. On success returns the joint values (valid until the
    /// next call).
    pub fn solve(&mut self, chain: &Chain, target: &IkTarget, seed: &[f64], rng: &mut PlanRng, cfg: &IkConfig) -> Result<&[f64], IkError> {
        match self.solve_seeded(chain, target, seed, cfg) {
            Ok(_) => Ok(&self.best),
            Err(IkError::NoSolution { position_error, rotation_error }) => {
                self.solve_restarts(chain, target, rng, cfg, (position_error, rotation_error))
            }
            Err(e) => Err(e),
        }
    }

    /// The first attempt of [`IkSolver::solve`] alone: the descent from `seed`. It draws no
    /// random numbers, so its outcome is a function of the chain, target, seed and budgets.
    pub fn solve_seeded(&mut self, chain: &Chain, target: &IkTarget, seed: &[f64], cfg: &IkConfig) -> Result<&[f64], IkError> {
        let n = chain.dof();
        if seed.len() != n {
            return Err(IkError::InvalidInput("seed length differs from the chain's dof"));
        }
        let (target, tip_frame, mode) = self.checked(target)?;
        if seed.iter().any(|v| !v.is_finite()) {
            return Err(IkError::InvalidInput("non-finite target or seed"));
        }
        for ((q, s), (l, u)) in self.q.iter_mut().zip(seed).zip(self.lower.iter().zip(&self.upper)) {
            *q = s.clamp(*l, *u);
        }
        self.attempt(chain, &target, tip_frame, mode, cfg, (f64::INFINITY, f64::INFINITY))
    }

    /// The restarts of [`IkSolver::solve`] after a failed seeded attempt whose (position,
    /// rotation) error was `seeded_error`: each from a uniformly random configuration from
    /// `rng`, `cfg.restarts` of them at most.
    pub fn solve_restarts(
        &mut self,
        chain: &Chain,
        target: &IkTarget,
        rng: &mut PlanRng,
        cfg: &IkConfig,
        seeded_error: (f64, f64),
    ) -> Result<&[f64], IkError> {
        let (target, tip_frame, mode) = self.checked(target)?;
        let mut best_err = seeded_error;
        for _ in 0..cfg.restarts {
            for (q, (l, u)) in self.q.iter_mut().zip(self.lower.iter().zip(&self.upper)) {
                *q = l + (u - l) * unit_f64(rng);
            }
            match self.attempt(chain, &target, tip_frame, mode, cfg, best_err) {
                Ok(_) => return Ok(&self.best),
                Err(IkError::NoSolution { position_error, rotation_error }) => best_err = (position_error, rotation_error),
                Err(e) => return Err(e),
            }
        }
        Err(IkError::NoSolution { position_error: best_err.0, rotation_error: best_err.1 })
    }

    /// The target with its rotation normalised and its frame clamped to the chain, or an error
    /// for a non-finite one.
    fn checked(&self, target: &IkTarget) -> Result<(Frame, usize, IkMode), IkError> {
        let IkTarget { pose: ref t, frame, mode } = *target;
        if !(t.translation.is_finite() && t.rotation.is_finite()) {
            return Err(IkError::InvalidInput("non-finite target or seed"));
        }
        Ok((Frame { rotation: t.rotation.normalize(), translation: t.translation }, frame.min(self.fk.frames.len() - 1), mode))
    }

    /// One descent from `self.q`; on failure the error is the better of the descent's and
    /// `best` (by position error), as [`IkSolver::solve`] reports it.
    fn attempt(
        &mut self,
        chain: &Chain,
        target: &Frame,
        tip_frame: usize,
        mode: IkMode,
        cfg: &IkConfig,
        best: (f64, f64),
    ) -> Result<&[f64], IkError> {
        let (pe, re) = self.descend(chain, target, tip_frame, mode, cfg);
        if pe <= cfg.position_tolerance && (mode == IkMode::Position || re <= cfg.rotation_tolerance) {
            self.best.copy_from_slice(&self.q);
            return Ok(&self.best);
        }
        let (position_error, rotation_error) = if pe < best.0 { (pe, re) } else { best };
        Err(IkError::NoSolution { position_error, rotation_error })
    }

    /// One damped-least-squares descent from `self.q`; returns the final (position, rotation) error.
    fn descend(&mut self, chain: &Chain, target: &Frame, tip_frame: usize, mode: IkMode, cfg: &IkConfig) -> (f64, f64) {
        let rows = if mode == IkMode::Pose { 6 } else { 3 };
        let lambda2 = cfg.damping * cfg.damping;
        let mut prev = f64::INFINITY;
        let mut stall = 0;
        let mut last = (f64::INFINITY, f64::INFINITY);
        for _ in 0..cfg.max_iterations {
            chain.forward(&self.q, &mut self.fk);
            let tip = self.fk.frames[tip_frame];
            let (dp, dr) = pose_error(target, &tip);
            let (pe, re) = (dp.length(), dr.length());
            last = (pe, re);
            if pe <= cfg.position_tolerance && (mode == IkMode::Position || re <= cfg.rotation_tolerance) {
                break;
            }
            // Give up on an attempt that has stopped improving (joint-limit corner or local
            // minimum): a restart is cheaper than crawling.
            let merit = pe + if mode == IkMode::Pose { 0.2 * re } else { 0.0 };
            if merit > prev * 0.999 {
                stall += 1;
                if stall >= 8 {
                    break;
                }
            } else {
                stall = 0;
            }
            prev = prev.min(merit);
            let e = [dp.x, dp.y, dp.z, dr.x, dr.y, dr.z];
            chain.jacobian(&self.fk, tip.translation, &mut self.jac);
            // A = J Jᵀ + λ² I (rows × rows), then solve A y = e by Cholesky.
            let mut a = gram(&self.jac);
            for (r, row) in a.iter_mut().enumerate().take(rows) {
                row[r] += lambda2;
            }
            let Some(y) = cholesky_solve(&mut a, &e, rows) else { break };
            let mut max = 0.0f64;
            for (d, col) in self.dq.iter_mut().zip(&self.jac) {
                *d = (0..rows).map(|r| col[r] * y[r]).sum::<f64>();
                max = max.max(d.abs());
            }
            let s = if max > cfg.max_step { cfg.max_step / max } else { 1.0 };
            for (i, q) in self.q.iter_mut().enumerate() {
                *q = (*q + s * self.dq[i]).clamp(self.lower[i], self.upper[i]);
            }
        }
        last
    }
}

/// `J Jᵀ` for the Jacobian's columns, all 6 × 6 entries (Cholesky reads the lower triangle of
/// the block it needs). Each entry is the sum over the columns in column order from −0, as
/// `Iterator::sum` adds, so it is the per-entry sum bit for bit; running the columns in the
/// outer loop lets the 36 independent sums share vector lanes.
#[inline]
fn gram(jac: &[[f64; 6]]) -> [[f64; 6]; 6] {
    let mut a = [[-0.0f64; 6]; 6];
    for col in jac {
        for (row, &x) in a.iter_mut().zip(col) {
            for (v, &y) in row.iter_mut().zip(col) {
                *v += x * y;
            }
        }
    }
    a
}

/// Solves `A y = b` for symmetric positive definite `A` (top-left `m × m` block) in place.
#[allow(clippy::needless_range_loop)] // Index form keeps the textbook recurrences legible.
fn cholesky_solve(a: &mut [[f64; 6]; 6], b: &[f64; 6], m: usize) -> Option<[f64; 6]> {
    for j in 0..m {
        let mut d = a[j][j];
        for k in 0..j {
            d -= a[j][k] * a[j][k];
        }
        if d <= 1e-300 || !d.is_finite() {
            return None;
        }
        let d = d.sqrt();
        a[j][j] = d;
        for i in j + 1..m {
            let mut s = a[i][j];
            for k in 0..j {
                s -= a[i][k] * a[j][k];
            }
            a[i][j] = s / d;
        }
    }
    let mut y = [0.0; 6];
    for i in 0..m {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i][k] * y[k];
        }
        y[i] = s / a[i][i];
    }
    for i in (0..m).rev() {
        let mut s = y[i];
        for k in i + 1..m {
            s -= a[k][i] * y[k];
        }
        y[i] = s / a[i][i];
    }
    Some(y)
}
