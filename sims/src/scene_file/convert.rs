//! From the file's tables to a [`TaskSpec`]: names resolved to handles, units and ranges
//! checked, meshes read, the profile's overrides chosen, then [`apply_profile`] — the one place
//! profile differences live — and the checks the engine would otherwise trip over.

use super::error::{Locator, SceneFileError};
use super::format::{BodyFile, ColourFile, GoalFile, JointFile, ObjectStartFile, OverrideFile, PoseFile, SceneFile, ShapeFile};
use super::mesh;
use crate::manip::{
    Codec, Goal, HingeObs, MAX_GOAL_DEPTH, ObjectStart, Profile, Reach, RobotBase, RobotMount, StartRegion, TaskSpec, UrdfArm,
};
use crate::scene::{BodyDesc, BodyId, BodyKind, FrictionCombine, JointDesc, JointId, JointKind, Material, Part, Pose, Scene, Shape};
use crate::tasks::{TaskOptions, apply_profile};
use glam::{EulerRot, Quat, Vec3};
use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;

/// Deepest overlap two bodies placed by the file may have at the start (m): a resting contact
/// solved a little into its support is not an error, a body inside another is.
pub const MAX_START_OVERLAP: f32 = 0.015;

type R<T> = Result<T, SceneFileError>;

struct Ctx<'a> {
    loc: Locator<'a>,
    dir: &'a Path,
    /// Recorded mesh vertices by the path the file writes, used instead of reading the file.
    meshes: Option<&'a std::collections::BTreeMap<String, Vec<Vec3>>>,
    bodies: HashMap<String, BodyId>,
    joints: HashMap<String, JointId>,
}

fn v3(a: [f64; 3]) -> Vec3 {
    Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32)
}

