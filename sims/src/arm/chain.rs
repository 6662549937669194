//! The serial kinematic chain an arm is made of: fixed joint origins, joint axes and limits, from
//! a built-in KUKA LBR iiwa 14 preset or from a URDF file.

use glam::{DQuat, DVec3, EulerRot};
use std::fmt::Write as _;

/// A rigid transform in f64 (rotation then translation), used inside the kinematics where f32
/// round-off would limit IK convergence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Orientation.
    pub rotation: DQuat,
    /// Position.
    pub translation: DVec3,
}

impl Frame {
    /// The identity transform.
    pub const IDENTITY: Frame = Frame { rotation: DQuat::IDENTITY, translation: DVec3::ZERO };

    /// A transform from a translation and a rotation.
    pub fn new(translation: DVec3, rotation: DQuat) -> Self {
        Self { rotation, translation }
    }

    /// A transform from a URDF `<origin xyz rpy>` (rpy = fixed-axis roll about x, pitch about y,
    /// yaw about z, i.e. `Rz(yaw) * Ry(pitch) * Rx(roll)`).
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        Self { rotation: DQuat::from_euler(EulerRot::ZYX, rpy[2], rpy[1], rpy[0]), translation: DVec3::from_array(xyz) }
    }

    /// `self * other`: `other` expressed in `self`'s parent frame. (No renormalisation: a
    /// chain of unit f64 quaternion products drifts by ~1e-15 per product.)
    #[inline]
    pub fn mul(&self, other: &Frame) -> Frame {
        Frame { rotation: self.rotation * other.rotation, translation: self.translation + self.rotation * other.translation }
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Frame {
        let r = self.rotation.conjugate();
        Frame { rotation: r, translation: -(r * self.translation) }
    }

    /// Applies the transform to a point.
    #[inline]
    pub fn transform_point(&self, p: DVec3) -> DVec3 {
        self.translation + self.rotation * p
    }

    /// The f32 pose parry and the rest of curio-sims use.
    pub fn to_pose(&self) -> parry3d::math::Pose {
        parry3d::math::Pose::from_parts(self.translation.as_vec3(), self.rotation.as_quat().normalize())
    }

    /// From an f32 pose.
    pub fn from_pose(p: &parry3d::math::Pose) -> Self {
        Self { rotation: p.rotation.as_dquat().normalize(), translation: p.translation.as_dvec3() }
    }
}

/// How a joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis by the joint value (radians), within limits.
    Revolute,
    /// Translation along the axis by the joint value (metres), within limits.
    Prismatic,
    /// No motion: a rigid offset (flange, tool).
    Fixed,
}

/// One joint of a serial chain: where it sits on its parent link, how it moves, its limits.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    /// Joint name (URDF `name`).
    pub name: String,
    /// The link this joint moves (URDF `child`).
    pub child: String,
    /// Motion type.
    pub kind: JointKind,
    /// Pose of the joint frame in the parent link's frame (URDF `<origin>`).
    pub origin: Frame,
    /// Unit motion axis in the joint frame (URDF `<axis>`); unused for fixed joints.
    pub axis: DVec3,
    /// Lower limit (rad or m); `-inf..inf` is not allowed, continuous joints get ±π.
    pub lower: f64,
    /// Upper limit.
    pub upper: f64,
}

/// Why a chain could not be built or loaded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ChainError {
    /// The text is not well-formed XML.
    #[error("URDF is not valid XML: {0}")]
    Xml(String),
    /// The XML is not a URDF robot, or an element lacks a required attribute.
    #[error("malformed URDF: {0}")]
    Malformed(String),
    /// A named link does not exist or has no path from the base.
    #[error("no chain from link `{base}` to link `{tip}`")]
    NoChain {
        /// Requested base link.
        base: String,
        /// Requested tip link.
        tip: String,
    },
    /// A joint type this loader does not model (floating, planar).
    #[error("joint `{joint}` has unsupported type `{kind}`")]
    UnsupportedJoint {
        /// Joint name.
        joint: String,
        /// Its URDF type.
        kind: String,
    },
    /// A number, limit or axis is invalid (non-finite, zero axis, lower > upper, bad scale).
    #[error("invalid value: {0}")]
    InvalidValue(String),
}

