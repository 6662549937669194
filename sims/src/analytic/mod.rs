//! Worlds with closed-form dynamics that run millions of samples a second: the kernel's test bed
//! and benchmark, with the same codec and state layout as the physical tasks.

mod blocks;
mod simple_2d;

pub use blocks::{BlockPose, Blocks, BlocksAction, BlocksState};
pub use simple_2d::{Move, Simple2d};

/// The released codec's modulo wrap of a raw value into `[min, max)`, shared with the physical tasks.
pub use crate::manip::reparameterize;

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
    fn analytic_states_encode_bit_for_bit_and_bad_bytes_are_errors() {
        use curio::StateCodec;
        let b = Blocks::new(3).unwrap();
        let s = b.start_state(7);
        let mut bytes = Vec::new();
        b.encode_state(&s, &mut bytes).unwrap();
        assert_eq!(b.decode_state(&bytes).unwrap(), s);
        for cut in 0..bytes.len() {
            assert!(b.decode_state(&bytes[..cut]).is_err());
        }
        bytes[13] = 9; // block 0 on a block that does not exist
        assert!(b.decode_state(&bytes).is_err());
        let p = [0.25f32, -0.0];
        let mut bytes = Vec::new();
        Simple2d.encode_state(&p, &mut bytes).unwrap();
        let q = Simple2d.decode_state(&bytes).unwrap();
        assert_eq!(q.map(f32::to_bits), p.map(f32::to_bits));
        assert!(Simple2d.decode_state(&bytes[..7]).is_err());
    }

    #[test]
    fn argmax_rejects_non_finite() {
        assert_eq!(argmax(&[0.1, 0.5, 0.5]), Some(1));
        assert_eq!(argmax(&[0.1, f32::NAN]), None);
        assert_eq!(argmax(&[]), None);
    }
}