impl Ctx<'_> {
    fn err(&self, span: Range<usize>, key: impl Into<String>, msg: impl Into<String>) -> SceneFileError {
        self.loc.at(span, key, msg)
    }

    fn body(&self, name: &Spanned<String>, key: &str) -> R<BodyId> {
        self.bodies.get(name.get_ref()).copied().ok_or_else(|| self.err(name.span(), key, format!("no body is named '{}'", name.get_ref())))
    }

    fn finite(&self, v: &Spanned<f64>, key: &str, min: f64, inclusive: bool) -> R<f32> {
        let x = *v.get_ref();
        let ok = x.is_finite() && if inclusive { x >= min } else { x > min };
        if !ok {
            let rel = if inclusive { "at least" } else { "greater than" };
            return Err(self.err(v.span(), key, format!("must be a finite number {rel} {min}, got {x}")));
        }
        Ok(x as f32)
    }

    fn pose(&self, p: &PoseFile, span: Range<usize>, key: &str) -> R<Pose> {
        let t = v3(p.at);
        let rotation = match (p.quat, p.rpy) {
            (Some(_), Some(_)) => return Err(self.err(span, key, "give `quat` or `rpy`, not both")),
            (Some(q), None) => {
                let q = Quat::from_xyzw(q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32);
                if !q.is_finite() || (q.length() - 1.0).abs() > 1e-3 {
                    return Err(self.err(span, key, "`quat` must be a finite unit quaternion [x, y, z, w]"));
                }
                q
            }
            (None, Some(r)) => Quat::from_euler(EulerRot::ZYX, r[2] as f32, r[1] as f32, r[0] as f32),
            (None, None) => Quat::IDENTITY,
        };
        let pose = Pose::from_parts(t, rotation);
        if !pose.is_finite() {
            return Err(self.err(span, key, "non-finite pose"));
        }
        Ok(pose)
    }

    fn opt_pose(&self, p: &Option<Spanned<PoseFile>>, key: &str) -> R<Pose> {
        p.as_ref().map_or(Ok(Pose::IDENTITY), |p| self.pose(p.get_ref(), p.span(), key))
    }

    fn shape(&self, s: &Spanned<ShapeFile>, key: &str) -> R<Shape> {
        let f = s.get_ref();
        let span = s.span();
        let given = [f.cuboid.is_some(), f.sphere.is_some(), f.capsule.is_some(), f.cylinder.is_some(), f.hull.is_some(), f.mesh.is_some()];
        if given.iter().filter(|&&g| g).count() != 1 {
            return Err(self.err(span, key, "a shape has exactly one of `box`, `sphere`, `capsule`, `cylinder`, `hull`, `mesh`"));
        }
        if f.scale.is_some() && f.mesh.is_none() {
            return Err(self.err(span, format!("{key}.scale"), "`scale` applies to `mesh` only"));
        }
        let shape = if let Some(h) = f.cuboid {
            Shape::Cuboid { half_extents: v3(h) }
        } else if let Some(r) = f.sphere {
            Shape::Ball { radius: r as f32 }
        } else if let Some([h, r]) = f.capsule {
            Shape::Capsule { half_height: h as f32, radius: r as f32 }
        } else if let Some([h, r]) = f.cylinder {
            Shape::Cylinder { half_height: h as f32, radius: r as f32 }
        } else if let Some(points) = &f.hull {
            Shape::ConvexHull { points: points.iter().map(|&p| v3(p)).collect() }
        } else {
            let rel = f.mesh.as_deref().unwrap_or_default();
            let path = self.dir.join(rel);
            let scale = f.scale.unwrap_or(1.0);
            if !(scale.is_finite() && scale > 0.0) {
                return Err(self.err(span, format!("{key}.scale"), "must be a positive finite number"));
            }
            let points = match self.meshes.and_then(|m| m.get(rel)) {
                Some(recorded) => mesh::check_points(recorded.clone())
                    .map_err(|e| self.err(span.clone(), format!("{key}.mesh"), format!("the recorded copy of '{rel}': {e}")))?,
                None => mesh::read_points(&path)
                    .map_err(|e| self.err(span.clone(), format!("{key}.mesh"), format!("'{}': {e}", path.display())))?,
            };
            Shape::ConvexHull { points: points.into_iter().map(|p| p * scale as f32).collect() }
        };
        let flat = matches!(shape, Shape::ConvexHull { .. }) && shape.volume().partial_cmp(&1e-9) != Some(std::cmp::Ordering::Greater);
        if flat || shape.to_parry().is_none() {
            let what = if matches!(shape, Shape::ConvexHull { .. }) {
                "degenerate convex hull (needs at least 4 finite points not all in one plane)"
            } else {
                "every size must be a positive finite number"
            };
            return Err(self.err(span, key, what));
        }
        Ok(shape)
    }

    fn body_desc(&self, i: usize, b: &Spanned<BodyFile>) -> R<BodyDesc> {
        let f = b.get_ref();
        let key = format!("bodies.{}", f.name.get_ref());
        let k = |s: &str| format!("{key}.{s}");
        let parts = match (&f.shape, f.parts.is_empty()) {
            (Some(s), true) => vec![Part::new(self.shape(s, &k("shape"))?)],
            (None, false) => f
                .parts
                .iter()
                .enumerate()
                .map(|(j, p)| {
                    let pk = format!("{key}.parts[{j}]");
                    Ok(Part {
                        shape: self.shape(&p.get_ref().shape, &format!("{pk}.shape"))?,
                        local: self.opt_pose(&p.get_ref().pose, &format!("{pk}.pose"))?,
                    })
                })
                .collect::<R<_>>()?,
            _ => return Err(self.err(b.span(), key, "a body has either `shape` or `parts`")),
        };
        let material = Material {
            friction: f.friction.as_ref().map_or(Ok(Material::BULLET_DEFAULT.friction), |v| self.finite(v, &k("friction"), 0.0, true))?,
            restitution: f.restitution.as_ref().map_or(Ok(0.0), |v| self.finite(v, &k("restitution"), 0.0, true))?,
        };
        if material.restitution > 1.0 {
            return Err(self.err(f.restitution.as_ref().map_or(b.span(), |r| r.span()), k("restitution"), "must be in [0, 1]"));
        }
        let kind = if f.fixed { BodyKind::Fixed } else { BodyKind::Dynamic };
        let mass = match (&f.mass, &f.density, kind) {
            (Some(_), Some(d), _) => return Err(self.err(d.span(), k("density"), "give `mass` or `density`, not both")),
            (Some(m), None, BodyKind::Dynamic) => self.finite(m, &k("mass"), 0.0, false)?,
            (None, Some(d), BodyKind::Dynamic) => {
                self.finite(d, &k("density"), 0.0, false)? * parts.iter().map(|p| p.shape.volume()).sum::<f32>()
            }
            (None, None, BodyKind::Dynamic) => return Err(self.err(b.span(), key, "a dynamic body needs `mass` or `density`")),
            (Some(m), _, BodyKind::Fixed) | (_, Some(m), BodyKind::Fixed) => {
                return Err(self.err(m.span(), key, "a fixed body has no mass"));
            }
            (None, None, BodyKind::Fixed) => 0.0,
        };
        let _ = i;
        let colour = f.colour.as_ref().map(|c| self.colour(c, &k("colour"))).transpose()?;
        Ok(BodyDesc {
            name: f.name.get_ref().clone(),
            kind,
            parts,
            mass,
            material,
            pose: self.opt_pose(&f.pose, &k("pose"))?,
            damping: f.damping.as_ref().map_or(Ok(0.0), |v| self.finite(v, &k("damping"), 0.0, true))?,
            colour,
        })
    }

    fn colour(&self, c: &Spanned<ColourFile>, key: &str) -> R<[f32; 3]> {
        let bad = |m: &str| self.err(c.span(), key, m.to_string());
        match c.get_ref() {
            ColourFile::Channels(rgb) => {
                if rgb.iter().all(|v| (0.0..=1.0).contains(v)) {
                    Ok(rgb.map(|v| v as f32))
                } else {
                    Err(bad("each channel of [r, g, b] is in [0, 1]"))
                }
            }
            ColourFile::Hex(h) => {
                let digits = h.strip_prefix('#').filter(|d| d.len() == 6 && d.chars().all(|c| c.is_ascii_hexdigit()));
                let d = digits.ok_or_else(|| bad("a colour string is \"#rrggbb\" (six hex digits)"))?;
                let byte = |i: usize| u8::from_str_radix(&d[i..i + 2], 16).map_or(0.0, |b| f32::from(b) / 255.0);
                Ok([byte(0), byte(2), byte(4)])
            }
        }
    }

    fn joint_desc(&self, j: &Spanned<JointFile>) -> R<JointDesc> {
        let f = j.get_ref();
        let key = format!("joints.{}", f.name.get_ref());
        let k = |s: &str| format!("{key}.{s}");
        let (a, b) = (self.body(&f.a, &k("a"))?, self.body(&f.b, &k("b"))?);
        if a == b {
            return Err(self.err(f.b.span(), k("b"), "a joint joins two different bodies"));
        }
        let need = |v: Option<[f64; 3]>, name: &str| {
            v.map(v3).ok_or_else(|| self.err(j.span(), k(name), format!("a {} joint needs `{name}`", f.kind.get_ref())))
        };
        let unused = |present: bool, name: &str| {
            if present { Err(self.err(j.span(), k(name), format!("a {} joint has no `{name}`", f.kind.get_ref()))) } else { Ok(()) }
        };
        let kind = match f.kind.get_ref().as_str() {
            "hinge" => {
                unused(f.length.is_some(), "length")?;
                unused(f.frame_a.is_some() || f.frame_b.is_some(), "frame_a")?;
                let axis = f.axis.as_ref().ok_or_else(|| self.err(j.span(), k("axis"), "a hinge joint needs `axis`"))?;
                let ax = v3(*axis.get_ref());
                if !ax.is_finite() || (ax.length() - 1.0).abs() > 1e-3 {
                    return Err(self.err(axis.span(), k("axis"), "must be a unit vector"));
                }
                let limits = match &f.limits {
                    Some(l) => {
                        let [lo, hi] = *l.get_ref();
                        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                            return Err(self.err(l.span(), k("limits"), "must be [lo, hi] with lo ≤ hi"));
                        }
                        Some([lo as f32, hi as f32])
                    }
                    None => None,
                };
                let friction_torque = f.friction_torque.as_ref().map_or(Ok(0.0), |v| self.finite(v, &k("friction_torque"), 0.0, true))?;
                JointKind::Hinge {
                    axis: ax,
                    anchor_a: need(f.anchor_a, "anchor_a")?,
                    anchor_b: need(f.anchor_b, "anchor_b")?,
                    limits,
                    friction_torque,
                }
            }
            "rope" => {
                unused(f.axis.is_some(), "axis")?;
                unused(f.limits.is_some(), "limits")?;
                unused(f.friction_torque.is_some(), "friction_torque")?;
                unused(f.frame_a.is_some() || f.frame_b.is_some(), "frame_a")?;
                let length = f.length.as_ref().ok_or_else(|| self.err(j.span(), k("length"), "a rope joint needs `length`"))?;
                JointKind::Rope {
                    anchor_a: need(f.anchor_a, "anchor_a")?,
                    anchor_b: need(f.anchor_b, "anchor_b")?,
                    length: self.finite(length, &k("length"), 0.0, false)?,
                }
            }
            "fixed" => {
                unused(f.axis.is_some(), "axis")?;
                unused(f.limits.is_some(), "limits")?;
                unused(f.friction_torque.is_some(), "friction_torque")?;
                unused(f.length.is_some(), "length")?;
                unused(f.anchor_a.is_some() || f.anchor_b.is_some(), "anchor_a")?;
                let frame = |p: &Option<PoseFile>, n: &str| p.as_ref().map_or(Ok(Pose::IDENTITY), |p| self.pose(p, j.span(), &k(n)));
                JointKind::Fixed { frame_a: frame(&f.frame_a, "frame_a")?, frame_b: frame(&f.frame_b, "frame_b")? }
            }
            other => return Err(self.err(f.kind.span(), k("type"), format!("unknown joint type '{other}' (hinge, rope or fixed)"))),
        };
        Ok(JointDesc { name: f.name.get_ref().clone(), a, b, kind })
    }
}