/// A serial chain from a base link to a tip link: the joints in order, fixed ones included, and
/// where the base link stands in the world (its mount).
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    base: String,
    /// The base link's pose in the world: forward kinematics starts from it, so every frame,
    /// axis and IK target is in world coordinates. The identity for a chain as built or loaded.
    mount: Frame,
    joints: Vec<Joint>,
    /// Index into `joints` of each moving joint, in order.
    moving: Vec<usize>,
}

impl Chain {
    /// A chain from its base link name and joints (base to tip). Validates axes and limits.
    pub fn new(base: impl Into<String>, mut joints: Vec<Joint>) -> Result<Self, ChainError> {
        let mut moving = Vec::new();
        for (i, j) in joints.iter_mut().enumerate() {
            let finite = j.origin.translation.is_finite() && j.origin.rotation.is_finite() && j.axis.is_finite();
            if !finite {
                return Err(ChainError::InvalidValue(format!("joint `{}` has a non-finite origin or axis", j.name)));
            }
            j.origin.rotation = j.origin.rotation.normalize();
            if j.kind != JointKind::Fixed {
                let n = j.axis.length();
                if n < 1e-9 {
                    return Err(ChainError::InvalidValue(format!("joint `{}` has a zero axis", j.name)));
                }
                j.axis /= n;
                if !(j.lower.is_finite() && j.upper.is_finite() && j.lower <= j.upper) {
                    return Err(ChainError::InvalidValue(format!("joint `{}` limits [{}, {}]", j.name, j.lower, j.upper)));
                }
                moving.push(i);
            }
        }
        if moving.is_empty() {
            return Err(ChainError::InvalidValue("the chain has no moving joint".into()));
        }
        Ok(Self { base: base.into(), mount: Frame::IDENTITY, joints, moving })
    }

    /// The chain with its base link standing at `mount` in the world (a robot base moved off the
    /// origin). A finite rigid transform; the rotation is normalised.
    pub fn with_mount(mut self, mount: Frame) -> Result<Self, ChainError> {
        if !(mount.translation.is_finite() && mount.rotation.is_finite() && mount.rotation.length() > 0.5) {
            return Err(ChainError::InvalidValue("the base mount is not a finite rigid transform".into()));
        }
        self.mount = Frame { rotation: mount.rotation.normalize(), translation: mount.translation };
        Ok(self)
    }

    /// The base link's pose in the world ([`Chain::with_mount`]; the identity unless moved).
    pub fn mount(&self) -> &Frame {
        &self.mount
    }

