//! Seeded randomness: every random choice in curio draws from a [`PlanRng`] that the caller
//! passes in, so the same seed gives the same tree and plan bit for bit.

use rand::{Rng, SeedableRng};

/// The generator curio's traits take. PCG-64 (MCG variant): small state, fast, and its output is
/// fixed by `rand_pcg`'s stability promise, so a seed means the same stream on every build.
pub type PlanRng = rand_pcg::Pcg64Mcg;

/// A sub-seed for stream `stream` of master seed `seed` (SplitMix64 finaliser of both). Used to
/// give each module its own stream so that adding draws in one module never shifts another's.
pub fn derive_seed(seed: u64, stream: u64) -> u64 {
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15).rotate_left(17);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A generator for stream `stream` of master seed `seed`.
pub fn stream(seed: u64, stream: u64) -> PlanRng {
    PlanRng::seed_from_u64(derive_seed(seed, stream))
}

/// Uniform in `[0, 1)` with 24 random bits (every value exactly representable).
#[inline]
pub fn unit_f32(rng: &mut PlanRng) -> f32 {
    (rng.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// Uniform in `[0, 1)` with 53 random bits.
#[inline]
pub fn unit_f64(rng: &mut PlanRng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Uniform in `[lo, hi)`.
#[inline]
pub fn uniform_f32(rng: &mut PlanRng, lo: f32, hi: f32) -> f32 {
    lo + (hi - lo) * unit_f32(rng)
}

/// Uniform in `0..n` (`n > 0`), by Lemire's multiply-shift; the bias is below 2^-32 for the
/// sizes curio uses and the result depends only on the stream.
#[inline]
pub fn below(rng: &mut PlanRng, n: usize) -> usize {
    debug_assert!(n > 0);
    ((rng.next_u64() as u128 * n as u128) >> 64) as usize
}

/// A standard normal sample (Box–Muller; both uniforms drawn every call so streams stay aligned).
#[inline]
pub fn normal_f32(rng: &mut PlanRng) -> f32 {
    let u1 = 1.0 - unit_f64(rng); // (0, 1]
    let u2 = unit_f64(rng);
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_and_repeat() {
        assert_ne!(derive_seed(1, 0), derive_seed(1, 1));
        assert_ne!(derive_seed(1, 0), derive_seed(2, 0));
        let mut a = stream(5, 3);
        let mut b = stream(5, 3);
        for _ in 0..100 {
            assert_eq!(a.next_u64(), b.next_u64());
        }
    }

    #[test]
    fn uniforms_stay_in_range() {
        let mut r = stream(9, 0);
        for _ in 0..10_000 {
            let u = unit_f32(&mut r);
            assert!((0.0..1.0).contains(&u));
            let k = below(&mut r, 7);
            assert!(k < 7);
            assert!(normal_f32(&mut r).is_finite());
        }
    }
}