/// Converts a parsed file into the task it describes under `options`.
pub(super) fn to_spec(
    file: &SceneFile,
    loc: Locator<'_>,
    origin: &Path,
    options: &TaskOptions,
    attached: super::Attached<'_>,
) -> R<TaskSpec> {
    let dir = origin.parent().unwrap_or(Path::new(""));
    let urdf = attached.urdf;
    let mut cx = Ctx { loc, dir, meshes: attached.meshes, bodies: HashMap::new(), joints: HashMap::new() };
    if file.format.get_ref() != super::format::FORMAT_V1 {
        return Err(cx.err(
            file.format.span(),
            "format",
            format!("unsupported format '{}'; this build reads '{}'", file.format.get_ref(), super::format::FORMAT_V1),
        ));
    }
    if file.name.get_ref().is_empty() {
        return Err(cx.err(file.name.span(), "name", "a task needs a name"));
    }
    for (i, b) in file.bodies.iter().enumerate() {
        if cx.bodies.insert(b.get_ref().name.get_ref().clone(), BodyId(i as u32)).is_some() {
            return Err(cx.err(b.get_ref().name.span(), "bodies.name", format!("two bodies are named '{}'", b.get_ref().name.get_ref())));
        }
    }
    for (i, j) in file.joints.iter().enumerate() {
        if cx.joints.insert(j.get_ref().name.get_ref().clone(), JointId(i as u32)).is_some() {
            return Err(cx.err(j.get_ref().name.span(), "joints.name", format!("two joints are named '{}'", j.get_ref().name.get_ref())));
        }
    }
    let mut scene = Scene::new();
    scene.gravity = v3(*file.gravity.get_ref());
    if !scene.gravity.is_finite() {
        return Err(cx.err(file.gravity.span(), "gravity", "must be finite"));
    }
    if let Some(fc) = &file.friction_combine {
        scene.friction_combine = match fc.get_ref().as_str() {
            "multiply" => FrictionCombine::Multiply,
            "average" => FrictionCombine::Average,
            other => return Err(cx.err(fc.span(), "friction_combine", format!("unknown rule '{other}' (multiply or average)"))),
        };
    }
    for (i, b) in file.bodies.iter().enumerate() {
        let desc = cx.body_desc(i, b)?;
        scene.add_body(desc);
    }
    for j in &file.joints {
        let desc = cx.joint_desc(j)?;
        scene.add_joint(desc);
    }
    let names = |list: &[Spanned<String>], key: &str| list.iter().map(|n| cx.body(n, key)).collect::<R<Vec<_>>>();
    let objects = names(file.objects.get_ref(), "objects")?;
    let observed = names(&file.observed, "observed")?;
    if objects.is_empty() {
        return Err(cx.err(file.objects.span(), "objects", "a task needs at least one movable object"));
    }
    let mut seen = std::collections::HashSet::new();
    for (name, id) in file.objects.get_ref().iter().chain(&file.observed).zip(objects.iter().chain(&observed)) {
        if !seen.insert(*id) {
            return Err(cx.err(name.span(), "objects", format!("'{}' is listed twice among objects and observed", name.get_ref())));
        }
    }
    for (name, &id) in file.objects.get_ref().iter().zip(&objects) {
        if scene.bodies[id.index()].kind == BodyKind::Fixed {
            return Err(cx.err(name.span(), "objects", format!("'{}' is fixed; PickPlace moves dynamic bodies", name.get_ref())));
        }
    }
    let slots: Vec<BodyId> = objects.iter().chain(&observed).copied().collect();
    let over: Option<&OverrideFile> = file.profiles.as_ref().and_then(|p| match options.profile {
        Profile::Paper => p.get_ref().paper.as_ref(),
        Profile::Reference => p.get_ref().reference.as_ref(),
    });
    let goal_file = over.and_then(|o| o.goal.as_ref()).unwrap_or(&file.goal);
    let goal = goal(&cx, goal_file, "goal", 0, &slots, &objects, &scene)?;
    goal.check().map_err(|e| cx.err(goal_file.span(), "goal", e.to_string()))?;
    let start_z = over.and_then(|o| o.start_z.as_ref()).unwrap_or(&file.start.get_ref().z);
    if start_z.get_ref().len() != objects.len() {
        return Err(cx.err(
            start_z.span(),
            "start.z",
            format!("one height per object: {} objects, {} heights", objects.len(), start_z.get_ref().len()),
        ));
    }
    if start_z.get_ref().iter().any(|z| !z.is_finite()) {
        return Err(cx.err(start_z.span(), "start.z", "heights must be finite"));
    }
    let reset = names(over.and_then(|o| o.reset_each_expand.as_deref()).unwrap_or(&file.reset_each_expand), "reset_each_expand")?;
    let reach = match &file.placement {
        None => Reach::RELEASED,
        Some(p) => {
            let f = p.get_ref();
            let (radius, height) = (f.radius.get_ref(), f.height.get_ref());
            let r = Reach {
                radius: [radius[0] as f32, radius[1] as f32],
                height: [height[0] as f32, height[1] as f32],
                z_clip: f.z_clip as f32,
            };
            let ok = r.radius.iter().chain(&r.height).all(|v| v.is_finite())
                && r.z_clip.is_finite()
                && 0.0 <= r.radius[0]
                && r.radius[0] < r.radius[1]
                && r.height[0] < r.height[1];
            if !ok {
                return Err(cx.err(p.span(), "placement", "radius and height are finite [min, max) ranges with min < max, radius ≥ 0"));
            }
            r
        }
    };
    let (linking, knots) = match &file.actions {
        None => (false, vec![]),
        Some(a) => {
            let knots = a
                .get_ref()
                .untie
                .iter()
                .map(|n| {
                    cx.joints
                        .get(n.get_ref())
                        .copied()
                        .ok_or_else(|| cx.err(n.span(), "actions.untie", format!("no joint is named '{}'", n.get_ref())))
                })
                .collect::<R<Vec<_>>>()?;
            (a.get_ref().link, knots)
        }
    };
    let robot = match &file.robot {
        None => RobotMount::UNSCALED,
        Some(r) => robot(&cx, r, urdf)?,
    };
    let hinge = match &file.hinge_observation {
        None => None,
        Some(h) => {
            let axis = v3(h.get_ref().axis);
            if !axis.is_finite() || (axis.length() - 1.0).abs() > 1e-3 {
                return Err(cx.err(h.span(), "hinge_observation.axis", "must be a unit vector"));
            }
            Some(HingeObs { body: cx.body(&h.get_ref().body, "hinge_observation.body")?, axis })
        }
    };
    let spec = TaskSpec {
        name: file.name.get_ref().clone(),
        profile: options.profile,
        scene,
        objects,
        observed,
        linking,
        knots,
        hinge,
        orientation: crate::manip::Orientation::Euler,
        start_z: start_z.get_ref().iter().map(|&z| z as f32).collect(),
        start: starts(&cx, file, &reach)?,
        settle_start: false,
        reach,
        robot,
        goal,
        settle: crate::manip::Settle::FAST,
        carry: crate::manip::Carry::Component,
        codec: Codec::Paper,
        reset_each_expand: reset,
    };
    let mut spec = apply_profile(spec, options);
    if let Some(c) = over.and_then(|o| o.codec.as_ref()) {
        spec.codec = match c.get_ref().as_str() {
            "paper" => Codec::Paper,
            "released" => Codec::Released,
            other => return Err(cx.err(c.span(), "profiles.codec", format!("unknown codec '{other}' (paper or released)"))),
        };
    }
    if let Some(c) = over.and_then(|o| o.settle.as_ref()) {
        let rule = match c.get_ref().as_str() {
            "fast" => crate::manip::Settle::FAST,
            "reference" => crate::manip::Settle::REFERENCE,
            other => return Err(cx.err(c.span(), "profiles.settle", format!("unknown settle rule '{other}' (fast or reference)"))),
        };
        // A settle rule the caller asks for (`TaskOptions::settle`) wins over the file's.
        if options.settle.is_none() {
            spec.settle = rule;
        }
    }
    if let Some(s) = file.start.get_ref().settle {
        spec.settle_start = s;
    }
    check_overlaps(&cx, file, &spec)?;
    let whole = 0..0;
    spec.validate().map_err(|e| cx.err(whole.clone(), "", e.to_string()))?;
    spec.scene.validate().map_err(|e| cx.err(whole, "", e.to_string()))?;
    Ok(spec)
}

