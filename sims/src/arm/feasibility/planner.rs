//! [`ArmPlanner`]: the checks themselves — grasps, IK for the key poses, straight moves and
//! RRT-Connect between them — over workspace sized once.

use super::memo::{Seeded, SeededMemo};
use super::{ArmInfeasible, FeasibilityConfig, LinkPlan, PickPlacePlan, Stage};
use crate::arm::chain::Frame;
use crate::arm::collision::{ArmWorld, CheckSpec, Fingers, Placed, WorldCapsule, config_free};
use crate::arm::grasp::{self, Grasp, GraspParams, HeldShape};
use crate::arm::kinematics::{Fk, IkConfig, IkError, IkMode, IkSolver, IkTarget};
use crate::arm::reach::WristReach;
use crate::arm::{Arm, ArmError};
use curio::PlanRng;
use curio::motion::{Bounds, MotionError, Path, RrtConnect, Validity};
use glam::{DQuat, DVec3, Vec3};
use parry3d::math::Pose;
use parry3d::shape::Shape;

/// The arm plus all the workspace its feasibility checks need, sized once: after the first
/// calls, a check allocates nothing. One per worker thread (it is `Clone`).
#[derive(Debug, Clone)]
pub struct ArmPlanner {
    arm: Arm,
    cfg: FeasibilityConfig,
    bounds: Bounds,
    rrt: RrtConnect,
    ik: IkSolver,
    /// Outcomes of IK's seeded attempts (the same pick pose recurs from one node).
    seeded: SeededMemo,
    fk: Fk,
    /// Joint anchors and axes in the zero configuration (for seeding the first joint).
    ik_axes_at_zero: Vec<(DVec3, DVec3)>,
    /// [`Arm::base_anchor`] and [`Arm::reach`], cached.
    pivot: DVec3,
    reach: f64,
    /// The shoulder–wrist test, for arms that have the shape, and how far outside its range a
    /// tool pose may be before it is refused (IK's tolerances carried to the wrist, plus 1 mm).
    wrist: Option<WristReach>,
    wrist_slack: f64,
    q64: Vec<f64>,
    placed: Vec<WorldCapsule>,
    grasps: Vec<Grasp>,
    /// [`grasp::order_for`]'s sort keys.
    grasp_keys: Vec<(i64, f64)>,
    keys: [Vec<f32>; 4],
    /// The arm's home configuration in f32, where every PickPlace starts and ends.
    home32: Vec<f32>,
    seg: Path,
    plan: PickPlacePlan,
}

/// Configuration validity for RRT-Connect: FK, then the collision model under a [`CheckSpec`].
struct Checker<'a> {
    arm: &'a Arm,
    fk: &'a mut Fk,
    q64: &'a mut [f64],
    placed: &'a mut Vec<WorldCapsule>,
    spec: CheckSpec<'a>,
}

impl Validity for Checker<'_> {
    fn is_valid(&mut self, q: &[f32]) -> bool {
        for (d, s) in self.q64.iter_mut().zip(q) {
            *d = *s as f64;
        }
        self.arm.chain.forward_frames(self.q64, self.fk);
        self.arm.collision.place_all(self.fk, self.placed);
        let tool = self.fk.frames[self.arm.tcp_frame];
        config_free(&self.arm.collision, self.placed, &tool, &self.spec)
    }
}

fn finite_pose(p: &Pose) -> bool {
    p.translation.is_finite() && p.rotation.is_finite() && p.rotation.length() > 0.5
}

fn raised(f: &Frame, dz: f32) -> Frame {
    Frame::new(f.translation + DVec3::Z * dz as f64, f.rotation)
}

