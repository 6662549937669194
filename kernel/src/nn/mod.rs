//! The neural engine: small fused MLPs on faer, Adam, and the learned parts of CSP — curiosity
//! modules (RND with a permutation or random-MLP target, forward dynamics) and actor-critic
//! policies (PPO, A2C) — behind the kernel's [`Curiosity`] and [`Policy`] traits.
//!
//! Everything is f32 on the planner's path; the MLP engine is generic over [`Real`] so the
//! gradient tests can run the same code in f64. Buffers are sized once (`reserve`, or
//! [`MlpWork::new`] from the dimensions) and the per-batch calls (`train`, `score`, `act`,
//! `feedback`) do not allocate afterwards.
//!
//! | CLI name | type | what |
//! |---|---|---|
//! | `rnd` | [`WorldModel::rnd`] | predictor vs a fixed permutation of the masked state (released code) |
//! | `rnd-mlp` | [`WorldModel::rnd_mlp`] | predictor vs a fixed random MLP (Burda et al.'s RND) |
//! | `fd` | [`WorldModel::fd`] | parent (paper) or prestate (reference) ⊕ raw action → child (masked dims) |
//! | (`se`) | [`StateEstimation`] | rendered child frame → child state (masked dims), conv 8/4-4/2-3/1, FC 128-128 |
//! | `none` | [`crate::NoCuriosity`] | uniform random scores (kernel) |
//! | `ppo`, `a2c` | [`ActorCriticPolicy`] | Gaussian actor + critic, 64-64 tanh |
//! | `random` | [`crate::RandomPolicy`] | uniform raw actions (kernel) |
//! | (`her`) | [`Ddpg`] | deterministic tanh actor + Q critic with targets, for [`crate::baselines::Her`] |
//!
//! The paper's third curiosity variant, SE (state estimation from an 84×84 frame through a CNN),
//! is [`StateEstimation`]: the conv stack of [`conv`] (im2col + the GEMM kernels below) and an
//! [`ImageSource`] the module owns, which draws each sample's frame from its observation (the
//! manipulation worlds' is `curio_sims::render::SeFrames`). It needs that source, so it is not
//! in [`curiosity_by_name`]; see [`se`] for why frames do not travel in `Samples`.
//!
//! Paper-profile curiosity schedule: the appendix's lr 5e-5 with one pass (or even 8) over the
//! 1024 most recent samples almost never brings the RND loss under the gate, so every insertion
//! waited for a full buffer; [`WorldConfig::paper`] keeps the appendix's network and takes the
//! released code's lr 3e-4 × 30 passes. The sweeps behind that are in `docs/search-efficiency.md`.
//!
//! ## Speed
//!
//! `cargo bench -p curio-bench --bench nn -- --warm-up-time 1 --measurement-time 3`, 1 thread,
//! 2-core AVX-512 (Sapphire-Rapids-class) KVM shared with other builds, 2026-12-13; ±30 % between
//! runs. "Before" = faer for every product of more than one row, separate bias/activation passes.
//!
//! | bench | before | now | torch eager, same run |
//! |---|---|---|---|
//! | `rnd/update_1024_d30` (8 Adam steps of 128) | 0.83 ms | 0.61–0.67 ms | 6.58 ms |
//! | `rnd/score_b128_d30` | 41.6 µs | 30.0–30.6 µs | 131 µs (FLOP floor 14 µs at 150 GFLOP/s) |
//! | `ppo/update_1024x4_d30` (32 steps of 128) | — (≈7 ms inside the rollout) | 5.15–5.93 ms | 76 ms |
//! | `ppo/rollout_1024_with_update_d30` | 11.3 ms (7.3 ms in a quieter run) | 6.1–7.0 ms | |
//! | `ppo/act_b1_d30` | 2.4 µs (1.78 µs in a quieter run) | 1.29–1.30 µs | 167 µs |
//! | `ppo/act_b128_d30` | 258 µs (noisy run) | 118–136 µs | 436 µs |
//!
//! (torch: the team's PyTorch benchmark of the same networks, `--threads 1`, right after the curio
//! run; the ranges are separate runs on a host whose speed drifted ±20 % within the hour.)
//!
//! After the change the products take 65–80 % of every figure (perf), and they run near what the
//! machine gives: `128 × 64 · 64 × 64` in ~10 µs (~105 GFLOP/s, level with faer) while a
//! register-only AVX-512 FMA loop reached 113–116 GFLOP/s during the same session (the anchors'
//! 210 GFLOP/s was a quieter machine). The inner loop is clean — 24 FMAs, 4 loads and 6
//! broadcasts per step, no spills. So the remaining room is work, not kernel speed: input gathering
//! and normalisation, Adam, the tanh epilogues, PPO's Gaussian terms (the masked MSE became one
//! contiguous pass over output-layout targets, `loss::LossMask`). The
//! 10 µs scoring target needs ~200 GFLOP/s on 2.03 MFLOP and is not reached (floor at the
//! session's peak ≈ 18 µs). Known weak spot: a single-column forward product (the critic head,
//! `128 × 64 · 64 × 1`) uses 1 of 16 lanes, 2.6 µs by hand against faer's 0.7 µs; its weight
//! gradient is computed transposed (0.24 µs).