fn goal(cx: &Ctx<'_>, g: &Spanned<GoalFile>, path: &str, depth: usize, slots: &[BodyId], objects: &[BodyId], scene: &Scene) -> R<Goal> {
    let f = g.get_ref();
    let key = |s: &str| format!("{path}.{s}");
    let present = [
        ("height", f.height.is_some()),
        ("hold", f.hold.is_some()),
        ("count", f.count.is_some()),
        ("bands", f.bands.is_some()),
        ("object", f.object.is_some()),
        ("objects", f.objects.is_some()),
        ("distance", f.distance.is_some()),
        ("point", f.point.is_some()),
        ("radius", f.radius.is_some()),
        ("surface", f.surface.is_some()),
        ("gap", f.gap.is_some()),
    ];
    let Some(kind_field) = &f.kind else {
        let (name, list, all) = match (&f.all_of, &f.any_of) {
            (Some(list), None) => ("all-of", list, true),
            (None, Some(list)) => ("any-of", list, false),
            _ => return Err(cx.err(g.span(), path, "a goal has a `type`, or one of `all-of` and `any-of`")),
        };
        if let Some((k, _)) = present.iter().find(|(_, p)| *p) {
            return Err(cx.err(g.span(), key(k), format!("an `{name}` goal has only `{name}`; `{k}` belongs in one of its goals")));
        }
        if depth >= MAX_GOAL_DEPTH {
            return Err(cx.err(g.span(), key(name), format!("all-of/any-of nest at most {MAX_GOAL_DEPTH} deep")));
        }
        if list.is_empty() {
            return Err(cx.err(g.span(), key(name), "list at least one goal"));
        }
        let goals = list
            .iter()
            .enumerate()
            .map(|(i, sub)| goal(cx, sub, &format!("{path}.{name}[{i}]"), depth + 1, slots, objects, scene))
            .collect::<R<Vec<_>>>()?;
        return Ok(if all { Goal::AllOf(goals) } else { Goal::AnyOf(goals) });
    };
    if f.all_of.is_some() || f.any_of.is_some() {
        return Err(cx.err(g.span(), path, "a goal has a `type`, or one of `all-of` and `any-of`"));
    }
    let kind = kind_field.get_ref().as_str();
    let missing = |name: &str| cx.err(g.span(), key(name), format!("a `{kind}` goal needs `{name}`"));
    let slot = |n: &Spanned<String>, k: &str| {
        let id = cx.body(n, &key(k))?;
        slots.iter().position(|&s| s == id).ok_or_else(|| {
            cx.err(n.span(), key(k), format!("'{}' is neither an object nor observed, so the state does not hold it", n.get_ref()))
        })
    };
    let num = |v: &Option<Spanned<f64>>, name: &str, min: f64, inclusive: bool| {
        v.as_ref().ok_or_else(|| missing(name)).and_then(|v| cx.finite(v, &key(name), min, inclusive))
    };
    let height = |v: &Option<Spanned<f64>>, name: &str| {
        let v = v.as_ref().ok_or_else(|| missing(name))?;
        if !v.get_ref().is_finite() {
            return Err(cx.err(v.span(), key(name), "must be finite"));
        }
        Ok(*v.get_ref() as f32)
    };
    // Every key a goal type does not read is an error, so a misplaced key is not silently ignored.
    let allowed: &[&str] = match kind {
        "above" => &["height", "hold"],
        "tower" => &["count", "hold"],
        "sorted-bands" => &["bands"],
        "beyond" => &["object", "distance"],
        "below" => &["object", "height"],
        "near" => &["objects", "point", "radius"],
        "launched" => &["object", "surface", "gap"],
        other => {
            return Err(cx.err(
                kind_field.span(),
                key("type"),
                format!("unknown goal type '{other}' (above, tower, sorted-bands, beyond, below, near, launched)"),
            ));
        }
    };
    if let Some((name, _)) = present.iter().find(|(n, p)| *p && !allowed.contains(n)) {
        return Err(cx.err(g.span(), key(name), format!("a `{kind}` goal has no `{name}`")));
    }
    Ok(match kind {
        "above" => Goal::Tower { height: height(&f.height, "height")?, hold: num(&f.hold, "hold", 0.0, true)? },
        "tower" => {
            let count = f.count.as_ref().ok_or_else(|| missing("count"))?;
            let k = *count.get_ref();
            if k < 2 || k as usize > objects.len() {
                return Err(cx.err(
                    count.span(),
                    key("count"),
                    format!("a tower has 2 to {} (the objects) blocks, got {k}", objects.len()),
                ));
            }
            let height = tower_height(scene, objects, k as usize).ok_or_else(|| {
                cx.err(
                    count.span(),
                    key("count"),
                    format!(
                        "with these objects' heights no height threshold tells a {k}-tower from a {}-tower; use an `above` goal",
                        k - 1
                    ),
                )
            })?;
            Goal::Tower { height, hold: num(&f.hold, "hold", 0.0, true)? }
        }
        "sorted-bands" => {
            let bands = f.bands.as_ref().ok_or_else(|| missing("bands"))?;
            if bands.is_empty() || bands.len() > objects.len() || bands.iter().any(|[lo, hi]| lo.is_nan() || hi.is_nan() || lo >= hi) {
                return Err(cx.err(g.span(), key("bands"), "1 to k bands, each [lo, hi] with lo < hi (±inf allowed)"));
            }
            Goal::SortedBands { bands: bands.iter().map(|&[lo, hi]| (lo as f32, hi as f32)).collect() }
        }
        "beyond" => Goal::Outside {
            slot: slot(f.object.as_ref().ok_or_else(|| missing("object"))?, "object")?,
            radius: num(&f.distance, "distance", 0.0, false)?,
        },
        "below" => {
            Goal::Below { slot: slot(f.object.as_ref().ok_or_else(|| missing("object"))?, "object")?, z: height(&f.height, "height")? }
        }
        "near" => {
            let list = f.objects.as_ref().ok_or_else(|| missing("objects"))?;
            if list.is_empty() {
                return Err(cx.err(g.span(), key("objects"), "name at least one object"));
            }
            let point = v3(f.point.ok_or_else(|| missing("point"))?);
            if !point.is_finite() {
                return Err(cx.err(g.span(), key("point"), "must be finite"));
            }
            Goal::AllNear {
                slots: list.iter().map(|n| slot(n, "objects")).collect::<R<_>>()?,
                point,
                radius: num(&f.radius, "radius", 0.0, false)?,
            }
        }
        _ => {
            let target = cx.body(f.object.as_ref().ok_or_else(|| missing("object"))?, &key("object"))?;
            let surface = cx.body(f.surface.as_ref().ok_or_else(|| missing("surface"))?, &key("surface"))?;
            Goal::Launched { target, surface, gap: num(&f.gap, "gap", 0.0, false)? }
        }
    })
}

