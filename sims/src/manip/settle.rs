//! Settling: running the world until it is at rest after a macro-action, under the paper's
//! rest rule or the released code's state-change rule.

use super::ManipSim;
use super::expander::Expander;
use super::sim::{sane, sane_velocity};
use crate::physics::{Physics, StepParams};
use curio::Infeasible;
use serde::{Deserialize, Serialize};

/// When settling stops.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum SettleRule {
    /// The released rule: step `chunk` steps at a time and stop when the L2 change of the state
    /// vector between chunks is below `tolerance`, or after `max_chunks` chunks.
    StateChange {
        /// Steps per chunk (5).
        chunk: u32,
        /// L2 tolerance on the state vector change (1e-4).
        tolerance: f32,
        /// Chunk cap (1002, i.e. 5010 steps).
        max_chunks: u32,
    },
    /// Stop when every dynamic body has moved slower than the thresholds for `window`
    /// consecutive steps (settle-costs.md rule B), or after `max_steps`.
    Rest {
        /// Linear speed threshold, m/s.
        linear: f32,
        /// Angular speed threshold, rad/s.
        angular: f32,
        /// Consecutive resting steps required.
        window: u32,
        /// Step cap.
        max_steps: u32,
    },
}

/// A settle rule with the integration settings it runs at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settle {
    /// The stopping rule.
    pub rule: SettleRule,
    /// Step size and solver iterations.
    pub params: StepParams,
}

impl Settle {
    /// The released rule at pybullet's 240 Hz: 5-step chunks, 1e-4, at most 5010 steps.
    pub const REFERENCE: Settle =
        Settle { rule: SettleRule::StateChange { chunk: 5, tolerance: 1e-4, max_chunks: 1002 }, params: StepParams::BULLET };

    /// The fast default: every body at rest (|v| < 1e-3 m/s, |ω| < 1e-2 rad/s) for 10
    /// consecutive steps at 60 Hz, capped at the same 20.9 s of simulated time as the released
    /// rule. settle-costs.md measured this at ~35 steps per 3-Stack sample with stacks intact.
    pub const FAST: Settle = Settle {
        rule: SettleRule::Rest { linear: 1e-3, angular: 1e-2, window: 10, max_steps: 1254 },
        params: StepParams { dt: 1.0 / 60.0, solver_iterations: 4 },
    };

    /// The cap in steps.
    pub fn max_steps(&self) -> u32 {
        match self.rule {
            SettleRule::StateChange { chunk, max_chunks, .. } => chunk * max_chunks,
            SettleRule::Rest { max_steps, .. } => max_steps,
        }
    }
}

impl<P: Physics, E: Expander> ManipSim<P, E> {
    /// Whether every dynamic body is inside the world and moving at a physical speed: a runaway
    /// speed is a blow-up even before it carries the body out.
    pub(super) fn world_sane(&self) -> bool {
        self.dynamic.iter().all(|&b| sane(&self.world.pose(b)) && sane_velocity(&self.world.velocity(b)))
    }

    /// Steps until the settle rule fires; `Err` on a blow-up. Returns the step count.
    pub(super) fn settle(&mut self) -> Result<u32, Infeasible> {
        self.settle_with(&mut |_| {}, 0, 0)
    }

    pub(super) fn settle_with(&mut self, monitor: &mut dyn FnMut(&P), links: u64, untied: u32) -> Result<u32, Infeasible> {
        let mut steps = 0u32;
        match self.task.settle.rule {
            SettleRule::StateChange { chunk, tolerance, max_chunks } => {
                self.write_obs(links, untied);
                self.prev.copy_from_slice(&self.obs);
                for _ in 0..max_chunks {
                    for _ in 0..chunk {
                        self.world.step();
                        monitor(&self.world);
                    }
                    steps += chunk;
                    if !self.world_sane() {
                        return Err(Infeasible::PhysicsBlowUp);
                    }
                    self.write_obs(links, untied);
                    let d2: f32 = self.obs.iter().zip(&self.prev).map(|(a, b)| (a - b) * (a - b)).sum();
                    if d2.sqrt() < tolerance {
                        break;
                    }
                    std::mem::swap(&mut self.obs, &mut self.prev);
                }
            }
            SettleRule::Rest { linear, angular, window, max_steps } => {
                let mut calm = 0;
                while steps < max_steps {
                    self.world.step();
                    monitor(&self.world);
                    steps += 1;
                    let still = self.dynamic.iter().all(|&b| {
                        let v = self.world.velocity(b);
                        v.linear.length_squared() < linear * linear && v.angular.length_squared() < angular * angular
                    });
                    calm = if still { calm + 1 } else { 0 };
                    if calm >= window {
                        break;
                    }
                    if steps.is_multiple_of(32) && !self.world_sane() {
                        return Err(Infeasible::PhysicsBlowUp);
                    }
                }
                if !self.world_sane() {
                    return Err(Infeasible::PhysicsBlowUp);
                }
            }
        }
        Ok(steps)
    }
}
