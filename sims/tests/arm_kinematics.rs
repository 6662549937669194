//! Forward kinematics against hand-computed poses, the Jacobian against finite differences, and
//! damped-least-squares IK: round trips within tolerance and limits, failures reported.

use curio::rng::{stream, unit_f64};
use curio_sims::arm::{Chain, Fk, Frame, IkConfig, IkError, IkMode, IkSolver, IkTarget};
use glam::{DQuat, DVec3};

const OFFSETS: [f64; 8] = [0.1575, 0.2025, 0.2045, 0.2155, 0.1845, 0.2155, 0.081, 0.045];

fn flange(chain: &Chain, q: &[f64]) -> Frame {
    let mut fk = Fk::new(chain);
    chain.forward(q, &mut fk);
    *fk.tip()
}

#[test]
fn zero_pose_flange_is_sum_of_offsets_times_scale() {
    for scale in [1.0, 1.2] {
        let chain = Chain::iiwa14(scale).unwrap();
        assert_eq!(chain.dof(), 7);
        let f = flange(&chain, &[0.0; 7]);
        let sum: f64 = OFFSETS.iter().sum();
        assert!((f.translation - DVec3::new(0.0, 0.0, sum * scale)).length() < 1e-12, "{:?}", f.translation);
        assert!(f.rotation.angle_between(DQuat::IDENTITY) < 1e-9);
    }
}

#[test]
fn zero_pose_axes_alternate_z_y_z_minus_y_z_y_z() {
    let chain = Chain::iiwa14(1.0).unwrap();
    let mut fk = Fk::new(&chain);
    chain.forward(&[0.0; 7], &mut fk);
    let want = [DVec3::Z, DVec3::Y, DVec3::Z, -DVec3::Y, DVec3::Z, DVec3::Y, DVec3::Z];
    for (i, ((_, axis), w)) in fk.axes.iter().zip(want).enumerate() {
        assert!((*axis - w).length() < 1e-9, "joint {} axis {axis:?}", i + 1);
    }
    // Joint anchors sit at the cumulative offsets along z.
    let mut z = 0.0;
    for (i, (anchor, _)) in fk.axes.iter().enumerate() {
        z += OFFSETS[i];
        assert!((anchor.z - z).abs() < 1e-12 && anchor.truncate().length() < 1e-12);
    }
}

#[test]
fn quarter_turn_of_joint_2_lays_the_arm_along_x() {
    // Joint 2 turns about +y at the shoulder (z = 0.36 s): everything above it rotates by
    // Ry(90°), which maps +z to +x, so the flange lands at x = (sum of the later offsets) s.
    let s = 1.2;
    let chain = Chain::iiwa14(s).unwrap();
    let q = [0.0, std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, 0.0];
    let f = flange(&chain, &q);
    let above: f64 = OFFSETS[2..].iter().sum();
    let want = DVec3::new(above * s, 0.0, (OFFSETS[0] + OFFSETS[1]) * s);
    assert!((f.translation - want).length() < 1e-12, "{:?} vs {want:?}", f.translation);
    assert!((f.rotation * DVec3::Z - DVec3::X).length() < 1e-9);
    // Joint 1 by 90° then turns that onto +y.
    let q = [std::f64::consts::FRAC_PI_2, std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, 0.0];
    let f = flange(&chain, &q);
    assert!((f.translation - DVec3::new(0.0, above * s, want.z)).length() < 1e-12);
}

#[test]
fn jacobian_matches_finite_differences() {
    let chain = Chain::iiwa14(1.2).unwrap();
    let mut fk = Fk::new(&chain);
    let q = [0.3, -0.4, 0.7, -1.2, 0.2, 0.9, -0.5];
    chain.forward(&q, &mut fk);
    let tip = *fk.tip();
    let mut jac = vec![[0.0; 6]; 7];
    chain.jacobian(&fk, tip.translation, &mut jac);
    let h = 1e-6;
    for i in 0..7 {
        let mut qp = q;
        qp[i] += h;
        let fp = flange(&chain, &qp);
        let dp = (fp.translation - tip.translation) / h;
        let dr = (fp.rotation * tip.rotation.conjugate()).to_scaled_axis() / h;
        let col = jac[i];
        assert!((dp - DVec3::new(col[0], col[1], col[2])).length() < 1e-5, "joint {i} linear");
        assert!((dr - DVec3::new(col[3], col[4], col[5])).length() < 1e-5, "joint {i} angular");
    }
}