impl ArmPlanner {
    /// A planner for `arm` with budgets `cfg`.
    pub fn new(arm: Arm, cfg: FeasibilityConfig) -> Result<Self, ArmError> {
        if !(cfg.margin.is_finite() && cfg.margin >= 0.0 && cfg.self_margin.is_finite() && cfg.lift.is_finite() && cfg.lift >= 0.0) {
            return Err(ArmError::InvalidParameter("margin and lift must be finite and non-negative".into()));
        }
        let n = arm.dof();
        let bounds = Bounds::new(arm.chain.lower().map(|v| v as f32).collect(), arm.chain.upper().map(|v| v as f32).collect())?;
        let rrt = RrtConnect::new(n, cfg.rrt)?;
        let ik = IkSolver::new(&arm.chain);
        let mut fk = Fk::new(&arm.chain);
        arm.chain.forward(&vec![0.0; n], &mut fk);
        let ik_axes_at_zero = fk.axes.clone();
        // A raw RRT-Connect path has at most one waypoint per tree node, plus the key poses.
        let cap = 2 * cfg.rrt.max_nodes + 4;
        let plan = PickPlacePlan {
            grasp: Grasp { tool_in_object: Frame::IDENTITY, width: 0.0, index: 0 },
            q_pick: vec![0.0; n],
            q_place: vec![0.0; n],
            approach: Path::with_capacity(n, cap),
            carry: Path::with_capacity(n, cap),
            retreat: Path::with_capacity(n, cap),
        };
        let keys = [vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        let arm_home32: Vec<f32> = arm.home.iter().map(|v| *v as f32).collect();
        let placed = Vec::with_capacity(arm.collision.capsules().len());
        let wrist = WristReach::of(&arm);
        let lever = wrist.map_or(0.0, |w| w.wrist_in_tool().length());
        let tolerance = |c: &IkConfig| c.position_tolerance + c.rotation_tolerance * lever;
        let wrist_slack = 1e-3 + tolerance(&cfg.ik).max(tolerance(&cfg.ik_pre));
        Ok(Self {
            wrist,
            wrist_slack,
            q64: vec![0.0; n],
            ik_axes_at_zero,
            pivot: arm.base_anchor(),
            reach: arm.reach(),
            arm,
            cfg,
            bounds,
            rrt,
            ik,
            seeded: SeededMemo::new(n),
            fk,
            placed,
            grasps: Vec::with_capacity(256),
            grasp_keys: Vec::with_capacity(256),
            keys,
            home32: arm_home32,
            seg: Path::with_capacity(n, cap),
            plan,
        })
    }

    /// The arm.
    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// The budgets.
    pub fn config(&self) -> &FeasibilityConfig {
        &self.cfg
    }

    fn grasp_params(&self) -> GraspParams {
        let g = self.arm.gripper;
        GraspParams {
            max_opening: g.max_opening,
            finger_length: g.finger_length,
            palm_radius: g.palm_radius,
            clearance: 2.0 * self.cfg.margin + 0.002,
            tilt: self.cfg.grasp_tilt,
        }
    }

    /// The fingers as the checks open them for an object `width` wide: the check's margin plus
    /// 2 mm on either side, at most the gripper's widest opening. The fingers are checked
    /// against the object they close on with that margin, so this is the narrowest opening that
    /// passes; every millimetre more is a millimetre a neighbour of the object must keep away.
    pub fn fingers(&self, width: f32) -> Fingers {
        let g = self.arm.gripper;
        let opening = (width + 2.0 * (self.cfg.margin + 0.002)).min(g.max_opening);
        Fingers { opening, length: g.finger_length, radius: g.finger_radius }
    }

    fn spec<'a>(
        &self,
        world: &'a ArmWorld,
        extra: Option<Placed<'a>>,
        held: Option<(&'a dyn Shape, Pose)>,
        held_vs_world: bool,
        fingers: Fingers,
    ) -> CheckSpec<'a> {
        CheckSpec { world, extra, held, held_vs_world, margin: self.cfg.margin, self_margin: self.cfg.self_margin, fingers: Some(fingers) }
    }

