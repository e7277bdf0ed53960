//! The throwable objects and what the task needs to know of each.
use anyhow::{Result, bail};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectKind {
    Milk,
    Banana,
    CokeCan,
    Sneaker,
}

impl ObjectKind {
    pub const ALL: [ObjectKind; 4] = [ObjectKind::Milk, ObjectKind::Banana, ObjectKind::CokeCan, ObjectKind::Sneaker];

    pub fn name(self) -> &'static str {
        match self {
            ObjectKind::Milk => "milk",
            ObjectKind::Banana => "banana",
            ObjectKind::CokeCan => "coke_can",
            ObjectKind::Sneaker => "sneaker",
        }
    }

    pub fn index(self) -> usize {
        Self::ALL.iter().position(|&o| o == self).unwrap_or(0)
    }

    /// Half of the object's width across the fingers (m), from its MJCF geoms.
    pub fn grip_half_width(self) -> f64 {
        match self {
            ObjectKind::Milk => 0.0325,
            ObjectKind::Banana => 0.019,
            ObjectKind::CokeCan => 0.0335,
            ObjectKind::Sneaker => 0.05,
        }
    }

    pub fn mjcf_file(self, mjcf_dir: &Path) -> PathBuf {
        mjcf_dir.join(format!("throw_{}.xml", self.name()))
    }
}

impl fmt::Display for ObjectKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ObjectKind {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        match Self::ALL.iter().find(|o| o.name() == s) {
            Some(&o) => Ok(o),
            None => bail!("unknown object '{s}' (known: milk, banana, coke_can, sneaker)"),
        }
    }
}

/// Parses a comma-separated object list such as `milk,banana`.
pub fn parse_list(s: &str) -> Result<Vec<ObjectKind>> {
    s.split(',').map(|p| p.trim().parse()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_is_named() {
        for o in ObjectKind::ALL {
            assert_eq!(o.name().parse::<ObjectKind>().unwrap(), o);
        }
        let err = "apple".parse::<ObjectKind>().unwrap_err().to_string();
        assert!(err.contains("unknown object 'apple'"), "{err}");
    }
}
