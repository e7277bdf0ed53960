//! How to read a demonstration recording (the config's `demo` section): which joint columns to
//! take and where the release shows. Read by `demo.rs`; composed into `Config`.
use anyhow::{Result, bail};
use serde::{Deserialize, Serialize};

/// How to read a recording: which joint columns and where the release shows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DemoFormat {
    pub joints: JointSource,
    pub release: ReleaseSource,
}

impl Default for DemoFormat {
    fn default() -> Self {
        Self { joints: JointSource::ActualQ, release: ReleaseSource::Column { column: "gripper".into(), closed_when_high: true } }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum JointSource {
    /// The measured joint angles (`actual_q_0..5`).
    ActualQ,
    /// The controller's setpoints (`target_q_0..5`).
    TargetQ,
}

impl JointSource {
    pub(super) fn prefix(self) -> &'static str {
        match self {
            JointSource::ActualQ => "actual_q",
            JointSource::TargetQ => "target_q",
        }
    }
}

/// Where the release shows in the recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "source", deny_unknown_fields)]
pub enum ReleaseSource {
    /// A column whose value is above 0.5 while the gripper holds (`closed_when_high`, else below).
    Column { column: String, closed_when_high: bool },
    /// Bit `bit` of an integer column (e.g. `actual_digital_output_bits`, or the tool outputs),
    /// set while the gripper holds (`closed_when_high`, else cleared).
    Bit { column: String, bit: u32, closed_when_high: bool },
    /// Known from notes: the gripper opened this many seconds after the first sample.
    Time { seconds: f64 },
}

impl ReleaseSource {
    pub(super) fn column(&self) -> Option<&str> {
        match self {
            ReleaseSource::Column { column, .. } | ReleaseSource::Bit { column, .. } => Some(column),
            ReleaseSource::Time { .. } => None,
        }
    }

    pub fn describe(&self) -> String {
        match self {
            ReleaseSource::Column { column, closed_when_high } => format!("column '{column}' ({} while holding)", if *closed_when_high { "high" } else { "low" }),
            ReleaseSource::Bit { column, bit, closed_when_high } => format!("bit {bit} of '{column}' ({} while holding)", if *closed_when_high { "set" } else { "clear" }),
            ReleaseSource::Time { seconds } => format!("given: {seconds} s after the first sample"),
        }
    }

    pub fn validate(&self) -> Result<()> {
        match self {
            ReleaseSource::Bit { bit, .. } if *bit > 63 => bail!("demo.release.bit {bit} is out of range (0..=63)"),
            ReleaseSource::Time { seconds } if !(seconds.is_finite() && *seconds > 0.0) => bail!("demo.release.seconds must be a positive time, got {seconds}"),
            ReleaseSource::Column { column, .. } | ReleaseSource::Bit { column, .. } if column.trim().is_empty() => bail!("demo.release.column is empty"),
            _ => Ok(()),
        }
    }
}