    /// Whether configuration `q` (radians, `dof()` long) is collision-free under `spec`.
    pub fn config_valid(&mut self, q: &[f32], spec: CheckSpec<'_>) -> bool {
        if q.len() != self.arm.dof() || q.iter().any(|v| !v.is_finite()) || !self.bounds.contains(q) {
            return false;
        }
        Checker { arm: &self.arm, fk: &mut self.fk, q64: &mut self.q64, placed: &mut self.placed, spec }.is_valid(q)
    }

    /// The TCP pose for joint values `q`.
    pub fn tcp_pose(&mut self, q: &[f64]) -> Frame {
        self.arm.chain.forward(q, &mut self.fk);
        self.fk.frames[self.arm.tcp_frame]
    }

    /// IK for the TCP at `target` seeded from `seed`; writes f32 joint values into `keys[slot]`.
    fn solve_into(&mut self, target: &Frame, mode: IkMode, seed: Key, cfg: IkConfig, rng: &mut PlanRng, slot: usize) -> bool {
        let mut seed64 = std::mem::take(&mut self.q64);
        match seed {
            Key::Home => seed64.copy_from_slice(&self.arm.home),
            Key::Slot(s) => {
                for (d, v) in seed64.iter_mut().zip(&self.keys[s]) {
                    *d = *v as f64;
                }
            }
        }
        self.aim_first_joint(&mut seed64, target.translation);
        let goal = IkTarget { pose: *target, frame: self.arm.tcp_frame, mode };
        let at = self.seeded.key(target, goal.frame, mode, &seed64, &cfg);
        let mut failed = None;
        match self.seeded.get(at) {
            Some(Seeded::Solved(q)) => store(&mut self.keys[slot], q),
            Some(Seeded::Failed(p, r)) => failed = Some((p, r)),
            None => match self.ik.solve_seeded(&self.arm.chain, &goal, &seed64, &cfg) {
                Ok(q) => {
                    self.seeded.put(at, Seeded::Solved(q));
                    store(&mut self.keys[slot], q);
                }
                Err(IkError::NoSolution { position_error, rotation_error }) => {
                    self.seeded.put(at, Seeded::Failed(position_error, rotation_error));
                    failed = Some((position_error, rotation_error));
                }
                Err(_) => {
                    // Bad input draws no random numbers and is not worth remembering.
                    self.q64 = seed64;
                    return false;
                }
            },
        }
        let ok = match failed {
            None => true,
            Some(e) => match self.ik.solve_restarts(&self.arm.chain, &goal, rng, &cfg, e) {
                Ok(q) => {
                    store(&mut self.keys[slot], q);
                    true
                }
                Err(_) => false,
            },
        };
        self.q64 = seed64;
        ok
    }

