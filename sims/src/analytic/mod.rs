//! Worlds with closed-form dynamics that run millions of samples a second: the kernel's test bed
//! and benchmark, with the same codec and state layout as the physical tasks.

mod blocks;
mod simple_2d;

pub use blocks::{BlockPose, Blocks, BlocksAction, BlocksState};
pub use simple_2d::{Move, Simple2d};

/// Maps a raw action value onto `[min, max)` the way the released code does
/// (`frac((x + 1) / 2) · (max − min) + min`): a modulo wrap, so every finite real is valid and
/// `x = 1` lands on `min`.
#[inline]
pub fn reparameterize(x: f32, min: f32, max: f32) -> f32 {
    let u = (x + 1.0) * 0.5;
    let f = u - u.floor();
    // `f` can round up to exactly 1 for tiny negative `u`; fold it back so the range stays half-open.
    let f = if f >= 1.0 { 0.0 } else { f };
    min + f * (max - min)
}

/// Index of the largest value (the first on ties); `None` when any value is not finite.
#[inline]
pub fn argmax(v: &[f32]) -> Option<usize> {
    let mut best = 0;
    for (i, x) in v.iter().enumerate() {
        if !x.is_finite() {
            return None;
        }
        if *x > v[best] {
            best = i;
        }
    }
    (!v.is_empty()).then_some(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reparameterize_wraps_like_the_released_code() {
        assert_eq!(reparameterize(-1.0, 0.45, 0.65), 0.45);
        assert_eq!(reparameterize(1.0, 0.45, 0.65), 0.45);
        assert!((reparameterize(0.0, 0.0, 1.0) - 0.5).abs() < 1e-7);
        for x in [-7.3f32, -1e-9, 3.999, 1e6, -1e-30] {
            let v = reparameterize(x, -1.0, 2.0);
            assert!((-1.0..2.0).contains(&v), "{x} -> {v}");
        }
    }

    #[test]
    fn argmax_rejects_non_finite() {
        assert_eq!(argmax(&[0.1, 0.5, 0.5]), Some(1));
        assert_eq!(argmax(&[0.1, f32::NAN]), None);
        assert_eq!(argmax(&[]), None);
    }
}
