//! The named configurations `curio sweep --algos` accepts: each is a fixed set of `curio plan`
//! options, so a trial log names what ran by one word that means the same in every sweep.

use crate::CliError;
use curio::Profile;

/// A named configuration of `curio plan`: what `--algos` accepts.
#[derive(Debug, Clone, Copy)]
pub struct Algo {
    /// The name `--algos` and the trial log use.
    pub name: &'static str,
    /// `--algo`: the planner (`csp`) or a baseline.
    pub algo: &'static str,
    /// `--profile`.
    pub profile: Profile,
    /// `--curiosity` (`None` for a baseline, which fixes its own).
    pub curiosity: Option<&'static str>,
    /// `--policy` (`None` for a baseline).
    pub policy: Option<&'static str>,
    /// `--alpha` (read by `ppo-rnd` only).
    pub alpha: f32,
    /// `--no-arm`.
    pub no_arm: bool,
    /// One line saying what it is, recorded in each trial's configuration.
    pub summary: &'static str,
}

/// A configuration of the planner itself (`--algo csp`).
const fn csp(
    name: &'static str,
    profile: Profile,
    curiosity: &'static str,
    policy: &'static str,
    no_arm: bool,
    summary: &'static str,
) -> Algo {
    Algo { name, algo: "csp", profile, curiosity: Some(curiosity), policy: Some(policy), alpha: 0.5, no_arm, summary }
}

/// A baseline in the paper profile with the arm, like `csp`.
const fn baseline(name: &'static str, algo: &'static str, alpha: f32, summary: &'static str) -> Algo {
    Algo { name, algo, profile: Profile::Paper, curiosity: None, policy: None, alpha, no_arm: false, summary }
}

/// Every configuration `--algos` names: the planner's and the paper's baselines.
pub const ALGOS: &[Algo] = &[
    csp("csp", Profile::Paper, "rnd", "ppo", false, "the defaults: paper profile, RND, PPO rewarded by novelty, the arm"),
    csp("csp-noac", Profile::Paper, "rnd", "random", false, "paper profile, RND, uniform actions (the paper's CSP-RND No AC)"),
    csp("csp-noarm", Profile::Paper, "rnd", "ppo", true, "the defaults with objects teleported (no arm deciding feasibility)"),
    csp("csp-fd", Profile::Paper, "fd", "ppo", false, "paper profile, forward-dynamics curiosity, PPO"),
    csp("csp-se", Profile::Paper, "se", "ppo", false, "paper profile, state-estimation curiosity on 84x84 frames, PPO (physical tasks)"),
    csp("csp-none", Profile::Paper, "none", "random", false, "paper profile, no curiosity, uniform actions (CSP-No Curiosity)"),
    csp("reference", Profile::Reference, "rnd", "random", true, "the released code: reference profile, RND, uniform actions, teleport"),
    csp(
        "reference-fd",
        Profile::Reference,
        "fd",
        "random",
        true,
        "the released code's CSP-FD (EffectPredictionPlanner): prestate input, uniform actions, teleport",
    ),
    csp("reference-none", Profile::Reference, "none", "random", true, "the released code with no curiosity (RandomSearchPlanner)"),
    baseline("rrt", "rrt", 1.0, "RRT: nearest node to a random configuration, uniformly random macro-action"),
    baseline("ppo", "ppo", 1.0, "vanilla PPO acting in the environment, reset with p = 1e-4"),
    baseline("a2c", "a2c", 1.0, "vanilla A2C acting in the environment, reset with p = 1e-4"),
    baseline("ppo-rnd", "ppo-rnd", 0.5, "PPO rewarded 0.5 * environment + 0.5 * RND novelty (curio plan's default alpha)"),
    baseline("ppo-rnd-0", "ppo-rnd", 0.0, "PPO-RND, alpha 0 (novelty only)"),
    baseline("ppo-rnd-0.1", "ppo-rnd", 0.1, "PPO-RND, alpha 0.1"),
    baseline("ppo-rnd-0.5", "ppo-rnd", 0.5, "PPO-RND, alpha 0.5 (the same runs as ppo-rnd)"),
    baseline("ppo-rnd-0.9", "ppo-rnd", 0.9, "PPO-RND, alpha 0.9"),
    baseline("ppo-rnd-0.99", "ppo-rnd", 0.99, "PPO-RND, alpha 0.99"),
    baseline("ppo-rnd-1", "ppo-rnd", 1.0, "PPO-RND, alpha 1 (vanilla PPO's reward; RND still scores and trains)"),
    baseline("her", "her", 1.0, "DDPG + hindsight replay (future, k = 4) in the task's goal space, -1/0 reward, 50-step episodes"),
];

/// The configuration named `name`, or an error listing the known ones.
pub fn algo(name: &str) -> Result<&'static Algo, CliError> {
    ALGOS.iter().find(|a| a.name == name).ok_or_else(|| {
        CliError::Input(format!("unknown configuration '{name}'; known: {}", ALGOS.iter().map(|a| a.name).collect::<Vec<_>>().join(", ")))
    })
}