/// The height threshold of a `count`-tower: above the highest top-object centre any tower of
/// `count − 1` objects can reach (the tallest objects, the shortest of them on top), below the
/// lowest one a `count`-tower can have (the shortest objects, the tallest on top), halfway
/// between; `None` when the first is not below the second.
pub fn tower_height(scene: &Scene, objects: &[BodyId], count: usize) -> Option<f32> {
    let mut h: Vec<f32> = objects.iter().map(|&b| body_height(&scene.bodies[b.index()])).collect();
    h.sort_by(f32::total_cmp);
    let tallest: Vec<f32> = h.iter().rev().take(count - 1).copied().collect();
    let below_max = tallest.iter().sum::<f32>() - tallest.last()? / 2.0;
    let shortest = &h[..count];
    let above_min = shortest.iter().sum::<f32>() - shortest.last()? / 2.0;
    (below_max < above_min).then_some((below_max + above_min) / 2.0)
}

fn body_height(b: &BodyDesc) -> f32 {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for p in &b.parts {
        if let Some(s) = p.shape.to_parry() {
            let aabb = s.compute_aabb(&p.engine_local());
            lo = lo.min(aabb.mins.z);
            hi = hi.max(aabb.maxs.z);
        }
    }
    (hi - lo).max(0.0)
}

