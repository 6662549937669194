//! Which description of a task to follow: the paper's or the released code's.

use serde::{Deserialize, Serialize};

/// Which description of a task to follow where the released code and the paper differ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TaskProfile {
    /// What the paper describes (the default).
    #[default]
    Paper,
    /// What the released Python code does.
    Reference,
}

impl From<curio::Profile> for TaskProfile {
    fn from(p: curio::Profile) -> Self {
        match p {
            curio::Profile::Paper => TaskProfile::Paper,
            curio::Profile::Reference => TaskProfile::Reference,
        }
    }
}

impl From<TaskProfile> for curio::Profile {
    fn from(p: TaskProfile) -> Self {
        match p {
            TaskProfile::Paper => curio::Profile::Paper,
            TaskProfile::Reference => curio::Profile::Reference,
        }
    }
}
