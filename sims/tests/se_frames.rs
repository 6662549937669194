//! SE's frames of a manipulation task: the released camera's 3×84×84 bytes, a function of the
//! state vector alone, and they see an object move.

use curio::nn::ImageSource;
use curio_sims::manip::Profile;
use curio_sims::render::{SE_SIDE, SeFrames};
use curio_sims::{TaskOptions, task_spec};

#[test]
fn three_stack_frames_follow_the_state() {
    let task = task_spec("three-stack", &TaskOptions::profile(Profile::Paper)).unwrap();
    let mut frames = SeFrames::new(&task).unwrap();
    assert_eq!(frames.shape(), [3, SE_SIDE, SE_SIDE]);
    let row = task.row_len();
    let mut obs = vec![0.0f32; task.obs_dim()];
    for (k, b) in task.objects.iter().chain(&task.observed).enumerate() {
        task.orientation.write(&task.scene.bodies[b.index()].pose, &mut obs[k * row..(k + 1) * row]);
    }
    let n = 3 * SE_SIDE * SE_SIDE;
    let (mut a, mut b, mut c) = (vec![0u8; n], vec![0u8; n], vec![0u8; n]);
    frames.render(&obs, &mut a);
    frames.render(&obs, &mut b);
    assert_eq!(a, b, "same state, same frame");
    assert!(a.iter().any(|&v| v != a[0]), "a frame of the scene is not one flat colour");
    // The first object 20 cm along +x: the frame changes.
    obs[0] += 0.2;
    frames.render(&obs, &mut c);
    // At 3 m and 60° a pixel spans ~4 cm, so a small cube covers only a few pixels.
    let changed = a.iter().zip(&c).filter(|(p, q)| p != q).count();
    eprintln!("moving the first object 20 cm changed {changed} of {n} frame values");
    assert!(changed > 0, "moving an object did not change the frame");
}
