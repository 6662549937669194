//! Exact rejection of a tool pose before IK, from the arm's shoulder–wrist geometry.
//!
//! On an arm whose first joints all turn about one point (the shoulder) and whose last joints
//! all turn about another (the wrist centre), with a single joint (the elbow) between them, the
//! distance from shoulder to wrist depends on the elbow alone. The wrist centre is fixed in the
//! tool frame, so a tool pose puts it at one point: if that point is nearer or farther from the
//! shoulder than any elbow angle allows, no joint values reach the pose. The KUKA iiwa and most
//! 7-DOF arms have this shape. It matters on a table: near the base a straight top-down grasp
//! puts the wrist directly over the object, closer to the shoulder than the elbow can fold
//! (≈ 0.49 m on the iiwa at scale 1.2), and IK would spend all its restarts finding that out.

use super::Arm;
use super::chain::{Frame, JointKind};
use super::kinematics::Fk;
use glam::DVec3;

/// Two points closer than this (m) are taken as one when looking for the shoulder and wrist.
const MEET: f64 = 1e-7;

/// Elbow angles sampled when finding the shoulder–wrist distance range; the squared distance is
/// a sinusoid of the elbow angle, so this resolves its extremes to far below a micrometre.
const ELBOW_SAMPLES: usize = 4096;

/// The shoulder–wrist distance range of an arm with a spherical shoulder and wrist.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WristReach {
    /// The shoulder point in the world (fixed: only joints turning about it move before it).
    shoulder: DVec3,
    /// The wrist centre in the tool (TCP) frame.
    wrist_in_tool: DVec3,
    /// The least and greatest shoulder–wrist distance over the elbow's range (m).
    range: (f64, f64),
}

impl WristReach {
    /// The model of `arm`, or `None` when its chain does not have the shape (a prismatic joint,
    /// first or last joints that do not meet in a point, or more than one joint between them).
    pub fn of(arm: &Arm) -> Option<Self> {
        let chain = arm.chain();
        let n = chain.dof();
        if n < 3 || chain.moving().iter().any(|&i| chain.joints()[i].kind != JointKind::Revolute) {
            return None;
        }
        let mut fk = Fk::new(chain);
        let mut q = vec![0.0; n];
        chain.forward(&q, &mut fk);
        let axes = fk.axes.clone();
        let shoulder = meeting_point(axes[0], axes[1])?;
        let wrist = meeting_point(axes[n - 2], axes[n - 1])?;
        let through = |p: DVec3, (a, u): (DVec3, DVec3)| ((p - a) - u * (p - a).dot(u)).length() < MEET;
        let first = axes.iter().take_while(|&&ax| through(shoulder, ax)).count();
        let last = n - axes.iter().rev().take_while(|&&ax| through(wrist, ax)).count();
        // Exactly the elbow between the shoulder's and the wrist's joints.
        if first == 0 || last != first + 1 {
            return None;
        }
        let elbow = first;
        let tool = fk.frames[arm.tcp_frame()];
        let wrist_in_tool = tool.inverse().transform_point(wrist);
        // The wrist rides on the elbow's child link; the joints before the elbow stay at zero
        // while it is swept, which loses nothing since they turn about the shoulder.
        let link = chain.moving()[elbow] + 1;
        let wrist_in_link = fk.frames[link].inverse().transform_point(wrist);
        let (lo, hi) = (chain.joints()[chain.moving()[elbow]].lower, chain.joints()[chain.moving()[elbow]].upper);
        let mut range = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..=ELBOW_SAMPLES {
            q[elbow] = lo + (hi - lo) * k as f64 / ELBOW_SAMPLES as f64;
            chain.forward_frames(&q, &mut fk);
            let d = (fk.frames[link].transform_point(wrist_in_link) - shoulder).length();
            range = (range.0.min(d), range.1.max(d));
        }
        range.1.is_finite().then_some(Self { shoulder, wrist_in_tool, range })
    }

    /// The shoulder point in the world.
    pub fn shoulder(&self) -> DVec3 {
        self.shoulder
    }

    /// The wrist centre in the tool frame.
    pub fn wrist_in_tool(&self) -> DVec3 {
        self.wrist_in_tool
    }

    /// The least and greatest shoulder–wrist distance the elbow allows (m).
    pub fn range(&self) -> (f64, f64) {
        self.range
    }

    /// How far outside the distance range the wrist of `tool` lies (m; ≤ 0 inside it). A pose
    /// more than IK's tolerance outside cannot be reached.
    pub fn excess(&self, tool: &Frame) -> f64 {
        let d = (tool.transform_point(self.wrist_in_tool) - self.shoulder).length();
        (self.range.0 - d).max(d - self.range.1)
    }
}

