//! From a [`TaskSpec`] back to a scene file: how the built-in files were written from the coded
//! tasks, and what `to_toml` gives a program that builds a task in Rust and wants it as data.
//! Every float is written as the shortest decimal of its `f32`, which reads back to the same bits.

use crate::manip::{Codec, Goal, ObjectStart, Profile, Reach, RobotMount, StartRegion, TaskSpec};
use crate::scene::{BodyDesc, BodyKind, FrictionCombine, JointKind, Material, Pose, Shape};
use crate::tasks::{TaskOptions, apply_profile};
use glam::{Quat, Vec3};
use std::fmt::Write;

/// A task the format cannot express as it is.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("this task cannot be written as a scene file: {0}")]
pub struct NotExpressible(pub String);

fn f(x: f32) -> String {
    if x.is_infinite() {
        return if x > 0.0 { "inf".into() } else { "-inf".into() };
    }
    let s = format!("{x}");
    if s.contains(['.', 'e', 'N']) { s } else { format!("{s}.0") }
}

fn list(xs: impl IntoIterator<Item = f32>) -> String {
    format!("[{}]", xs.into_iter().map(f).collect::<Vec<_>>().join(", "))
}

fn v(x: Vec3) -> String {
    list(x.to_array())
}

fn q(x: Quat) -> String {
    list(x.to_array())
}

fn names<'a>(xs: impl IntoIterator<Item = &'a str>) -> String {
    format!("[{}]", xs.into_iter().map(|n| format!("{n:?}")).collect::<Vec<_>>().join(", "))
}

fn pose(p: &Pose) -> Option<String> {
    if *p == Pose::IDENTITY {
        return None;
    }
    let mut s = format!("{{ at = {}", v(p.translation));
    if p.rotation != Quat::IDENTITY {
        write!(s, ", quat = {}", q(p.rotation)).ok();
    }
    Some(s + " }")
}

fn shape(s: &Shape) -> String {
    match s {
        Shape::Cuboid { half_extents } => format!("{{ box = {} }}", v(*half_extents)),
        Shape::Ball { radius } => format!("{{ sphere = {} }}", f(*radius)),
        Shape::Capsule { half_height, radius } => format!("{{ capsule = {} }}", list([*half_height, *radius])),
        Shape::Cylinder { half_height, radius } => format!("{{ cylinder = {} }}", list([*half_height, *radius])),
        Shape::ConvexHull { points } => format!("{{ hull = [{}] }}", points.iter().map(|p| v(*p)).collect::<Vec<_>>().join(", ")),
    }
}

fn goal(spec: &TaskSpec, g: &Goal) -> String {
    let slot = |s: usize| {
        let id = spec.objects.iter().chain(&spec.observed).nth(s).copied();
        id.map_or_else(|| format!("{s}"), |b| spec.scene.bodies[b.index()].name.clone())
    };
    let body = |b: crate::scene::BodyId| spec.scene.bodies.get(b.index()).map_or_else(|| b.to_string(), |b| b.name.clone());
    match g {
        Goal::Tower { height, hold } => format!("{{ type = \"above\", height = {}, hold = {} }}", f(*height), f(*hold)),
        Goal::SortedBands { bands } => {
            format!(
                "{{ type = \"sorted-bands\", bands = [{}] }}",
                bands.iter().map(|&(lo, hi)| list([lo, hi])).collect::<Vec<_>>().join(", ")
            )
        }
        Goal::Outside { slot: s, radius } => format!("{{ type = \"beyond\", object = {:?}, distance = {} }}", slot(*s), f(*radius)),
        Goal::Below { slot: s, z } => format!("{{ type = \"below\", object = {:?}, height = {} }}", slot(*s), f(*z)),
        Goal::AllNear { slots, point, radius } => format!(
            "{{ type = \"near\", objects = {}, point = {}, radius = {} }}",
            names(slots.iter().map(|&s| slot(s)).collect::<Vec<_>>().iter().map(String::as_str)),
            v(*point),
            f(*radius)
        ),
        Goal::Launched { target, surface, gap } => {
            format!("{{ type = \"launched\", object = {:?}, surface = {:?}, gap = {} }}", body(*target), body(*surface), f(*gap))
        }
        Goal::AllOf(gs) => format!("{{ all-of = [{}] }}", gs.iter().map(|g| goal(spec, g)).collect::<Vec<_>>().join(", ")),
        Goal::AnyOf(gs) => format!("{{ any-of = [{}] }}", gs.iter().map(|g| goal(spec, g)).collect::<Vec<_>>().join(", ")),
    }
}

