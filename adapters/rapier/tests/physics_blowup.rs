//! Physics blow-ups are infeasible outcomes, never children, under both settle rules (the paper
//! profile's 60 Hz rest rule and the reference profile's 240 Hz state-change rule): a teleport
//! that puts an object inside another body or the floor (teleport mode: no arm to refuse it),
//! and absurd velocities injected into the engine mid-settle. Those rapier drops or damps itself
//! (non-finite ones, spins) must leave a child as sane as any other.

use curio::{Infeasible, Outcome, Profile, Simulator};
use curio_rapier::RapierWorld;
use curio_sims::physics::{Physics, PhysicsError, StepParams, Velocity};
use curio_sims::scene::{BodyId, JointId, Pose, Scene};
use curio_sims::{MacroAction, ManipSim, TaskOptions};
use glam::Vec3;
use std::cell::Cell;

const PROFILES: [Profile; 2] = [Profile::Paper, Profile::Reference];

/// Stacking and pushing tasks: cubes, a sphere, a shelf of books, the launch's lever.
const TASKS: [&str; 5] = ["three-stack", "five-stack", "push-away-sphere", "bookshelf", "launch-block"];

fn outcome_name<S>(o: &Outcome<S>) -> String {
    match o {
        Outcome::Child(_) => "a child".into(),
        Outcome::Infeasible(r) => format!("{r:?}"),
    }
}

#[test]
fn a_teleport_into_another_object_is_infeasible_on_both_settle_rules() {
    for profile in PROFILES {
        for task in TASKS {
            let mut sim = curio_rapier::build(task, &TaskOptions::profile(profile)).unwrap();
            let objects = sim.task().objects.clone();
            let root = sim.start_state(1).unwrap();
            sim.load(&root);
            let inside = sim.world().pose(objects[1]).translation;
            for dz in [0.0, 0.01] {
                let m = MacroAction::PickPlace { object: 0, position: [inside.x, inside.y, inside.z + dz], yaw: 0.0 };
                let o = sim.expand(&root, &m, 0);
                assert!(
                    matches!(o, Outcome::Infeasible(Infeasible::OutOfWorld | Infeasible::PhysicsBlowUp)),
                    "{task} {profile:?}: object 0 teleported {dz} m above object 1's centre gave {}",
                    outcome_name(&o)
                );
            }
        }
    }
}

#[test]
fn a_teleport_into_the_floor_is_infeasible_on_both_settle_rules() {
    for profile in PROFILES {
        let mut sim = curio_rapier::build("three-stack", &TaskOptions::profile(profile)).unwrap();
        let root = sim.start_state(2).unwrap();
        // z = 0: the cube's centre on the floor's surface, half of it inside the floor.
        let m = MacroAction::PickPlace { object: 0, position: [0.55, 0.0, 0.0], yaw: 0.3 };
        let o = sim.expand(&root, &m, 0);
        assert!(matches!(o, Outcome::Infeasible(Infeasible::OutOfWorld)), "{profile:?}: {}", outcome_name(&o));
    }
}

#[test]
fn placing_an_object_just_above_another_is_still_feasible() {
    // The check refuses an object inside another, not one set down onto it (the way every
    // stacking plan builds its tower): a cube put 1 mm above the top face lands on it.
    for profile in PROFILES {
        let mut sim = curio_rapier::build("three-stack", &TaskOptions::profile(profile)).unwrap();
        let objects = sim.task().objects.clone();
        let root = sim.start_state(1).unwrap();
        sim.load(&root);
        let below = sim.world().pose(objects[1]).translation;
        let m = MacroAction::PickPlace { object: 0, position: [below.x, below.y, below.z + 0.101], yaw: 0.0 };
        let o = sim.expand(&root, &m, 0);
        assert!(matches!(o, Outcome::Child(_)), "{profile:?}: {}", outcome_name(&o));
    }
}

thread_local! {
    /// The velocity [`Kick`] gives every dynamic body at its next step (`None`: no kick).
    static KICK: Cell<Option<Velocity>> = const { Cell::new(None) };
}

/// Rapier, except that the first step after [`KICK`] is set gives every dynamic body that
/// velocity: an engine going unstable in the middle of a settle.
#[derive(Clone)]
struct Kick(RapierWorld);

