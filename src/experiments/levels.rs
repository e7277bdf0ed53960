//! A series of success rates against a level (an error source's multiple of its cited value in
//! Table II in simulation, a grid side in the ablation): the rows a level plot draws.
use crate::pipeline::run_log::read_csv;
use anyhow::{Result, bail};
use std::collections::BTreeMap;
use std::path::Path;

/// One row of a levels CSV: `source,level,success,ci95_lo,ci95_hi` (level 0 is no error).
#[derive(Debug, Clone, serde::Deserialize)]
pub struct LevelRow {
    pub source: String,
    pub level: f64,
    pub success: f64,
    pub ci95_lo: f64,
    pub ci95_hi: f64,
}

/// Reads the rows and groups them per source, each sorted by level.
pub fn read_levels(path: &Path) -> Result<BTreeMap<String, Vec<LevelRow>>> {
    let rows: Vec<LevelRow> = read_csv(path)?;
    if rows.is_empty() {
        bail!("{}: no rows", path.display());
    }
    let mut by_source: BTreeMap<String, Vec<LevelRow>> = BTreeMap::new();
    for r in rows {
        if !(r.level >= 0.0 && r.level.is_finite() && (0.0..=1.0).contains(&r.success)) {
            bail!("{}: source {} has level {} and success {}: levels are ≥ 0, successes in [0, 1]", path.display(), r.source, r.level, r.success);
        }
        by_source.entry(r.source.clone()).or_default().push(r);
    }
    for rows in by_source.values_mut() {
        rows.sort_by(|a, b| a.level.total_cmp(&b.level));
    }
    Ok(by_source)
}