fn body_names(spec: &TaskSpec, ids: &[crate::scene::BodyId]) -> String {
    names(ids.iter().map(|b| spec.scene.bodies[b.index()].name.as_str()))
}

fn default_codec(p: Profile) -> Codec {
    match p {
        Profile::Paper => Codec::Paper,
        Profile::Reference => Codec::Released,
    }
}

fn codec_name(c: Codec) -> &'static str {
    match c {
        Codec::Paper => "paper",
        Codec::Released => "released",
    }
}

/// What a profile section must say for `spec` (built under its profile) to load back from a file
/// whose top level is `base`.
fn overrides(base: &TaskSpec, spec: &TaskSpec) -> String {
    let mut s = String::new();
    if spec.goal != base.goal {
        writeln!(s, "goal = {}", goal(spec, &spec.goal)).ok();
    }
    if spec.start_z != base.start_z {
        writeln!(s, "start_z = {}", list(spec.start_z.iter().copied())).ok();
    }
    if spec.reset_each_expand != base.reset_each_expand {
        writeln!(s, "reset_each_expand = {}", body_names(spec, &spec.reset_each_expand)).ok();
    }
    if spec.codec != default_codec(spec.profile) {
        writeln!(s, "codec = {:?}", codec_name(spec.codec)).ok();
    }
    if let Some(name) = settle_name(spec).filter(|_| spec.settle != profile_settle(spec)) {
        writeln!(s, "settle = {name:?}").ok();
    }
    s
}

/// The profile's own settle rule for `spec`.
fn profile_settle(spec: &TaskSpec) -> crate::manip::Settle {
    apply_profile(spec.clone(), &TaskOptions::profile(spec.profile)).settle
}

/// The file's name for `spec`'s settle rule, when it has one.
fn settle_name(spec: &TaskSpec) -> Option<&'static str> {
    use crate::manip::Settle;
    [("fast", Settle::FAST), ("reference", Settle::REFERENCE)].into_iter().find(|(_, s)| *s == spec.settle).map(|(n, _)| n)
}

fn expressible(spec: &TaskSpec) -> Result<(), NotExpressible> {
    let fail = |m: String| Err(NotExpressible(m));
    let d = apply_profile(spec.clone(), &TaskOptions::profile(spec.profile));
    if d.carry != spec.carry || d.orientation != spec.orientation {
        return fail(format!("its carrying or orientation encoding differs from the {} profile's", spec.profile.name()));
    }
    if d.settle != spec.settle && settle_name(spec).is_none() {
        return fail("its settle rule is neither `fast` nor `reference`".into());
    }
    let mut seen = std::collections::HashSet::new();
    if let Some(b) = spec.scene.bodies.iter().find(|b| !seen.insert(b.name.as_str())) {
        return fail(format!("two bodies are named '{}'", b.name));
    }
    let mut seen = std::collections::HashSet::new();
    if let Some(j) = spec.scene.joints.iter().find(|j| !seen.insert(j.name.as_str())) {
        return fail(format!("two joints are named '{}'", j.name));
    }
    if let Some(b) = spec.scene.bodies.iter().find(|b| b.kind == BodyKind::Fixed && b.mass != 0.0) {
        return fail(format!("fixed body '{}' has a mass", b.name));
    }
    Ok(())
}

/// `spec` as a scene file; a loader reading it back under `spec.profile` gives `spec` again.
pub fn to_toml(spec: &TaskSpec, summary: &str) -> Result<String, NotExpressible> {
    to_toml_profiles(spec, None, summary)
}