    /// The KUKA LBR iiwa 14 as in Drake's `iiwa14_polytope_collision.urdf` (the model the
    /// released CSP code loads), with every length multiplied by `scale` (1.2 in the stacking
    /// tasks, 1.0 in Push-Away and Bookshelf), ending at the flange link `iiwa_link_ee`.
    ///
    /// Joint origins and axes follow that URDF (RobotLocomotion `iiwa_description/urdf/iiwa14_*`;
    /// the same numbers are reproduced in mc_rbdyn_urdf's iiwa14 test model): every joint turns
    /// about its own z, and the fixed `rpy` offsets make the zero-pose axes z, y, z, −y, z, y, z
    /// with offsets 0.1575, 0.2025, 0.2045, 0.2155, 0.1845, 0.2155, 0.081 and 0.045 m to the
    /// flange. Limits ±2.967 (joints 1, 3, 5), ±2.094 (2, 4, 6), ±3.054 (7) rad.
    pub fn iiwa14(scale: f64) -> Result<Self, ChainError> {
        if !(scale.is_finite() && scale > 0.0) {
            return Err(ChainError::InvalidValue(format!("scale {scale}")));
        }
        const PI: f64 = std::f64::consts::PI;
        const H: f64 = std::f64::consts::FRAC_PI_2;
        let a = 2.96705972839;
        let b = 2.09439510239;
        let c = 3.05432619099;
        // (xyz, rpy, limit) per URDF joint iiwa_joint_1..7.
        let spec: [([f64; 3], [f64; 3], f64); 7] = [
            ([0.0, 0.0, 0.1575], [0.0, 0.0, 0.0], a),
            ([0.0, 0.0, 0.2025], [H, 0.0, PI], b),
            ([0.0, 0.2045, 0.0], [H, 0.0, PI], a),
            ([0.0, 0.0, 0.2155], [H, 0.0, 0.0], b),
            ([0.0, 0.1845, 0.0], [-H, PI, 0.0], a),
            ([0.0, 0.0, 0.2155], [H, 0.0, 0.0], b),
            ([0.0, 0.081, 0.0], [-H, PI, 0.0], c),
        ];
        let mut joints: Vec<Joint> = spec
            .iter()
            .enumerate()
            .map(|(i, (xyz, rpy, lim))| Joint {
                name: format!("iiwa_joint_{}", i + 1),
                child: format!("iiwa_link_{}", i + 1),
                kind: JointKind::Revolute,
                origin: Frame::from_xyz_rpy(xyz.map(|v| v * scale), *rpy),
                axis: DVec3::Z,
                lower: -lim,
                upper: *lim,
            })
            .collect();
        joints.push(Joint {
            name: "iiwa_joint_ee".into(),
            child: "iiwa_link_ee".into(),
            kind: JointKind::Fixed,
            origin: Frame::from_xyz_rpy([0.0, 0.0, 0.045 * scale], [0.0; 3]),
            axis: DVec3::Z,
            lower: 0.0,
            upper: 0.0,
        });
        Self::new("iiwa_link_0", joints)
    }

    /// Loads the chain from link `base` to link `tip` of a URDF document. Revolute, continuous
    /// (limited to ±π), prismatic and fixed joints are supported; mimic tags are ignored.
    pub fn from_urdf(xml: &str, base: &str, tip: &str) -> Result<Self, ChainError> {
        let doc = roxmltree::Document::parse(xml).map_err(|e| ChainError::Xml(e.to_string()))?;
        let robot = doc.root_element();
        if robot.tag_name().name() != "robot" {
            return Err(ChainError::Malformed(format!("root element is <{}>, not <robot>", robot.tag_name().name())));
        }
        let links: Vec<&str> = robot.children().filter(|n| n.has_tag_name("link")).filter_map(|n| n.attribute("name")).collect();
        for l in [base, tip] {
            if !links.contains(&l) {
                return Err(ChainError::NoChain { base: base.into(), tip: tip.into() });
            }
        }
        // Walk from the tip up through parent joints to the base.
        let joint_nodes: Vec<roxmltree::Node> = robot.children().filter(|n| n.has_tag_name("joint")).collect();
        let mut chain_rev = Vec::new();
        let mut link = tip.to_string();
        while link != base {
            let node = joint_nodes
                .iter()
                .find(|j| j.children().any(|c| c.has_tag_name("child") && c.attribute("link") == Some(link.as_str())))
                .ok_or_else(|| ChainError::NoChain { base: base.into(), tip: tip.into() })?;
            let joint = parse_joint(node)?;
            let parent = node
                .children()
                .find(|c| c.has_tag_name("parent"))
                .and_then(|c| c.attribute("link"))
                .ok_or_else(|| ChainError::Malformed(format!("joint `{}` has no parent link", joint.name)))?
                .to_string();
            chain_rev.push(joint);
            if chain_rev.len() > joint_nodes.len() {
                return Err(ChainError::Malformed("the joint graph has a cycle".into()));
            }
            link = parent;
        }
        chain_rev.reverse();
        Self::new(base, chain_rev)
    }