/// Bodies the file places (not the objects, which the start sampler places, except those with a
/// fixed start pose) must not sit inside one another, except where a joint holds them together;
/// objects with fixed start poses must be clear of one another, as the sampler requires of every
/// pair of objects (else it would never find a start).
fn check_overlaps(cx: &Ctx<'_>, file: &SceneFile, spec: &TaskSpec) -> R<()> {
    let scene = &spec.scene;
    let Ok(shapes) = scene.shapes() else { return Ok(()) };
    // (body, its start pose, the span and key an error names, whether it is an object).
    let mut placed: Vec<(usize, Pose, Range<usize>, String, bool)> = (0..scene.bodies.len())
        .filter(|&i| !spec.objects.contains(&BodyId(i as u32)))
        .map(|i| (i, scene.bodies[i].pose, file.bodies[i].span(), format!("bodies.{}.pose", scene.bodies[i].name), false))
        .collect();
    for (o, &id) in spec.objects.iter().enumerate() {
        if let ObjectStart::Fixed(pose) = spec.object_start(o) {
            let name = &scene.bodies[id.index()].name;
            let span = file.start.get_ref().objects.get(name).map_or(file.start.span(), |e| e.span());
            placed.push((id.index(), pose, span, format!("start.objects.{name}.pose"), true));
        }
    }
    for (n, (i, pa, _, _, a_object)) in placed.iter().enumerate() {
        for (j, pb, span, key, b_object) in &placed[n + 1..] {
            let (a, b) = (&scene.bodies[*i], &scene.bodies[*j]);
            if *a_object && *b_object {
                if crate::scene::parts_distance(&shapes[*i], pa, &shapes[*j], pb) <= crate::scene::TOUCH_DISTANCE {
                    return Err(cx.err(
                        span.clone(),
                        key.clone(),
                        format!("'{}' starts touching '{}'; objects must start clear of one another", b.name, a.name),
                    ));
                }
                continue;
            }
            if a.kind == BodyKind::Fixed && b.kind == BodyKind::Fixed {
                continue;
            }
            if scene.joints.iter().any(|jt| (jt.a.index(), jt.b.index()) == (*i, *j) || (jt.a.index(), jt.b.index()) == (*j, *i)) {
                continue;
            }
            let depth = penetration(&shapes[*i], pa, &shapes[*j], pb);
            if depth > MAX_START_OVERLAP {
                return Err(cx.err(span.clone(), key.clone(), format!("'{}' starts {depth:.3} m inside '{}'", b.name, a.name)));
            }
        }
    }
    Ok(())
}