    /// For an arm whose first joint turns about the vertical (the iiwa and most arms on a
    /// table), turns that joint of `seed` so the seed's TCP faces `target` in azimuth: IK then
    /// starts from a configuration that differs from a solution mostly in reach, not in bearing.
    fn aim_first_joint(&mut self, seed: &mut [f64], target: DVec3) {
        let Some(&(_, axis)) = self.ik_axes_at_zero.first() else { return };
        if axis.z.abs() < 0.999 || seed.is_empty() {
            return;
        }
        self.arm.chain.forward(seed, &mut self.fk);
        let tcp = self.fk.frames[self.arm.tcp_frame].translation;
        let anchor = self.fk.axes[0].0;
        let (from, to) = (tcp - anchor, target - anchor);
        if from.truncate().length() < 1e-3 || to.truncate().length() < 1e-3 {
            return;
        }
        let delta = (to.y.atan2(to.x) - from.y.atan2(from.x)) * axis.z.signum();
        let wrapped = (delta + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        let (lo, hi) = (self.bounds.lower()[0] as f64, self.bounds.upper()[0] as f64);
        seed[0] = aim_within(seed[0], wrapped, lo, hi);
    }

    /// Whether the TCP pose `tcp` passes the exact tests that need no IK: within the reach
    /// bound of the pivot and, on an arm with a spherical shoulder and wrist, with the wrist at
    /// a distance from the shoulder the elbow can make.
    fn tool_reachable(&self, tcp: &Frame) -> bool {
        (tcp.translation - self.pivot).length() <= self.reach && self.wrist.is_none_or(|w| w.excess(tcp) <= self.wrist_slack)
    }

    /// Straight joint-space motion `keys[a] → keys[b]` valid under `spec`.
    fn straight(&mut self, a: usize, b: usize, spec: CheckSpec<'_>) -> bool {
        let mut checker = Checker { arm: &self.arm, fk: &mut self.fk, q64: &mut self.q64, placed: &mut self.placed, spec };
        let (ka, kb) = (&self.keys[a], &self.keys[b]);
        matches!(self.rrt.check_motion(&mut checker, ka, kb), Ok(true))
    }

    /// RRT-Connect `keys[a] → keys[b]` (or from/to home) into `self.seg`, shortcut unless
    /// `shortcut` is false (a raw path: the same verdict, fewer checks).
    fn connect(&mut self, from: Key, to: Key, spec: CheckSpec<'_>, rng: &mut PlanRng, shortcut: bool) -> Result<(), MotionError> {
        let mut checker = Checker { arm: &self.arm, fk: &mut self.fk, q64: &mut self.q64, placed: &mut self.placed, spec };
        let pick = |k: Key| -> &[f32] {
            match k {
                Key::Home => &self.home32,
                Key::Slot(s) => &self.keys[s],
            }
        };
        let (s, g) = (pick(from), pick(to));
        if shortcut {
            self.rrt.plan(&self.bounds, s, g, &mut checker, rng, &mut self.seg).map(|_| ())
        } else {
            self.rrt.plan_raw(&self.bounds, s, g, &mut checker, rng, &mut self.seg).map(|_| ())
        }
    }

    /// Plans a PickPlace of an object of shape `object` from pose `from` to pose `to` among the
    /// obstacles of `world` (which must not contain the moved object). Feasible iff some grasp
    /// has pick IK, place IK and collision-free approach, carry and retreat motions. The result
    /// borrows the planner's storage (clone it to keep it). Deterministic in `seed`.
    pub fn plan_pick_place(
        &mut self,
        world: &ArmWorld,
        object: &HeldShape,
        from: Pose,
        to: Pose,
        seed: u64,
    ) -> Result<&PickPlacePlan, ArmInfeasible> {
        self.pick_place(world, object, from, to, seed, true)?;
        Ok(&self.plan)
    }

    /// The verdict of [`ArmPlanner::plan_pick_place`] with the same arguments, what the search
    /// asks of every sample, without the plan: the retreat, the last motion searched, is not
    /// shortcut (shortcutting never changes whether a path exists, and the random stream is
    /// not used after it), so a feasible PickPlace costs fewer checks.
    pub fn check_pick_place(&mut self, world: &ArmWorld, object: &HeldShape, from: Pose, to: Pose, seed: u64) -> Result<(), ArmInfeasible> {
        self.pick_place(world, object, from, to, seed, false)
    }

    fn pick_place(
        &mut self,
        world: &ArmWorld,
        object: &HeldShape,
        from: Pose,
        to: Pose,
        seed: u64,
        plan: bool,
    ) -> Result<(), ArmInfeasible> {
        if !finite_pose(&from) || !finite_pose(&to) {
            return Err(ArmInfeasible::InvalidInput("non-finite object pose"));
        }
        if !object.is_valid() {
            return Err(ArmInfeasible::InvalidInput("degenerate object shape"));
        }
        let mut rng = curio::rng::stream(seed, 0xA2A1);
        let parry = object.to_parry();
        let shape: &dyn Shape = parry.as_shape();
        let (from_f, to_f) = (Frame::from_pose(&from), Frame::from_pose(&to));
        // The TCP sits within the object's bounding sphere for every grasp.
        let reach = (self.reach + parry.as_shape().compute_local_bounding_sphere().radius as f64) as f32;
        let anchor = self.pivot.as_vec3();
        for p in [from.translation, to.translation] {
            if (p - anchor).length() > reach {
                return Err(ArmInfeasible::Unreachable(if p == from.translation { Stage::Pick } else { Stage::Place }));
            }
        }
        let from_placed = Placed { shape, pose: from };
        let to_placed = Placed { shape, pose: to };
        // Home must be free with the object at its start (and the gripper wide open).
        let spec = self.spec(world, Some(from_placed), None, true, self.fingers(self.arm.gripper.max_opening));
        let home = std::mem::take(&mut self.home32);
        let ok = self.config_valid(&home, spec);
        self.home32 = home;
        if !ok {
            return Err(ArmInfeasible::InCollision(Stage::Home));
        }
        let params = self.grasp_params();
        let mut grasps = std::mem::take(&mut self.grasps);
        grasp::generate(object, &params, &mut grasps);
        grasp::order_for(&mut grasps, &[from_f, to_f], 0.3, self.pivot, &mut self.grasp_keys);
        // Grasps whose key poses fail the tests without IK are dropped before the budget of
        // `max_grasps` is counted: near the base every straight top-down grasp is such a one.
        // Their failure is the verdict only when no grasp is left: a dropped grasp was not tried
        // at the pick, so where tried grasps fail there, theirs is the better-founded reason.
        let mut worst = ArmInfeasible::NoGrasp;
        grasps.retain(|g| {
            let reachable = |f: &Frame| {
                let tcp = f.mul(&g.tool_in_object);
                self.tool_reachable(&tcp) && self.tool_reachable(&raised(&tcp, self.cfg.lift))
            };
            let failed = if !reachable(&from_f) {
                ArmInfeasible::Unreachable(Stage::Pick)
            } else if !reachable(&to_f) {
                ArmInfeasible::Unreachable(Stage::Place)
            } else {
                return true;
            };
            if failed.progress() >= worst.progress() {
                worst = failed;
            }
            false
        });
        if grasps.is_empty() {
            self.grasps = grasps;
            return Err(worst);
        }
        let mut worst = ArmInfeasible::NoGrasp;
        let mut found = None;
        for g in grasps.iter().take(self.cfg.max_grasps) {
            match self.try_grasp(world, shape, from_placed, to_placed, &from_f, &to_f, g, &mut rng, plan) {
                Ok(()) => {
                    found = Some(*g);
                    break;
                }
                Err(e) => {
                    if e.progress() >= worst.progress() {
                        worst = e;
                    }
                }
            }
        }
        self.grasps = grasps;
        match found {
            Some(g) => {
                self.plan.grasp = g;
                Ok(())
            }
            None => Err(worst),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn try_grasp(
        &mut self,
        world: &ArmWorld,
        shape: &dyn Shape,
        from_placed: Placed<'_>,
        to_placed: Placed<'_>,
        from_f: &Frame,
        to_f: &Frame,
        g: &Grasp,
        rng: &mut PlanRng,
        plan: bool,
    ) -> Result<(), ArmInfeasible> {
        const PICK: usize = 0;
        const PRE_PICK: usize = 1;
        const PLACE: usize = 2;
        const PRE_PLACE: usize = 3;
        let tcp_pick = from_f.mul(&g.tool_in_object);
        let tcp_place = to_f.mul(&g.tool_in_object);
        let held: (&dyn Shape, Pose) = (shape, g.tool_in_object.inverse().to_pose());
        let fingers = self.fingers(g.width);
        let approach_spec = self.spec(world, Some(from_placed), None, true, fingers);
        let carry_spec = self.spec(world, None, Some(held), true, fingers);
        let contact_spec = self.spec(world, None, Some(held), false, fingers);
        let retreat_spec = self.spec(world, Some(to_placed), None, true, fingers);
        let (ik, ik_pre) = (self.cfg.ik, self.cfg.ik_pre);

        // Cheap tests first (the grasp passed the ones without IK): the four IK solutions and
        // their straight moves.
        if !self.solve_into(&tcp_pick, IkMode::Pose, Key::Home, ik, rng, PICK) {
            return Err(ArmInfeasible::Unreachable(Stage::Pick));
        }
        let q = std::mem::take(&mut self.keys[PICK]);
        let ok = self.config_valid(&q, approach_spec) && self.config_valid(&q, contact_spec);
        self.keys[PICK] = q;
        if !ok {
            return Err(ArmInfeasible::InCollision(Stage::Pick));
        }
        if !self.solve_into(&tcp_place, IkMode::Pose, Key::Slot(PICK), ik, rng, PLACE) {
            return Err(ArmInfeasible::Unreachable(Stage::Place));
        }
        let q = std::mem::take(&mut self.keys[PLACE]);
        let ok = self.config_valid(&q, contact_spec) && self.config_valid(&q, retreat_spec);
        self.keys[PLACE] = q;
        if !ok {
            return Err(ArmInfeasible::InCollision(Stage::Place));
        }
        if !self.solve_into(&raised(&tcp_pick, self.cfg.lift), IkMode::Pose, Key::Slot(PICK), ik_pre, rng, PRE_PICK) {
            return Err(ArmInfeasible::Unreachable(Stage::Pick));
        }
        if !self.solve_into(&raised(&tcp_place, self.cfg.lift), IkMode::Pose, Key::Slot(PLACE), ik_pre, rng, PRE_PLACE) {
            return Err(ArmInfeasible::Unreachable(Stage::Place));
        }
        if !self.straight(PRE_PICK, PICK, approach_spec) || !self.straight(PICK, PRE_PICK, contact_spec) {
            return Err(ArmInfeasible::InCollision(Stage::Pick));
        }
        if !self.straight(PRE_PLACE, PLACE, contact_spec) || !self.straight(PLACE, PRE_PLACE, retreat_spec) {
            return Err(ArmInfeasible::InCollision(Stage::Place));
        }
        let q = std::mem::take(&mut self.keys[PRE_PICK]);
        let ok = self.config_valid(&q, carry_spec);
        self.keys[PRE_PICK] = q;
        if !ok {
            return Err(ArmInfeasible::InCollision(Stage::Carry));
        }

        // Then the three searches.
        let mut approach = std::mem::replace(&mut self.plan.approach, Path::new(0));
        let mut carry = std::mem::replace(&mut self.plan.carry, Path::new(0));
        let mut retreat = std::mem::replace(&mut self.plan.retreat, Path::new(0));
        let n = self.arm.dof();
        let result = (|| {
            self.connect(Key::Home, Key::Slot(PRE_PICK), approach_spec, rng, true).map_err(|e| motion_failure(e, Stage::Approach))?;
            approach.reset(n);
            approach.append(&self.seg).map_err(|_| ArmInfeasible::InvalidInput("dimension"))?;
            push_key(&mut approach, &self.keys[PICK]);
            self.connect(Key::Slot(PRE_PICK), Key::Slot(PRE_PLACE), carry_spec, rng, true).map_err(|e| motion_failure(e, Stage::Carry))?;
            carry.reset(n);
            push_key(&mut carry, &self.keys[PICK]);
            carry.append(&self.seg).map_err(|_| ArmInfeasible::InvalidInput("dimension"))?;
            push_key(&mut carry, &self.keys[PLACE]);
            self.connect(Key::Slot(PRE_PLACE), Key::Home, retreat_spec, rng, plan).map_err(|e| motion_failure(e, Stage::Retreat))?;
            retreat.reset(n);
            push_key(&mut retreat, &self.keys[PLACE]);
            retreat.append(&self.seg).map_err(|_| ArmInfeasible::InvalidInput("dimension"))?;
            Ok(())
        })();
        self.plan.approach = approach;
        self.plan.carry = carry;
        self.plan.retreat = retreat;
        result?;
        self.plan.q_pick.copy_from_slice(&self.keys[PICK]);
        self.plan.q_place.copy_from_slice(&self.keys[PLACE]);
        Ok(())
    }

    /// Whether the TCP can reach `point` pointing straight down (any yaw) in a collision-free
    /// configuration among `world`'s obstacles, ignoring the gripper's palm and fingers (they
    /// may touch what they point at). On success the joint values are returned (valid until the next call).
    pub fn can_reach(&mut self, world: &ArmWorld, point: Vec3, seed: u64) -> Result<&[f32], ArmInfeasible> {
        if !point.is_finite() {
            return Err(ArmInfeasible::InvalidInput("non-finite point"));
        }
        if (point.as_dvec3() - self.pivot).length() > self.reach {
            return Err(ArmInfeasible::Unreachable(Stage::Link));
        }
        let mut rng = curio::rng::stream(seed, 0xA2A2);
        let spec = CheckSpec {
            world,
            extra: None,
            held: None,
            held_vs_world: false,
            margin: 0.0,
            self_margin: self.cfg.self_margin,
            fingers: None,
        };
        let down = DQuat::from_rotation_x(std::f64::consts::PI);
        let mut unreachable = true;
        for k in 0..4 {
            let yaw = DQuat::from_rotation_z(k as f64 * std::f64::consts::FRAC_PI_2);
            let target = Frame::new(point.as_dvec3(), (yaw * down).normalize());
            if !self.solve_into(&target, IkMode::Pose, Key::Home, self.cfg.ik, &mut rng, 0) {
                continue;
            }
            unreachable = false;
            if self.arm_free_except_tool(0, spec) {
                return Ok(&self.keys[0]);
            }
        }
        Err(if unreachable { ArmInfeasible::Unreachable(Stage::Link) } else { ArmInfeasible::InCollision(Stage::Link) })
    }

    fn arm_free_except_tool(&mut self, slot: usize, spec: CheckSpec<'_>) -> bool {
        for (d, v) in self.q64.iter_mut().zip(&self.keys[slot]) {
            *d = *v as f64;
        }
        self.arm.chain.forward_frames(&self.q64, &mut self.fk);
        self.arm.collision.place_all(&self.fk, &mut self.placed);
        // The palm and the last link point at the contact: only the rest of the arm must be clear.
        let last = self.arm.collision.capsules().len().saturating_sub(2);
        for (c, w) in self.arm.collision.capsules().iter().zip(self.placed.iter()).take(last) {
            if !c.check_world {
                continue;
            }
            for o in spec.world.obstacles() {
                let cap = parry3d::shape::Capsule::new(w.a, w.b, w.radius + spec.margin);
                let hit =
                    parry3d::query::intersection_test(&Pose::IDENTITY, &cap, o.pose(), o.shape()).map(|r| r.intersecting).unwrap_or(true);
                if hit {
                    return false;
                }
            }
        }
        for &(i, j) in self.arm.collision.self_pairs() {
            if crate::arm::collision::capsule_distance(&self.placed[i as usize], &self.placed[j as usize]) <= spec.self_margin {
                return false;
            }
        }
        true
    }

    /// Feasibility of AddLink/RemoveLink between objects `a` and `b` (shapes at poses): they
    /// must touch ([`crate::scene::touch`]) and the arm must reach their
    /// contact point ([`ArmPlanner::can_reach`]; `world` = the other obstacles).
    pub fn plan_link(&mut self, world: &ArmWorld, a: Placed<'_>, b: Placed<'_>, seed: u64) -> Result<LinkPlan, ArmInfeasible> {
        if !finite_pose(&a.pose) || !finite_pose(&b.pose) {
            return Err(ArmInfeasible::InvalidInput("non-finite object pose"));
        }
        let Some((_, contact)) = crate::scene::touch(&a.pose, a.shape, &b.pose, b.shape) else {
            return Err(ArmInfeasible::NotTouching);
        };
        let q = self.can_reach(world, contact, seed)?.to_vec();
        Ok(LinkPlan { contact, q })
    }
}

/// A configuration an IK seed or a motion starts or ends at: home, or one of the key slots.
#[derive(Debug, Clone, Copy)]
enum Key {
    Home,
    Slot(usize),
}

/// Joint value `from + turn` (a bearing change in [−π, π)), or the same bearing a full turn the
/// other way when the short way leaves the limits `[lo, hi]` and the long way does not (a first
/// joint of ±170° at +160° turned 35° further meets the bearing at −165°, where clamping would
/// stop it at +170°, 25° off); when neither way fits, the limit nearer to the bearing.
fn aim_within(from: f64, turn: f64, lo: f64, hi: f64) -> f64 {
    use std::f64::consts::TAU;
    let short = from + turn;
    if (lo..=hi).contains(&short) {
        return short;
    }
    let long = if short > hi { short - TAU } else { short + TAU };
    if (lo..=hi).contains(&long) {
        return long;
    }
    let miss = |v: f64| (v.clamp(lo, hi) - v).abs();
    if miss(long) < miss(short) { long.clamp(lo, hi) } else { short.clamp(lo, hi) }
}

/// Writes IK's joint values into a key slot.
fn store(slot: &mut [f32], q: &[f64]) {
    for (d, v) in slot.iter_mut().zip(q) {
        *d = *v as f32;
    }
}

fn push_key(p: &mut Path, q: &[f32]) {
    if p.is_empty() || p.waypoint(p.len() - 1) != q {
        let _ = p.push(q);
    }
}

fn motion_failure(e: MotionError, stage: Stage) -> ArmInfeasible {
    match e {
        MotionError::InvalidStart | MotionError::InvalidGoal => ArmInfeasible::InCollision(stage),
        MotionError::NoPath { .. } => ArmInfeasible::NoPath(stage),
        _ => ArmInfeasible::InvalidInput("motion planner rejected its input"),
    }
}

#[cfg(test)]
mod tests {
    use super::aim_within;

    const LIMIT: f64 = 2.96705972839; // the iiwa's first joint, ±170°

    #[test]
    fn first_joint_seed_past_its_limit_turns_the_long_way_round() {
        // The bug: a seed at +160° aimed 35° further was clamped to +170°, 25° short of the
        // bearing, when −165° is the bearing itself.
        let (from, turn) = (160f64.to_radians(), 35f64.to_radians());
        let aimed = aim_within(from, turn, -LIMIT, LIMIT);
        assert!((aimed - (-165f64).to_radians()).abs() < 1e-12, "{}", aimed.to_degrees());
        let aimed = aim_within(-from, -turn, -LIMIT, LIMIT);
        assert!((aimed - 165f64.to_radians()).abs() < 1e-12, "{}", aimed.to_degrees());
    }

    #[test]
    fn first_joint_seed_within_its_limits_turns_the_short_way() {
        let aimed = aim_within(0.5, -1.0, -LIMIT, LIMIT);
        assert_eq!(aimed, -0.5);
    }

    #[test]
    fn a_bearing_in_the_gap_between_the_limits_goes_to_the_nearer_limit() {
        // 175° is 5° past +170° and 15° short of −170° (= 190°).
        let aimed = aim_within(170f64.to_radians(), 5f64.to_radians(), -LIMIT, LIMIT);
        assert_eq!(aimed, LIMIT);
        // 187° is 3° from −170°.
        let aimed = aim_within(170f64.to_radians(), 17f64.to_radians(), -LIMIT, LIMIT);
        assert_eq!(aimed, -LIMIT);
    }
}