    /// The base and tip links of a URDF document that describes one serial chain: the link that
    /// is no joint's child and the link that is no joint's parent. An error when the document
    /// branches or has several roots (name the links with [`Chain::from_urdf`] then).
    pub fn urdf_endpoints(xml: &str) -> Result<(String, String), ChainError> {
        let doc = roxmltree::Document::parse(xml).map_err(|e| ChainError::Xml(e.to_string()))?;
        let robot = doc.root_element();
        if robot.tag_name().name() != "robot" {
            return Err(ChainError::Malformed(format!("root element is <{}>, not <robot>", robot.tag_name().name())));
        }
        let links: Vec<&str> = robot.children().filter(|n| n.has_tag_name("link")).filter_map(|n| n.attribute("name")).collect();
        let ends = |tag: &str| -> Vec<&str> {
            robot
                .children()
                .filter(|n| n.has_tag_name("joint"))
                .filter_map(|j| j.children().find(|c| c.has_tag_name(tag)).and_then(|c| c.attribute("link")))
                .collect()
        };
        let (parents, children) = (ends("parent"), ends("child"));
        let roots: Vec<&str> = links.iter().copied().filter(|l| !children.contains(l)).collect();
        let leaves: Vec<&str> = links.iter().copied().filter(|l| !parents.contains(l)).collect();
        match (roots.as_slice(), leaves.as_slice()) {
            ([base], [tip]) => Ok((base.to_string(), tip.to_string())),
            _ => Err(ChainError::Malformed(format!(
                "not a single serial chain: roots {roots:?}, leaves {leaves:?}; name the base and tip links explicitly"
            ))),
        }
    }

    /// Writes the chain as a URDF document (links without geometry), named `name`. The mount is
    /// not part of it: a URDF describes the robot, not where it stands.
    pub fn to_urdf(&self, name: &str) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "<?xml version=\"1.0\"?>\n<robot name=\"{name}\">\n  <link name=\"{}\"/>", self.base);
        let mut parent = self.base.as_str();
        for j in &self.joints {
            let (yaw, pitch, roll) = j.origin.rotation.to_euler(EulerRot::ZYX);
            let t = j.origin.translation;
            let kind = match j.kind {
                JointKind::Revolute => "revolute",
                JointKind::Prismatic => "prismatic",
                JointKind::Fixed => "fixed",
            };
            let _ = writeln!(s, "  <link name=\"{}\"/>", j.child);
            let _ = writeln!(s, "  <joint name=\"{}\" type=\"{kind}\">", j.name);
            let _ = writeln!(s, "    <parent link=\"{parent}\"/>\n    <child link=\"{}\"/>", j.child);
            let _ = writeln!(s, "    <origin xyz=\"{:e} {:e} {:e}\" rpy=\"{roll:e} {pitch:e} {yaw:e}\"/>", t.x, t.y, t.z);
            if j.kind != JointKind::Fixed {
                let _ = writeln!(s, "    <axis xyz=\"{:e} {:e} {:e}\"/>", j.axis.x, j.axis.y, j.axis.z);
                let _ = writeln!(s, "    <limit lower=\"{:e}\" upper=\"{:e}\" effort=\"300\" velocity=\"10\"/>", j.lower, j.upper);
            }
            let _ = writeln!(s, "  </joint>");
            parent = &j.child;
        }
        s.push_str("</robot>\n");
        s
    }

    /// Name of the base link.
    pub fn base(&self) -> &str {
        &self.base
    }

    /// Name of the tip link.
    pub fn tip(&self) -> &str {
        self.joints.last().map(|j| j.child.as_str()).unwrap_or(&self.base)
    }

    /// All joints, fixed ones included, base to tip.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Number of moving joints (the configuration dimension).
    pub fn dof(&self) -> usize {
        self.moving.len()
    }

    /// Indices into [`Chain::joints`] of the moving joints.
    pub fn moving(&self) -> &[usize] {
        &self.moving
    }

    /// Lower limits of the moving joints.
    pub fn lower(&self) -> impl Iterator<Item = f64> + '_ {
        self.moving.iter().map(|&i| self.joints[i].lower)
    }

    /// Upper limits of the moving joints.
    pub fn upper(&self) -> impl Iterator<Item = f64> + '_ {
        self.moving.iter().map(|&i| self.joints[i].upper)
    }

    /// The frame index (0 = base link, `k + 1` = child link of joint `k`) of a link by name.
    pub fn frame_of(&self, link: &str) -> Option<usize> {
        if link == self.base {
            return Some(0);
        }
        self.joints.iter().position(|j| j.child == link).map(|k| k + 1)
    }

    /// Appends a fixed joint at the tip (a tool or flange offset) with a new child link.
    pub fn push_fixed(&mut self, name: &str, child: &str, origin: Frame) -> Result<(), ChainError> {
        if !(origin.translation.is_finite() && origin.rotation.is_finite()) {
            return Err(ChainError::InvalidValue(format!("fixed joint `{name}` origin")));
        }
        self.joints.push(Joint {
            name: name.into(),
            child: child.into(),
            kind: JointKind::Fixed,
            origin: Frame { rotation: origin.rotation.normalize(), translation: origin.translation },
            axis: DVec3::Z,
            lower: 0.0,
            upper: 0.0,
        });
        Ok(())
    }
}