fn penetration(a: &crate::scene::BodyParts, pa: &Pose, b: &crate::scene::BodyParts, pb: &Pose) -> f32 {
    let mut deepest = 0.0f32;
    for (sa, la) in a {
        for (sb, lb) in b {
            if let Ok(Some(c)) = parry3d::query::contact(&(*pa * *la), sa.as_ref(), &(*pb * *lb), sb.as_ref(), 0.0) {
                deepest = deepest.max(-c.dist);
            }
        }
    }
    deepest
}

/// `[robot]`: the built-in arm or a URDF file (read here, relative to the scene file, unless
/// `urdf` gives its recorded text), its base, scale and home. An arm that names a URDF or a home is
/// built once here, so a bad URDF or home is an error at its line rather than at planning.
fn robot(cx: &Ctx<'_>, r: &Spanned<super::format::RobotFile>, urdf: Option<&str>) -> R<RobotMount> {
    let f = r.get_ref();
    if let Some(arm) = &f.arm {
        if arm.get_ref() != "iiwa14" {
            return Err(cx.err(
                arm.span(),
                "robot.arm",
                format!("unknown arm '{}'; the built-in is iiwa14 (`urdf = \"arm.urdf\"` names another)", arm.get_ref()),
            ));
        }
        if let Some(u) = &f.urdf {
            return Err(cx.err(u.span(), "robot.urdf", "give `arm` or `urdf`, not both"));
        }
    }
    if !(f.scale.is_finite() && f.scale > 0.0 && f.home_bearing.is_finite()) {
        return Err(cx.err(r.span(), "robot", "`scale` must be positive and `home_bearing` finite"));
    }
    let home = match &f.home {
        Some(h) if h.get_ref().iter().any(|v| !v.is_finite()) => return Err(cx.err(h.span(), "robot.home", "must be finite")),
        h => h.as_ref().map(|h| h.get_ref().clone()),
    };
    let urdf = match &f.urdf {
        None => None,
        Some(rel) => {
            let xml = match urdf {
                Some(xml) => xml.to_string(),
                None => {
                    let path = cx.dir.join(rel.get_ref());
                    std::fs::read_to_string(&path)
                        .map_err(|e| cx.err(rel.span(), "robot.urdf", format!("cannot read '{}': {e}", path.display())))?
                }
            };
            Some(UrdfArm { path: rel.get_ref().into(), xml: xml.into() })
        }
    };
    let base = match &f.base {
        None => RobotBase::ORIGIN,
        Some(b) => {
            let base = RobotBase { at: b.get_ref().at, yaw: b.get_ref().yaw };
            // Within the world the simulator keeps bodies in: an arm beyond it reaches nothing.
            let limit = f64::from(crate::manip::WORLD_LIMIT);
            if !base.is_finite() || base.at.iter().any(|v| v.abs() > limit) {
                return Err(cx.err(
                    b.span(),
                    "robot.base",
                    format!("`at` must be finite and within {limit} m of the origin, `yaw` finite"),
                ));
            }
            base
        }
    };
    let mount = RobotMount { base, scale: f.scale, home_bearing: f.home_bearing, urdf, home };
    if mount.urdf.is_some() || mount.home.is_some() {
        mount.build_arm().map_err(|e| {
            let message = e.to_string();
            match (&f.home, &f.urdf) {
                (Some(h), _) if message.contains("home") => cx.err(h.span(), "robot.home", message),
                (_, Some(u)) => cx.err(u.span(), "robot.urdf", message),
                _ => cx.err(r.span(), "robot", message),
            }
        })?;
    }
    Ok(mount)
}