impl Physics for Kick {
    type Snapshot = <RapierWorld as Physics>::Snapshot;
    fn build(scene: &Scene, params: StepParams) -> Result<Self, PhysicsError> {
        RapierWorld::build(scene, params).map(Kick)
    }
    fn params(&self) -> StepParams {
        self.0.params()
    }
    fn body_count(&self) -> usize {
        self.0.body_count()
    }
    fn is_dynamic(&self, body: BodyId) -> bool {
        self.0.is_dynamic(body)
    }
    fn pose(&self, body: BodyId) -> Pose {
        self.0.pose(body)
    }
    fn set_pose(&mut self, body: BodyId, pose: Pose) {
        self.0.set_pose(body, pose)
    }
    fn velocity(&self, body: BodyId) -> Velocity {
        self.0.velocity(body)
    }
    fn set_velocity(&mut self, body: BodyId, velocity: Velocity) {
        self.0.set_velocity(body, velocity)
    }
    fn wake_all(&mut self) {
        self.0.wake_all()
    }
    fn add_link(&mut self, a: BodyId, b: BodyId) -> Result<(), PhysicsError> {
        self.0.add_link(a, b)
    }
    fn remove_link(&mut self, a: BodyId, b: BodyId) -> bool {
        self.0.remove_link(a, b)
    }
    fn has_link(&self, a: BodyId, b: BodyId) -> bool {
        self.0.has_link(a, b)
    }
    fn remove_joint(&mut self, joint: JointId) -> bool {
        self.0.remove_joint(joint)
    }
    fn has_joint(&self, joint: JointId) -> bool {
        self.0.has_joint(joint)
    }
    fn step(&mut self) {
        if let Some(v) = KICK.take() {
            for b in BodyId::all(self.0.body_count()) {
                if self.0.is_dynamic(b) {
                    self.0.set_velocity(b, v);
                }
            }
        }
        self.0.step()
    }
    fn snapshot(&self) -> Self::Snapshot {
        self.0.snapshot()
    }
    fn restore(&mut self, snapshot: &Self::Snapshot) {
        self.0.restore(snapshot)
    }
    fn distance(&self, a: BodyId, b: BodyId) -> f32 {
        self.0.distance(a, b)
    }
}

#[test]
fn absurd_velocities_mid_settle_are_physics_blow_ups_on_both_settle_rules() {
    let kicks = [
        ("1e4 m/s sideways", Vec3::new(1e4, 0.0, 0.0), Vec3::ZERO),
        ("300 m/s up", Vec3::new(0.0, 0.0, 300.0), Vec3::ZERO),
        ("1e6 m/s", Vec3::splat(1e6), Vec3::ZERO),
    ];
    // Velocities rapier itself drops or damps within the settle (a non-finite or overflowing
    // velocity, a spin the floor's friction eats): each must give a blow-up or a child as sane
    // as any other.
    let dropped = [
        ("1e6 rad/s spin", Vec3::ZERO, Vec3::new(0.0, 0.0, 1e6)),
        ("NaN", Vec3::splat(f32::NAN), Vec3::ZERO),
        ("1e30 m/s", Vec3::splat(1e30), Vec3::ZERO),
        ("infinite spin", Vec3::ZERO, Vec3::new(0.0, 0.0, f32::INFINITY)),
    ];
    for profile in PROFILES {
        for task in ["three-stack", "push-away"] {
            let spec = curio_sims::task_spec(task, &TaskOptions::profile(profile)).unwrap();
            let mut sim: ManipSim<Kick> = ManipSim::new(spec).unwrap();
            let root = sim.start_state(1).unwrap();
            let m = MacroAction::PickPlace { object: 0, position: [0.0, 0.55, 0.3], yaw: 0.0 };
            assert!(matches!(sim.expand(&root, &m, 0), Outcome::Child(_)), "{task} {profile:?}: the un-kicked move is feasible");
            for (what, linear, angular) in kicks {
                KICK.set(Some(Velocity { linear, angular }));
                let o = sim.expand(&root, &m, 0);
                KICK.set(None);
                assert!(
                    matches!(o, Outcome::Infeasible(Infeasible::PhysicsBlowUp | Infeasible::OutOfWorld)),
                    "{task} {profile:?}: a kick of {what} gave {}",
                    outcome_name(&o)
                );
            }
            for (what, linear, angular) in dropped {
                KICK.set(Some(Velocity { linear, angular }));
                let o = sim.expand(&root, &m, 0);
                KICK.set(None);
                if let Outcome::Child(c) = &o {
                    let mut obs = vec![0.0; sim.spec().obs_dim];
                    sim.observe(c, &mut obs);
                    assert!(obs.iter().all(|v| v.is_finite()), "{task} {profile:?}: a kick of {what} reached {obs:?}");
                    sim.load(c);
                    for b in BodyId::all(sim.world().body_count()) {
                        let v = sim.world().velocity(b);
                        assert!(v.linear.length() < curio_sims::manip::MAX_SPEED, "{task} {profile:?}: {what}: {v:?}");
                    }
                }
            }
        }
    }
}
