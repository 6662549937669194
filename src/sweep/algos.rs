//! The named configurations `curio sweep --algos` accepts: each is a fixed set of `curio plan`
//! options, so a trial log names what ran by one word that means the same in every sweep.

use crate::CliError;
use curio::Profile;

/// A named configuration of `curio plan`: what `--algos` accepts.
#[derive(Debug, Clone, Copy)]
pub struct Algo {
    /// The name `--algos` and the trial log use.
    pub name: &'static str,
    /// `--profile`.
    pub profile: Profile,
    /// `--curiosity`.
    pub curiosity: &'static str,
    /// `--policy`.
    pub policy: &'static str,
    /// `--no-arm`.
    pub no_arm: bool,
    /// One line saying what it is, recorded in each trial's configuration.
    pub summary: &'static str,
}

/// Every configuration `--algos` names. The experiments add the baselines here.
pub const ALGOS: &[Algo] = &[
    Algo {
        name: "csp",
        profile: Profile::Paper,
        curiosity: "rnd",
        policy: "ppo",
        no_arm: false,
        summary: "the defaults: paper profile, RND, PPO rewarded by novelty, the arm",
    },
    Algo {
        name: "csp-noac",
        profile: Profile::Paper,
        curiosity: "rnd",
        policy: "random",
        no_arm: false,
        summary: "paper profile, RND, uniform actions (the paper's CSP-RND No AC)",
    },
    Algo {
        name: "csp-noarm",
        profile: Profile::Paper,
        curiosity: "rnd",
        policy: "ppo",
        no_arm: true,
        summary: "the defaults with objects teleported (no arm deciding feasibility)",
    },
    Algo {
        name: "csp-fd",
        profile: Profile::Paper,
        curiosity: "fd",
        policy: "ppo",
        no_arm: false,
        summary: "paper profile, forward-dynamics curiosity, PPO",
    },
    Algo {
        name: "csp-none",
        profile: Profile::Paper,
        curiosity: "none",
        policy: "random",
        no_arm: false,
        summary: "paper profile, no curiosity, uniform actions (CSP-No Curiosity)",
    },
    Algo {
        name: "reference",
        profile: Profile::Reference,
        curiosity: "rnd",
        policy: "random",
        no_arm: true,
        summary: "the released code: reference profile, RND, uniform actions, teleport",
    },
    Algo {
        name: "reference-none",
        profile: Profile::Reference,
        curiosity: "none",
        policy: "random",
        no_arm: true,
        summary: "the released code with no curiosity (RandomSearchPlanner)",
    },
];

/// The configuration named `name`, or an error listing the known ones.
pub fn algo(name: &str) -> Result<&'static Algo, CliError> {
    ALGOS.iter().find(|a| a.name == name).ok_or_else(|| {
        CliError::Input(format!("unknown configuration '{name}'; known: {}", ALGOS.iter().map(|a| a.name).collect::<Vec<_>>().join(", ")))
    })
}