/// `[start.objects.NAME]`: each object's [`ObjectStart`]; empty when every object starts as
/// [`ObjectStart::PLACEMENT`], as a task without per-object starts does.
fn starts(cx: &Ctx<'_>, file: &SceneFile, reach: &Reach) -> R<Vec<ObjectStart>> {
    let names = file.objects.get_ref();
    let mut out = vec![ObjectStart::PLACEMENT; names.len()];
    for (name, entry) in &file.start.get_ref().objects {
        let key = format!("start.objects.{name}");
        let i = names
            .iter()
            .position(|n| n.get_ref() == name)
            .ok_or_else(|| cx.err(entry.span(), &key, format!("'{name}' is not one of `objects`")))?;
        out[i] = object_start(cx, entry.get_ref(), entry.span(), &key, reach)?;
        out[i].validate().map_err(|m| cx.err(entry.span(), &key, m))?;
    }
    Ok(if out.iter().all(|s| *s == ObjectStart::PLACEMENT) { vec![] } else { out })
}

fn object_start(cx: &Ctx<'_>, e: &ObjectStartFile, span: Range<usize>, key: &str, reach: &Reach) -> R<ObjectStart> {
    let k = |s: &str| format!("{key}.{s}");
    let range = |r: [f64; 2], span: Range<usize>, key: String, what: &str| {
        if r.iter().all(|v| v.is_finite()) && r[0] <= r[1] {
            Ok([r[0] as f32, r[1] as f32])
        } else {
            Err(cx.err(span, key, format!("{what} must be a finite [lo, hi] with lo ≤ hi")))
        }
    };
    if let Some(p) = &e.pose {
        if e.region.is_some() || e.yaw.is_some() {
            return Err(cx.err(span, k("pose"), "a fixed `pose` takes no `region` or `yaw`"));
        }
        return Ok(ObjectStart::Fixed(cx.pose(p.get_ref(), p.span(), &k("pose"))?));
    }
    let yaw = e.yaw.as_ref().map(|y| range(*y.get_ref(), y.span(), k("yaw"), "a yaw range")).transpose()?;
    let region = match &e.region {
        None => StartRegion::Placement,
        Some(r) => {
            let f = r.get_ref();
            let rk = k("region");
            match (f.min, f.max, f.radius, f.bearing) {
                (Some(min), Some(max), None, None) => {
                    let x = range([min[0], max[0]], r.span(), rk.clone(), "x (min[0], max[0])")?;
                    let y = range([min[1], max[1]], r.span(), rk, "y (min[1], max[1])")?;
                    StartRegion::Rect { min: [x[0], y[0]], max: [x[1], y[1]] }
                }
                (None, None, radius, bearing) if radius.is_some() || bearing.is_some() => {
                    let radius = match radius {
                        Some(rr) => range(rr, r.span(), format!("{rk}.radius"), "radius")?,
                        None => reach.radius,
                    };
                    if radius[0] < 0.0 {
                        return Err(cx.err(r.span(), format!("{rk}.radius"), "radius must be at least 0"));
                    }
                    let pi = std::f32::consts::PI;
                    let bearing = bearing.map_or(Ok([-pi, pi]), |b| range(b, r.span(), format!("{rk}.bearing"), "bearing"))?;
                    StartRegion::Annulus { radius, bearing }
                }
                _ => {
                    return Err(cx.err(
                        r.span(),
                        rk,
                        "a region is a box `{ min = [x, y], max = [x, y] }` or an annulus `{ radius = [min, max], bearing = [lo, hi] }`",
                    ));
                }
            }
        }
    };
    Ok(ObjectStart::Sampled { region, yaw })
}