pub mod act;
pub mod adam;
pub mod conv;
pub mod ddpg;
pub mod gaussian;
pub mod gemm;
pub mod io;
pub mod loss;
mod micro;
pub mod mlp;
pub mod norm;
pub mod ppo;
pub mod real;
pub mod se;
pub mod simd;
mod tanh;
pub mod world;

pub use act::Activation;
pub use adam::{Adam, AdamConfig};
pub use conv::{ConvNet, ConvNetConfig, ConvShape, ConvSpec, ConvWork, Layout};
pub use ddpg::Ddpg;
pub use gemm::Backend;
pub use mlp::{Init, Mlp, MlpConfig, MlpWork};
pub use norm::RunningNorm;
pub use ppo::{ActorCritic, ActorCriticPolicy, Algo, LossConfig, PolicyConfig, UpdateStats};
pub use real::Real;
pub use se::{ImageSource, SE_THRESHOLD, SeConfig, StateEstimation};
pub use tanh::fast_tanh;
pub use world::{DynamicsInput, FD_THRESHOLD, Inputs, PAPER_EPOCHS, RND_THRESHOLD, Target, WorldConfig, WorldModel};

use crate::curiosity::{Curiosity, NoCuriosity};
use crate::error::Error;
use crate::planner::Profile;
use crate::policy::{Policy, RandomPolicy};
use crate::sim::SimSpec;
use std::path::Path;

/// File name of the curiosity weights inside a `--save-nets`/`--load-nets` directory.
pub const CURIOSITY_FILE: &str = "curiosity.safetensors";
/// File name of the policy weights inside a `--save-nets`/`--load-nets` directory.
pub const POLICY_FILE: &str = "policy.safetensors";

/// Saving and loading a module's networks (safetensors). Modules without networks (`none`,
/// `random`) write nothing and load nothing.
pub trait Nets {
    /// Writes the networks (and normaliser statistics, RND permutation) to `path`.
    fn save(&self, path: &Path) -> Result<(), Error>;
    /// Replaces the networks with those in `path`; on any mismatch returns [`Error::Weights`] and
    /// leaves the module unchanged. Optimiser state is reset.
    fn load(&mut self, path: &Path) -> Result<(), Error>;
    /// Whether there is anything to save.
    fn has_nets(&self) -> bool {
        true
    }
}

/// A curiosity module whose networks can be saved and loaded.
pub trait CuriosityNets: Curiosity + Nets {}
impl<T: Curiosity + Nets> CuriosityNets for T {}

/// A policy whose networks can be saved and loaded.
pub trait PolicyNets: Policy + Nets {}
impl<T: Policy + Nets> PolicyNets for T {}