/// `base` as a scene file whose `[profiles.*]` section makes it load as `other` under
/// `other.profile` (the same task built under the other profile).
pub fn to_toml_profiles(base: &TaskSpec, other: Option<&TaskSpec>, summary: &str) -> Result<String, NotExpressible> {
    expressible(base)?;
    if let Some(o) = other {
        expressible(o)?;
        let same = o.name == base.name && o.scene == base.scene && o.objects == base.objects && o.observed == base.observed;
        let same = same && o.linking == base.linking && o.knots == base.knots && o.hinge == base.hinge && o.reach == base.reach;
        let same = same && o.start == base.start;
        if !same || o.robot != base.robot || o.settle_start != d_settle_start(o) || o.profile == base.profile {
            return Err(NotExpressible("the two profiles' tasks differ beyond goal, start heights, resets and codec".into()));
        }
    }
    let mut s = String::new();
    let w = &mut s;
    writeln!(w, "format = {:?}", super::format::FORMAT_V1).ok();
    writeln!(w, "name = {:?}", base.name).ok();
    writeln!(w, "summary = {summary:?}").ok();
    let sc = &base.scene;
    if sc.gravity != Vec3::new(0.0, 0.0, -10.0) {
        writeln!(w, "gravity = {}", v(sc.gravity)).ok();
    }
    if sc.friction_combine == FrictionCombine::Average {
        writeln!(w, "friction_combine = \"average\"").ok();
    }
    writeln!(w, "objects = {}", body_names(base, &base.objects)).ok();
    if !base.observed.is_empty() {
        writeln!(w, "observed = {}", body_names(base, &base.observed)).ok();
    }
    if !base.reset_each_expand.is_empty() {
        writeln!(w, "reset_each_expand = {}", body_names(base, &base.reset_each_expand)).ok();
    }
    writeln!(w, "goal = {}", goal(base, &base.goal)).ok();
    writeln!(w, "\n[start]\nz = {}", list(base.start_z.iter().copied())).ok();
    if base.settle_start != d_settle_start(base) {
        writeln!(w, "settle = {}", base.settle_start).ok();
    }
    for (i, start) in base.start.iter().enumerate() {
        object_start(w, &sc.bodies[base.objects[i].index()].name, start);
    }
    if base.reach != Reach::RELEASED {
        let r = base.reach;
        writeln!(w, "\n[placement]\nradius = {}\nheight = {}\nz_clip = {}", list(r.radius), list(r.height), f(r.z_clip)).ok();
    }
    if base.linking || !base.knots.is_empty() {
        writeln!(w, "\n[actions]").ok();
        if base.linking {
            writeln!(w, "link = true").ok();
        }
        if !base.knots.is_empty() {
            writeln!(w, "untie = {}", names(base.knots.iter().map(|j| sc.joints[j.index()].name.as_str()))).ok();
        }
    }
    if base.robot != RobotMount::UNSCALED {
        let r = &base.robot;
        match &r.urdf {
            None => writeln!(w, "\n[robot]\narm = \"iiwa14\""),
            Some(u) => writeln!(w, "\n[robot]\nurdf = {:?}", u.path.display().to_string()),
        }
        .ok();
        if r.base != crate::manip::RobotBase::ORIGIN {
            let [x, y, z] = r.base.at;
            writeln!(w, "base = {{ at = [{x:?}, {y:?}, {z:?}], yaw = {:?} }}", r.base.yaw).ok();
        }
        writeln!(w, "scale = {}\nhome_bearing = {}", r.scale, r.home_bearing).ok();
        if let Some(home) = &r.home {
            writeln!(w, "home = [{}]", home.iter().map(|v| format!("{v:?}")).collect::<Vec<_>>().join(", ")).ok();
        }
    }
    if let Some(h) = base.hinge {
        writeln!(w, "\n[hinge_observation]\nbody = {:?}\naxis = {}", sc.bodies[h.body.index()].name, v(h.axis)).ok();
    }
    let own = overrides(base, base);
    if !own.is_empty() {
        writeln!(w, "\n[profiles.{}]\n{own}", base.profile.name()).ok();
    }
    if let Some(o) = other {
        let diff = overrides(base, o);
        if !diff.is_empty() {
            write!(w, "\n[profiles.{}]\n{diff}", o.profile.name()).ok();
        }
    }
    for b in &sc.bodies {
        body(w, b);
    }
    for j in &sc.joints {
        writeln!(w, "\n[[joints]]\nname = {:?}\na = {:?}\nb = {:?}", j.name, sc.bodies[j.a.index()].name, sc.bodies[j.b.index()].name).ok();
        match &j.kind {
            JointKind::Hinge { axis, anchor_a, anchor_b, limits, friction_torque } => {
                writeln!(w, "type = \"hinge\"\naxis = {}\nanchor_a = {}\nanchor_b = {}", v(*axis), v(*anchor_a), v(*anchor_b)).ok();
                if let Some(l) = limits {
                    writeln!(w, "limits = {}", list(*l)).ok();
                }
                if *friction_torque != 0.0 {
                    writeln!(w, "friction_torque = {}", f(*friction_torque)).ok();
                }
            }
            JointKind::Rope { anchor_a, anchor_b, length } => {
                writeln!(w, "type = \"rope\"\nanchor_a = {}\nanchor_b = {}\nlength = {}", v(*anchor_a), v(*anchor_b), f(*length)).ok();
            }
            JointKind::Fixed { frame_a, frame_b } => {
                writeln!(w, "type = \"fixed\"").ok();
                for (k, p) in [("frame_a", frame_a), ("frame_b", frame_b)] {
                    if let Some(p) = pose(p) {
                        writeln!(w, "{k} = {p}").ok();
                    }
                }
            }
        }
    }
    Ok(s)
}

