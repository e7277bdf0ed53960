//! Why the swept policies fail (`report table1` writes it beside Table I): the collected test
//! throws' failure causes (`task::failure`), summed over seeds per algorithm, representation,
//! obstacle count and object, in the paper's three failure modes — obstacles hit (by the object
//! in flight or near the basket, or by the arm), throws short, long or wide, and objects that
//! bounced or rolled out — plus the gripper and invalid throws.
use super::table1::{ALGORITHMS, COUNTS, OBJECTS, REPRS};
use anyhow::{Context, Result};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The columns of a `sweep collect` row this report reads (failure columns default to 0 for
/// CSVs collected before they existed).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(default)]
pub struct FailureRow {
    pub algorithm: String,
    pub representation: String,
    pub object: String,
    pub obstacles: usize,
    pub episodes: usize,
    pub success_rate: f64,
    pub failed_invalid: usize,
    pub failed_arm_hit_obstacle: usize,
    pub failed_hit_obstacle_in_flight: usize,
    pub failed_hit_obstacle_near_basket: usize,
    pub failed_clipped_by_gripper: usize,
    pub failed_bounced_or_rolled_out: usize,
    pub failed_short: usize,
    pub failed_long: usize,
    pub failed_wide: usize,
}

/// Throws and their failures for one (algorithm, representation, obstacles, object), all seeds.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Modes {
    pub throws: usize,
    pub failed: usize,
    pub obstacle: usize,
    pub aim: usize,
    pub out: usize,
    pub other: usize,
}

impl Modes {
    fn add(&mut self, r: &FailureRow) {
        self.throws += r.episodes;
        self.failed += r.episodes - (r.success_rate * r.episodes as f64).round() as usize;
        self.obstacle += r.failed_arm_hit_obstacle + r.failed_hit_obstacle_in_flight + r.failed_hit_obstacle_near_basket;
        self.aim += r.failed_short + r.failed_long + r.failed_wide;
        self.out += r.failed_bounced_or_rolled_out;
        self.other += r.failed_clipped_by_gripper + r.failed_invalid;
    }
}

pub type Key = (String, String, usize, String);

pub fn read(path: &Path) -> Result<Vec<FailureRow>> {
    let mut r = csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    r.deserialize::<FailureRow>()
        .map(|row| row.map_err(|e| anyhow::anyhow!("{} is not a `sweep collect` CSV: {e}", path.display())))
        .collect()
}

/// (algorithm, representation, obstacles, object) → failure modes over every seed.
pub fn tally(rows: &[FailureRow]) -> BTreeMap<Key, Modes> {
    let mut out: BTreeMap<Key, Modes> = BTreeMap::new();
    for r in rows {
        out.entry((r.algorithm.clone(), r.representation.clone(), r.obstacles, r.object.clone())).or_default().add(r);
    }
    out
}

pub fn markdown(t: &BTreeMap<Key, Modes>) -> String {
    let mut s = String::from("# Why the policies fail\n\n");
    s.push_str(
        "Each entry: the share of test throws that failed, then of all throws: hitting an obstacle (the object in flight or near the basket, or the arm) · short, long or wide · bounced or rolled out (· gripper or invalid, when any). Summed over seeds.\n\n",
    );
    let _ = writeln!(s, "| algorithm | representation | obstacles | {} |", OBJECTS.join(" | "));
    let _ = writeln!(s, "| --- | --- | --- |{}", " --- |".repeat(OBJECTS.len()));
    let pct = |n: usize, of: usize| 100.0 * n as f64 / of.max(1) as f64;
    for algorithm in ALGORITHMS {
        for repr in REPRS {
            for k in COUNTS {
                let entries: Vec<String> = OBJECTS
                    .iter()
                    .map(|o| match t.get(&(algorithm.to_string(), repr.to_string(), k, o.to_string())) {
                        None => "—".to_string(),
                        Some(m) => {
                            let mut e = format!("{:.1} %: {:.1} · {:.1} · {:.1}", pct(m.failed, m.throws), pct(m.obstacle, m.throws), pct(m.aim, m.throws), pct(m.out, m.throws));
                            if m.other > 0 {
                                let _ = write!(e, " · {:.1}", pct(m.other, m.throws));
                            }
                            e
                        }
                    })
                    .collect();
                if entries.iter().any(|e| e != "—") {
                    let _ = writeln!(s, "| {} | {} | {k} | {} |", algorithm.to_uppercase(), repr.to_uppercase(), entries.join(" | "));
                }
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(seed_success: f64, in_flight: usize, short: usize) -> FailureRow {
        FailureRow {
            algorithm: "sac".into(),
            representation: "epr".into(),
            object: "milk".into(),
            obstacles: 3,
            episodes: 100,
            success_rate: seed_success,
            failed_hit_obstacle_in_flight: in_flight,
            failed_short: short,
            ..Default::default()
        }
    }

    #[test]
    fn seeds_add_up_into_the_papers_failure_modes() {
        let t = tally(&[row(0.9, 6, 4), row(0.8, 15, 5)]);
        let m = t[&("sac".to_string(), "epr".to_string(), 3, "milk".to_string())];
        assert_eq!(m, Modes { throws: 200, failed: 30, obstacle: 21, aim: 9, out: 0, other: 0 });
        let md = markdown(&t);
        assert!(md.contains("| SAC | EPR | 3 | 15.0 %: 10.5 · 4.5 · 0.0 | — | — | — |"), "{md}");
        assert!(!md.contains("| TD3 |"), "rows without results are left out");
    }
}