fn parse_floats<const N: usize>(s: &str, what: &str) -> Result<[f64; N], ChainError> {
    let mut out = [0.0; N];
    let mut it = s.split_whitespace();
    for o in &mut out {
        let tok = it.next().ok_or_else(|| ChainError::Malformed(format!("`{what}` needs {N} numbers, got `{s}`")))?;
        *o = tok.parse::<f64>().map_err(|_| ChainError::Malformed(format!("`{what}` has a bad number `{tok}`")))?;
        if !o.is_finite() {
            return Err(ChainError::InvalidValue(format!("`{what}` = `{s}`")));
        }
    }
    if it.next().is_some() {
        return Err(ChainError::Malformed(format!("`{what}` has more than {N} numbers: `{s}`")));
    }
    Ok(out)
}

fn parse_joint(node: &roxmltree::Node) -> Result<Joint, ChainError> {
    let name = node.attribute("name").ok_or_else(|| ChainError::Malformed("a joint has no name".into()))?.to_string();
    let ty = node.attribute("type").ok_or_else(|| ChainError::Malformed(format!("joint `{name}` has no type")))?;
    let kind = match ty {
        "revolute" | "continuous" => JointKind::Revolute,
        "prismatic" => JointKind::Prismatic,
        "fixed" => JointKind::Fixed,
        other => return Err(ChainError::UnsupportedJoint { joint: name, kind: other.into() }),
    };
    let child = node
        .children()
        .find(|c| c.has_tag_name("child"))
        .and_then(|c| c.attribute("link"))
        .ok_or_else(|| ChainError::Malformed(format!("joint `{name}` has no child link")))?
        .to_string();
    let origin = match node.children().find(|c| c.has_tag_name("origin")) {
        Some(o) => {
            let xyz = o.attribute("xyz").map(|s| parse_floats::<3>(s, "origin xyz")).transpose()?.unwrap_or([0.0; 3]);
            let rpy = o.attribute("rpy").map(|s| parse_floats::<3>(s, "origin rpy")).transpose()?.unwrap_or([0.0; 3]);
            Frame::from_xyz_rpy(xyz, rpy)
        }
        None => Frame::IDENTITY,
    };
    // URDF's default axis is x.
    let axis = match node.children().find(|c| c.has_tag_name("axis")).and_then(|a| a.attribute("xyz")) {
        Some(s) => DVec3::from_array(parse_floats::<3>(s, "axis xyz")?),
        None => DVec3::X,
    };
    let (lower, upper) = match (ty, node.children().find(|c| c.has_tag_name("limit"))) {
        ("continuous", _) => (-std::f64::consts::PI, std::f64::consts::PI),
        ("fixed", _) => (0.0, 0.0),
        (_, Some(l)) => {
            let get = |k: &str| -> Result<f64, ChainError> {
                match l.attribute(k) {
                    Some(v) => Ok(parse_floats::<1>(v, k)?[0]),
                    None => Ok(0.0),
                }
            };
            (get("lower")?, get("upper")?)
        }
        (_, None) => return Err(ChainError::Malformed(format!("joint `{name}` ({ty}) has no <limit>"))),
    };
    Ok(Joint { name, child, kind, origin, axis, lower, upper })
}