/// `[start.objects.NAME]` for an object that does not start as [`ObjectStart::PLACEMENT`].
fn object_start(w: &mut String, name: &str, start: &ObjectStart) {
    if *start == ObjectStart::PLACEMENT {
        return;
    }
    writeln!(w, "\n[start.objects.{name:?}]").ok();
    match start {
        ObjectStart::Fixed(p) => {
            writeln!(w, "pose = {}", pose(p).unwrap_or_else(|| "{ at = [0.0, 0.0, 0.0] }".into())).ok();
        }
        ObjectStart::Sampled { region, yaw } => {
            match region {
                StartRegion::Placement => Ok(()),
                StartRegion::Annulus { radius, bearing } => {
                    writeln!(w, "region = {{ radius = {}, bearing = {} }}", list(*radius), list(*bearing))
                }
                StartRegion::Rect { min, max } => writeln!(w, "region = {{ min = {}, max = {} }}", list(*min), list(*max)),
            }
            .ok();
            if let Some(y) = yaw {
                writeln!(w, "yaw = {}", list(*y)).ok();
            }
        }
    }
}

fn d_settle_start(spec: &TaskSpec) -> bool {
    spec.profile == Profile::Paper
}

fn body(w: &mut String, b: &BodyDesc) {
    writeln!(w, "\n[[bodies]]\nname = {:?}", b.name).ok();
    if b.kind == BodyKind::Fixed {
        writeln!(w, "fixed = true").ok();
    } else {
        writeln!(w, "mass = {}", f(b.mass)).ok();
    }
    if b.material.friction != Material::BULLET_DEFAULT.friction {
        writeln!(w, "friction = {}", f(b.material.friction)).ok();
    }
    if b.material.restitution != 0.0 {
        writeln!(w, "restitution = {}", f(b.material.restitution)).ok();
    }
    if b.damping != 0.0 {
        writeln!(w, "damping = {}", f(b.damping)).ok();
    }
    if let Some(p) = pose(&b.pose) {
        writeln!(w, "pose = {p}").ok();
    }
    if let Some(c) = b.colour {
        writeln!(w, "colour = {}", list(c)).ok();
    }
    match b.parts.as_slice() {
        [p] if p.local == Pose::IDENTITY => {
            writeln!(w, "shape = {}", shape(&p.shape)).ok();
        }
        parts => {
            writeln!(w, "parts = [").ok();
            for p in parts {
                match pose(&p.local) {
                    Some(l) => writeln!(w, "  {{ shape = {}, pose = {l} }},", shape(&p.shape)),
                    None => writeln!(w, "  {{ shape = {} }},", shape(&p.shape)),
                }
                .ok();
            }
            writeln!(w, "]").ok();
        }
    }
}
