//! The kernel's error type: bad input and broken contracts, never planning outcomes (an
//! exhausted budget is a [`crate::Status`], an infeasible macro-action an [`crate::Outcome`]).

/// What went wrong, in terms a caller can act on.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// A configuration value is out of its domain.
    #[error("invalid configuration: {0}")]
    InvalidConfig(String),
    /// A buffer or vector has the wrong length.
    #[error("dimension mismatch in {what}: expected {expected}, got {got}")]
    Dimension {
        /// Which input.
        what: &'static str,
        /// The length that was required.
        expected: usize,
        /// The length that was given.
        got: usize,
    },
    /// A value that must be finite is NaN or infinite.
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
    /// The start state cannot be observed (its observation is not finite). A start that is
    /// already a goal is not an error: [`crate::Planner::solve`] returns the empty plan.
    #[error("invalid start state: {0}")]
    InvalidStart(String),
    /// Re-simulating a found plan from the root did not reproduce it: the simulator's expansion
    /// is not a pure function of (state, action, seed).
    #[error("plan replay diverged at step {step}: the simulator is not deterministic")]
    ReplayDiverged {
        /// Index of the first plan step that came out differently.
        step: usize,
    },
    /// A tree has no room for another node: it never grows by itself (growing would allocate on
    /// the search path); [`crate::Tree::reserve`] makes room.
    #[error("the tree is full ({capacity} nodes)")]
    TreeFull {
        /// The nodes it has room for.
        capacity: usize,
    },
    /// A node id that is not in the tree it was used on (from another tree, or made up).
    #[error("node {id} is not in this tree of {nodes} nodes")]
    NoSuchNode {
        /// The id.
        id: u32,
        /// The tree's size.
        nodes: usize,
    },
    /// A tree or plan file is malformed.
    #[error("malformed {what}: {detail}")]
    Malformed {
        /// What was being read.
        what: &'static str,
        /// What is wrong with it.
        detail: String,
    },
    /// Network weights do not fit the network they are loaded into.
    #[error("weights mismatch: {0}")]
    Weights(String),
    /// An I/O failure while reading or writing weights or exports.
    #[error("i/o error: {0}")]
    Io(String),
    /// A checkpoint cannot be written, or the bytes given to restore are not a checkpoint of
    /// this search ([`crate::checkpoint`]).
    #[error(transparent)]
    Checkpoint(#[from] crate::checkpoint::CheckpointError),
}

impl From<std::io::Error> for Error {
    fn from(e: std::io::Error) -> Self {
        Error::Io(e.to_string())
    }
}
