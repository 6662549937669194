//! Arbitrary raw actions (any f32 bit patterns, NaN and infinities included) never panic the
//! analytic block world: they decode to a macro-action or are rejected.
#![no_main]

use curio::{Outcome, Simulator};
use curio_sims::analytic::Blocks;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut w = Blocks::new(5).unwrap();
    let mut s = w.start_state(data.len() as u64);
    for chunk in data.chunks(9 * 4) {
        let raw: Vec<f32> = chunk
            .chunks(4)
            .map(|b| f32::from_le_bytes([b[0], *b.get(1).unwrap_or(&0), *b.get(2).unwrap_or(&0), *b.get(3).unwrap_or(&0)]))
            .collect();
        if let Some(m) = w.decode(&s, &raw) {
            if let Outcome::Child(c) = w.expand(&s, &m, 0) {
                let mut obs = [0.0; 30];
                w.observe(&c, &mut obs);
                assert!(obs.iter().all(|v| v.is_finite()));
                s = c;
            }
        }
    }
});