impl Nets for NoCuriosity {
    fn save(&self, _path: &Path) -> Result<(), Error> {
        Ok(())
    }
    fn load(&mut self, _path: &Path) -> Result<(), Error> {
        Ok(())
    }
    fn has_nets(&self) -> bool {
        false
    }
}

impl Nets for RandomPolicy {
    fn save(&self, _path: &Path) -> Result<(), Error> {
        Ok(())
    }
    fn load(&mut self, _path: &Path) -> Result<(), Error> {
        Ok(())
    }
    fn has_nets(&self) -> bool {
        false
    }
}

/// Valid `--curiosity` names.
pub const CURIOSITY_NAMES: [&str; 5] = ["rnd", "rnd-mlp", "fd", "se", "none"];
/// Valid `--policy` names.
pub const POLICY_NAMES: [&str; 3] = ["ppo", "a2c", "random"];

/// The curiosity module called `name` for `spec`, as `profile` configures it, with initial
/// weights drawn from `seed`.
pub fn curiosity_by_name(name: &str, spec: &SimSpec, profile: Profile, seed: u64) -> Result<Box<dyn CuriosityNets>, Error> {
    let cfg = |t: f32| match profile {
        Profile::Paper => WorldConfig::paper(t),
        Profile::Reference => WorldConfig::reference(t),
    };
    Ok(match name {
        "rnd" => Box::new(WorldModel::rnd(spec, cfg(RND_THRESHOLD), seed)?),
        "rnd-mlp" => Box::new(WorldModel::rnd_mlp(spec, cfg(RND_THRESHOLD), seed)?),
        "fd" => Box::new(WorldModel::fd(spec, cfg(FD_THRESHOLD), seed)?),
        "none" => Box::new(NoCuriosity),
        "se" => {
            return Err(Error::InvalidConfig(
                "the se curiosity reads rendered frames: build it with nn::state_estimation and an image source".into(),
            ));
        }
        other => {
            return Err(Error::InvalidConfig(format!("unknown curiosity {other:?}; valid: {}", CURIOSITY_NAMES.join(", "))));
        }
    })
}

/// The SE curiosity module for `spec` reading frames from `frames`, with initial weights drawn
/// from `seed`: [`SeConfig::paper`] in both profiles (the released code's SE schedule is not
/// one this port follows).
pub fn state_estimation(spec: &SimSpec, frames: Box<dyn ImageSource>, seed: u64) -> Result<Box<dyn CuriosityNets>, Error> {
    Ok(Box::new(StateEstimation::new(spec, SeConfig::paper(SE_THRESHOLD), frames, seed)?))
}

/// The policy called `name` for `spec` (see [`curiosity_by_name`] for the arguments).
pub fn policy_by_name(name: &str, spec: &SimSpec, profile: Profile, seed: u64) -> Result<Box<dyn PolicyNets>, Error> {
    let cfg = |a: Algo| match profile {
        Profile::Paper => PolicyConfig::paper(a),
        Profile::Reference => PolicyConfig::reference(a),
    };
    Ok(match name {
        "ppo" => Box::new(ActorCriticPolicy::new(spec, cfg(Algo::Ppo), seed)?),
        "a2c" => Box::new(ActorCriticPolicy::new(spec, cfg(Algo::A2c), seed)?),
        "random" => Box::new(RandomPolicy::new()),
        other => return Err(Error::InvalidConfig(format!("unknown policy {other:?}; valid: {}", POLICY_NAMES.join(", ")))),
    })
}

impl Nets for Box<dyn CuriosityNets> {
    fn save(&self, path: &Path) -> Result<(), Error> {
        (**self).save(path)
    }
    fn load(&mut self, path: &Path) -> Result<(), Error> {
        (**self).load(path)
    }
    fn has_nets(&self) -> bool {
        (**self).has_nets()
    }
}

impl Nets for Box<dyn PolicyNets> {
    fn save(&self, path: &Path) -> Result<(), Error> {
        (**self).save(path)
    }
    fn load(&mut self, path: &Path) -> Result<(), Error> {
        (**self).load(path)
    }
    fn has_nets(&self) -> bool {
        (**self).has_nets()
    }
}
