//! URDF loading: the iiwa preset written as URDF and read back gives the same FK; a hand-made
//! URDF with fixed, continuous and prismatic joints matches hand-computed poses; bad URDF is a
//! typed error.

use curio::rng::{stream, unit_f64};
use curio_sims::arm::{Arm, Chain, ChainError, Fk, Gripper};
use glam::{DQuat, DVec3};

/// Quaternions equal up to sign (acos-based angles lose precision near zero).
fn same_rotation(a: DQuat, b: DQuat) -> bool {
    (a - b).length().min((a + b).length()) < 1e-9
}

/// `text` in a file of a fresh temporary folder, removed when the returned guard drops.
fn temp_file(name: &str, text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

#[test]
fn iiwa_preset_round_trips_through_a_urdf_file() {
    let preset = Chain::iiwa14(1.2).unwrap();
    let (_dir, path) = temp_file("iiwa14.urdf", &preset.to_urdf("iiwa14"));
    let text = std::fs::read_to_string(&path).unwrap();
    let loaded = Chain::from_urdf(&text, "iiwa_link_0", "iiwa_link_ee").unwrap();
    assert_eq!(loaded.dof(), 7);
    assert_eq!(loaded.joints().len(), preset.joints().len());
    for (a, b) in preset.lower().zip(loaded.lower()).chain(preset.upper().zip(loaded.upper())) {
        assert!((a - b).abs() < 1e-12);
    }
    let (mut fa, mut fb) = (Fk::new(&preset), Fk::new(&loaded));
    let mut rng = stream(4, 0);
    for _ in 0..50 {
        let q: Vec<f64> = preset.lower().zip(preset.upper()).map(|(l, u)| l + (u - l) * unit_f64(&mut rng)).collect();
        preset.forward(&q, &mut fa);
        loaded.forward(&q, &mut fb);
        for (x, y) in fa.frames.iter().zip(&fb.frames) {
            assert!((x.translation - y.translation).length() < 1e-9);
            assert!(same_rotation(x.rotation, y.rotation));
        }
    }
    // A sub-chain can be loaded too.
    let short = Chain::from_urdf(&text, "iiwa_link_2", "iiwa_link_5").unwrap();
    assert_eq!(short.dof(), 3);
    let _ = std::fs::remove_file(path);
}

const TOY: &str = r#"<?xml version="1.0"?>
<robot name="toy">
  <link name="world"/>
  <link name="base"/>
  <link name="upper"/>
  <link name="slider"/>
  <link name="tip"/>
  <link name="unrelated"/>
  <joint name="mount" type="fixed">
    <parent link="world"/><child link="base"/>
    <origin xyz="0 0 0.5"/>
  </joint>
  <joint name="shoulder" type="continuous">
    <parent link="base"/><child link="upper"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="upper"/><child link="slider"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.4" effort="1" velocity="1"/>
  </joint>
  <joint name="wrist" type="fixed">
    <parent link="slider"/><child link="tip"/>
    <origin xyz="0.1 0 0" rpy="0 1.5707963267948966 0"/>
  </joint>
  <joint name="other" type="fixed">
    <parent link="world"/><child link="unrelated"/>
  </joint>
</robot>"#;

#[test]
fn hand_written_urdf_matches_hand_computed_fk() {
    let (_dir, path) = temp_file("toy.urdf", TOY);
    let chain = Chain::from_urdf(&std::fs::read_to_string(&path).unwrap(), "world", "tip").unwrap();
    assert_eq!(chain.dof(), 2);
    let (lo, hi): (Vec<f64>, Vec<f64>) = (chain.lower().collect(), chain.upper().collect());
    assert_eq!(hi[1], 0.4);
    assert!((lo[0] + std::f64::consts::PI).abs() < 1e-12, "continuous joints get ±π");
    let mut fk = Fk::new(&chain);
    // Shoulder at 90° about z, slider out by 0.2: the tip is at radius 0.3 + 0.2 + 0.1 along +y.
    chain.forward(&[std::f64::consts::FRAC_PI_2, 0.2], &mut fk);
    let tip = fk.tip();
    assert!((tip.translation - DVec3::new(0.0, 0.6, 0.5)).length() < 1e-12, "{:?}", tip.translation);
    // The tip frame's z is the wrist's pitched z: Rz(90°) Ry(90°) z = Rz(90°) x = y.
    assert!((tip.rotation * DVec3::Z - DVec3::Y).length() < 1e-9);
    assert_eq!(chain.frame_of("slider"), Some(3));
    let _ = std::fs::remove_file(path);
}

#[test]
fn bad_urdf_is_a_typed_error() {
    assert!(matches!(Chain::from_urdf("<robot><link", "a", "b"), Err(ChainError::Xml(_))));
    assert!(matches!(Chain::from_urdf("<model/>", "a", "b"), Err(ChainError::Malformed(_))));
    assert!(matches!(Chain::from_urdf(TOY, "world", "nowhere"), Err(ChainError::NoChain { .. })));
    assert!(matches!(Chain::from_urdf(TOY, "tip", "world"), Err(ChainError::NoChain { .. })));
    let floating = TOY.replace("type=\"continuous\"", "type=\"floating\"");
    assert!(matches!(Chain::from_urdf(&floating, "world", "tip"), Err(ChainError::UnsupportedJoint { .. })));
    let bad_number = TOY.replace("upper=\"0.4\"", "upper=\"zero\"");
    assert!(matches!(Chain::from_urdf(&bad_number, "world", "tip"), Err(ChainError::Malformed(_))));
    let inverted = TOY.replace("upper=\"0.4\"", "upper=\"-1\"");
    assert!(matches!(Chain::from_urdf(&inverted, "world", "tip"), Err(ChainError::InvalidValue(_))));
    let zero_axis = TOY.replace("<axis xyz=\"1 0 0\"/>", "<axis xyz=\"0 0 0\"/>");
    assert!(matches!(Chain::from_urdf(&zero_axis, "world", "tip"), Err(ChainError::InvalidValue(_))));
    let no_limit = TOY.replace("<limit lower=\"0\" upper=\"0.4\" effort=\"1\" velocity=\"1\"/>", "");
    assert!(matches!(Chain::from_urdf(&no_limit, "world", "tip"), Err(ChainError::Malformed(_))));
    let nan = TOY.replace("xyz=\"0.3 0 0\"", "xyz=\"NaN 0 0\"");
    assert!(Chain::from_urdf(&nan, "world", "tip").is_err());
    assert!(Chain::iiwa14(0.0).is_err() && Chain::iiwa14(f64::NAN).is_err());
}

#[test]
fn an_arm_builds_from_a_urdf_chain() {
    let urdf = Chain::iiwa14(1.0).unwrap().to_urdf("iiwa14");
    let home = vec![0.0, -0.2, 0.0, -1.9, 0.0, 1.44, 0.0];
    let arm = Arm::from_urdf(&urdf, "iiwa_link_0", "iiwa_link_ee", 0.06, Gripper::default(), home.clone()).unwrap();
    assert_eq!(arm.dof(), 7);
    let preset = Arm::iiwa14(1.0).unwrap();
    let (mut fa, mut fb) = (Fk::new(arm.chain()), Fk::new(preset.chain()));
    arm.chain().forward(&home, &mut fa);
    preset.chain().forward(&home, &mut fb);
    assert!((fa.frames[arm.tcp_frame()].translation - fb.frames[preset.tcp_frame()].translation).length() < 1e-9);
    assert!(same_rotation(fa.frames[arm.tcp_frame()].rotation, fb.frames[preset.tcp_frame()].rotation));
    // A home outside the limits, or of the wrong length, is refused.
    assert!(Arm::from_urdf(&urdf, "iiwa_link_0", "iiwa_link_ee", 0.06, Gripper::default(), vec![0.0; 6]).is_err());
    assert!(Arm::from_urdf(&urdf, "iiwa_link_0", "iiwa_link_ee", 0.06, Gripper::default(), vec![3.1; 7]).is_err());
}