/// Where two joint axes (anchor, unit direction) meet, if they do and are not parallel.
fn meeting_point((a, u): (DVec3, DVec3), (b, v): (DVec3, DVec3)) -> Option<DVec3> {
    let w = a - b;
    let (uv, uw, vw) = (u.dot(v), u.dot(w), v.dot(w));
    let den = 1.0 - uv * uv;
    if den < 1e-9 {
        return None;
    }
    let s = (uv * vw - uw) / den;
    let t = (vw - uv * uw) / den;
    let (p, r) = (a + u * s, b + v * t);
    ((p - r).length() < MEET).then_some(p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::Chain;
    use crate::arm::kinematics::IkConfig;
    use crate::arm::kinematics::{IkMode, IkSolver, IkTarget};
    use proptest::prelude::*;

    fn iiwa() -> Arm {
        Arm::iiwa14(1.2).unwrap()
    }

    #[test]
    fn iiwa_has_a_spherical_shoulder_and_wrist() {
        let w = WristReach::of(&iiwa()).expect("the iiwa has the shape");
        // Shoulder at joint 2's height, (0.1575 + 0.2025) * 1.2; upper arm 0.42 * 1.2, forearm
        // 0.4 * 1.2, elbow ±120°: the range is |a ± b| folded to the law of cosines at 120°.
        assert!((w.shoulder() - DVec3::new(0.0, 0.0, 0.432)).length() < 1e-9);
        let (a, b) = (0.504f64, 0.48f64);
        let near = (a * a + b * b + 2.0 * a * b * (2.0943951023931953f64).cos()).sqrt();
        assert!((w.range().0 - near).abs() < 1e-6, "{:?} vs {near}", w.range());
        assert!((w.range().1 - (a + b)).abs() < 1e-6, "{:?}", w.range());
    }

    #[test]
    fn a_mounted_arm_moves_its_shoulder_with_it() {
        let mount = Frame::new(DVec3::new(1.0, -2.0, 0.3), glam::DQuat::from_rotation_z(0.7));
        let moved = WristReach::of(&iiwa().with_mount(mount).unwrap()).unwrap();
        let here = WristReach::of(&iiwa()).unwrap();
        assert!((moved.shoulder() - mount.transform_point(here.shoulder())).length() < 1e-9);
        assert!((moved.range().0 - here.range().0).abs() < 1e-9 && (moved.range().1 - here.range().1).abs() < 1e-9);
    }

    #[test]
    fn an_arm_without_a_spherical_wrist_has_no_model() {
        // Two joints with parallel axes: no shoulder point, so no claim is made about reach.
        let planar = r#"<robot name="p">
            <link name="b"/><link name="l1"/><link name="l2"/><link name="l3"/>
            <joint name="j1" type="revolute"><parent link="b"/><child link="l1"/>
              <axis xyz="0 0 1"/><limit lower="-3" upper="3"/></joint>
            <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
              <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3"/></joint>
            <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
              <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3"/></joint>
          </robot>"#;
        let chain = Chain::from_urdf(planar, "b", "l3").unwrap();
        let arm = Arm::from_chain(chain, &[0.02], crate::arm::Gripper::default(), 1.0, vec![0.0; 3]).unwrap();
        assert_eq!(WristReach::of(&arm), None);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// The test never rejects a pose the arm actually reaches: every configuration inside
        /// the limits puts its wrist inside the range.
        #[test]
        fn every_reached_pose_is_admitted(u in proptest::collection::vec(0.0f64..1.0, 7)) {
            let arm = iiwa();
            let w = WristReach::of(&arm).unwrap();
            let q: Vec<f64> = arm.chain().lower().zip(arm.chain().upper()).zip(&u).map(|((l, h), t)| l + (h - l) * t).collect();
            let mut fk = Fk::new(arm.chain());
            arm.chain().forward(&q, &mut fk);
            prop_assert!(w.excess(&fk.frames[arm.tcp_frame()]) <= 1e-9);
        }
    }

    #[test]
    fn poses_it_rejects_are_ones_ik_cannot_reach() {
        // A straight top-down tool 0.3 m out on the table: the wrist sits over the object, too
        // close to the shoulder; IK with many restarts agrees.
        let arm = iiwa();
        let w = WristReach::of(&arm).unwrap();
        let down = glam::DQuat::from_rotation_x(std::f64::consts::PI);
        let tool = Frame::new(DVec3::new(0.3, 0.0, 0.05), down);
        assert!(w.excess(&tool) > 0.01, "{}", w.excess(&tool));
        let mut ik = IkSolver::new(arm.chain());
        let goal = IkTarget { pose: tool, frame: arm.tcp_frame(), mode: IkMode::Pose };
        let mut rng = curio::rng::stream(5, 5);
        let cfg = IkConfig { restarts: 64, ..IkConfig::default() };
        assert!(ik.solve(arm.chain(), &goal, arm.home(), &mut rng, &cfg).is_err());
        // 0.6 m out the same tool is inside the range.
        assert!(w.excess(&Frame::new(DVec3::new(0.6, 0.0, 0.05), down)) < 0.0);
    }
}