fn random_q(chain: &Chain, rng: &mut curio::PlanRng) -> Vec<f64> {
    chain.lower().zip(chain.upper()).map(|(l, u)| l + (u - l) * unit_f64(rng)).collect()
}

#[test]
fn ik_round_trips_random_reachable_targets() {
    let chain = Chain::iiwa14(1.2).unwrap();
    let mut ik = IkSolver::new(&chain);
    let cfg = IkConfig { restarts: 20, max_iterations: 100, ..IkConfig::default() };
    let mut rng = stream(42, 0);
    let home = [0.0, -0.2, 0.0, -1.9, 0.0, 1.44, 0.0];
    let (lower, upper): (Vec<f64>, Vec<f64>) = (chain.lower().collect(), chain.upper().collect());
    let mut solved = 0;
    let trials = 40;
    for _ in 0..trials {
        let q = random_q(&chain, &mut rng);
        let target = flange(&chain, &q);
        if let Ok(sol) = ik.solve(&chain, &IkTarget::tip(target), &home, &mut rng, &cfg) {
            let sol = sol.to_vec();
            for ((v, l), u) in sol.iter().zip(&lower).zip(&upper) {
                assert!(v >= l && v <= u, "solution outside the joint limits");
            }
            let got = flange(&chain, &sol);
            assert!((got.translation - target.translation).length() <= 1e-4);
            assert!(got.rotation.angle_between(target.rotation) <= 1e-3);
            solved += 1;
        }
    }
    // Random restarts make DLS succeed on (almost) every reachable target; a rare miss near a
    // joint-limit corner is allowed, a systematic failure is not.
    assert!(solved >= trials - 2, "solved {solved} of {trials}");
}

#[test]
fn ik_position_mode_ignores_orientation() {
    let chain = Chain::iiwa14(1.2).unwrap();
    let mut ik = IkSolver::new(&chain);
    let target = Frame::new(DVec3::new(0.5, 0.2, 0.3), DQuat::from_rotation_x(1.0));
    let q = ik
        .solve(
            &chain,
            &IkTarget { pose: target, frame: usize::MAX, mode: IkMode::Position },
            &[0.0; 7],
            &mut stream(1, 0),
            &IkConfig::default(),
        )
        .unwrap()
        .to_vec();
    assert!((flange(&chain, &q).translation - target.translation).length() <= 1e-4);
}

#[test]
fn ik_reports_unreachable_targets_and_bad_input() {
    let chain = Chain::iiwa14(1.2).unwrap();
    let mut ik = IkSolver::new(&chain);
    let cfg = IkConfig::default();
    let mut rng = stream(3, 0);
    let far = Frame::new(DVec3::new(3.0, 0.0, 0.5), DQuat::IDENTITY);
    match ik.solve(&chain, &IkTarget::tip(far), &[0.0; 7], &mut rng, &cfg) {
        Err(IkError::NoSolution { position_error, .. }) => assert!(position_error > 1.0),
        other => panic!("3 m away should be unreachable: {other:?}"),
    }
    let nan = Frame::new(DVec3::new(f64::NAN, 0.0, 0.5), DQuat::IDENTITY);
    assert!(matches!(ik.solve(&chain, &IkTarget::tip(nan), &[0.0; 7], &mut rng, &cfg), Err(IkError::InvalidInput(_))));
    assert!(matches!(ik.solve(&chain, &IkTarget::tip(far), &[0.0; 6], &mut rng, &cfg), Err(IkError::InvalidInput(_))));
}

#[test]
fn ik_is_deterministic_in_its_rng() {
    let chain = Chain::iiwa14(1.2).unwrap();
    let target = flange(&chain, &[1.0, 0.8, -0.5, -1.0, 0.4, 0.3, 1.0]);
    let cfg = IkConfig::default();
    let mut a = IkSolver::new(&chain);
    let mut b = IkSolver::new(&chain);
    let qa = a.solve(&chain, &IkTarget::tip(target), &[0.0; 7], &mut stream(9, 0), &cfg).unwrap().to_vec();
    let qb = b.solve(&chain, &IkTarget::tip(target), &[0.0; 7], &mut stream(9, 0), &cfg).unwrap().to_vec();
    assert_eq!(qa, qb);
}
