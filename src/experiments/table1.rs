//! `safethrow report table1`: the paper's Table I layout from a sweep's collected CSV. Rows are
//! algorithm × evaluation obstacle count, columns object × representation; each entry is our
//! mean success over seeds with its range beside the paper's number and the difference. The
//! demonstration kernel's success and the oracle's solvable share per count (milk) ride beside,
//! so a reader sees what the task allows.
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

pub const ALGORITHMS: [&str; 3] = ["sac", "td3", "ddpg"];
pub const COUNTS: [usize; 4] = [0, 1, 3, 5];
pub const OBJECTS: [&str; 4] = ["milk", "banana", "coke_can", "sneaker"];
pub const REPRS: [&str; 2] = ["epr", "pfr"];

/// The columns of a `sweep collect` row this report reads.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct CollectedRow {
    pub algorithm: String,
    pub representation: String,
    pub object: String,
    pub obstacles: usize,
    pub steps: u64,
    pub success_rate: f64,
    /// The cell and the policy it evaluated ("best" validated or "final"); CSVs collected
    /// before best policies were kept have neither, and evaluated the final policy.
    #[serde(default)]
    pub cell: Option<String>,
    #[serde(default)]
    pub policy: Option<String>,
    /// The share of the cell's test throws at the action box's edge (empty before the column).
    #[serde(default)]
    pub at_edge: Option<f64>,
    /// The PFR grid (empty for EPR) and the test episodes behind `success_rate`.
    #[serde(default)]
    pub grid: Option<usize>,
    #[serde(default)]
    pub episodes: Option<usize>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    pub mean: f64,
    pub min: f64,
    pub max: f64,
    pub seeds: usize,
}

impl Spread {
    /// Mean, smallest and largest of one value per seed (at least one).
    pub fn of(values: &[f64]) -> Self {
        Spread {
            mean: values.iter().sum::<f64>() / values.len() as f64,
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            seeds: values.len(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Entry {
    pub algorithm: &'static str,
    pub obstacles: usize,
    pub object: &'static str,
    pub representation: &'static str,
    pub ours: Option<Spread>,
    pub paper: Option<f64>,
}

impl Table1 {
    pub fn entry(&self, algorithm: &str, obstacles: usize, object: &str, representation: &str) -> Option<&Entry> {
        self.entries.iter().find(|e| e.algorithm == algorithm && e.obstacles == obstacles && e.object == object && e.representation == representation)
    }
}

impl Entry {
    pub fn diff(&self) -> Option<f64> {
        Some(self.ours?.mean - self.paper?)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Table1 {
    pub entries: Vec<Entry>,
    /// Training steps per representation found in the CSV (the budgets the numbers are for).
    pub steps: BTreeMap<String, Vec<u64>>,
    /// Per obstacle count: the demonstration kernel's success (a = 0) and the oracle's solvable
    /// share, on milk, where known.
    pub kernel: BTreeMap<usize, f64>,
    pub oracle: BTreeMap<usize, f64>,
    /// Per representation and policy ("best", "final"): how many cells evaluated it.
    pub policies: BTreeMap<(String, String), usize>,
    /// Per (algorithm, representation): the largest share of one cell's test throws at the
    /// action box's edge, over the rows that report it (a saturated actor shows here).
    pub at_edge: BTreeMap<(String, String), f64>,
}

pub fn read_collected(path: &Path) -> Result<Vec<CollectedRow>> {
    let mut r = csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    let rows = r
        .deserialize::<CollectedRow>()
        .map(|row| row.map_err(|e| anyhow::anyhow!("{} is not a `sweep collect` CSV: {e}", path.display())))
        .collect::<Result<Vec<_>>>()?;
    if rows.is_empty() {
        bail!("{} has no rows: run `safethrow sweep collect` after some cells are done", path.display());
    }
    Ok(rows)
}

/// The table from collected rows and the paper's numbers ((algorithm, count, object, repr) → success).
pub fn build(rows: &[CollectedRow], paper: &BTreeMap<(String, usize, String, String), f64>) -> Table1 {
    let mut by_key: BTreeMap<(String, usize, String, String), Vec<f64>> = BTreeMap::new();
    let mut steps: BTreeMap<String, Vec<u64>> = BTreeMap::new();
    let mut cells: BTreeMap<(String, String), std::collections::BTreeSet<String>> = BTreeMap::new();
    let mut at_edge: BTreeMap<(String, String), f64> = BTreeMap::new();
    for (i, r) in rows.iter().enumerate() {
        if let Some(e) = r.at_edge.filter(|e| e.is_finite()) {
            let m = at_edge.entry((r.algorithm.clone(), r.representation.clone())).or_insert(0.0);
            *m = m.max(e);
        }
        let policy = r.policy.clone().unwrap_or_else(|| "final".to_string());
        cells.entry((r.representation.clone(), policy)).or_default().insert(r.cell.clone().unwrap_or_else(|| format!("row {i}")));
        by_key.entry((r.algorithm.clone(), r.obstacles, r.object.clone(), r.representation.clone())).or_default().push(r.success_rate);
        let s = steps.entry(r.representation.clone()).or_default();
        if !s.contains(&r.steps) {
            s.push(r.steps);
        }
    }
    let mut entries = Vec::new();
    for algorithm in ALGORITHMS {
        for obstacles in COUNTS {
            for object in OBJECTS {
                for representation in REPRS {
                    let key = (algorithm.to_string(), obstacles, object.to_string(), representation.to_string());
                    let ours = by_key.get(&key).map(|v| Spread::of(v));
                    entries.push(Entry { algorithm, obstacles, object, representation, ours, paper: paper.get(&key).copied() });
                }
            }
        }
    }
    let policies = cells.into_iter().map(|(k, v)| (k, v.len())).collect();
    Table1 { entries, steps, kernel: BTreeMap::new(), oracle: BTreeMap::new(), policies, at_edge }
}

/// The kernel's milk success per count from `safethrow baseline`'s summary.csv.
pub fn read_kernel(path: &Path) -> Result<BTreeMap<usize, f64>> {
    #[derive(Deserialize)]
    struct Row {
        object: String,
        obstacles: usize,
        success_rate: f64,
    }
    let mut r = csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut out = BTreeMap::new();
    for row in r.deserialize::<Row>() {
        let row = row.map_err(|e| anyhow::anyhow!("{} is not a baseline summary: {e}", path.display()))?;
        if row.object == "milk" {
            out.insert(row.obstacles, row.success_rate);
        }
    }
    Ok(out)
}

/// The oracle's solvable share per count from `safethrow oracle --json` files (milk_k{K}.json).
pub fn read_oracle(dir: &Path) -> Result<BTreeMap<usize, f64>> {
    let mut out = BTreeMap::new();
    for k in COUNTS {
        let path = dir.join(format!("milk_k{k}.json"));
        if !path.exists() {
            continue;
        }
        let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
        let v: serde_json::Value = crate::config::parse_json(&text, format_args!("{} is corrupt", path.display()))?;
        let share = v["solvable_fraction"].as_f64().with_context(|| format!("{} has no solvable_fraction", path.display()))?;
        out.insert(k, share);
    }
    Ok(out)
}

/// A difference to two places; a rounded zero is "+0.00" whatever its sign.
fn signed(d: f64) -> String {
    let s = format!("{d:+.2}");
    if s == "-0.00" { "+0.00".to_string() } else { s }
}

fn cell_text(e: &Entry) -> String {
    let paper = e.paper.map_or("—".to_string(), |p| format!("{p:.2}"));
    match (e.ours, e.diff()) {
        (Some(o), Some(d)) if o.seeds > 1 => format!("{:.2} [{:.2}–{:.2}] · {paper} ({})", o.mean, o.min, o.max, signed(d)),
        (Some(o), Some(d)) => format!("{:.2} · {paper} ({})", o.mean, signed(d)),
        (Some(o), None) => format!("{:.2} · {paper}", o.mean),
        (None, _) => format!("— · {paper}"),
    }
}

pub fn markdown(t: &Table1) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Table I: success of policies trained on the milk box");
    let _ = writeln!(s);
    let budgets: Vec<String> = t.steps.iter().map(|(r, v)| format!("{} {}", r.to_uppercase(), v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join("/"))).collect();
    let _ = writeln!(
        s,
        "Each entry: ours, the mean over seeds [min–max] on the sweep's test scenes · the paper's number (ours − paper). Training steps: {}. The last two columns are the milk box's demonstration kernel (a = 0) and the oracle's solvable share at that count: what the simulated task allows.",
        if budgets.is_empty() { "none".to_string() } else { budgets.join(", ") }
    );
    let _ = writeln!(s);
    let mut header = String::from("| algorithm | obstacles |");
    let mut rule = String::from("| --- | --- |");
    for object in OBJECTS {
        for repr in REPRS {
            let _ = write!(header, " {object} {} |", repr.to_uppercase());
            rule.push_str(" --- |");
        }
    }
    header.push_str(" kernel (milk) | oracle (milk) |");
    rule.push_str(" --- | --- |");
    let _ = writeln!(s, "{header}\n{rule}");
    for algorithm in ALGORITHMS {
        for k in COUNTS {
            let mut line = format!("| {} | {k} |", algorithm.to_uppercase());
            for object in OBJECTS {
                for repr in REPRS {
                    let _ = write!(line, " {} |", t.entry(algorithm, k, object, repr).map_or("—".to_string(), cell_text));
                }
            }
            let opt = |m: &BTreeMap<usize, f64>| m.get(&k).map_or("—".to_string(), |v| format!("{v:.2}"));
            let _ = write!(line, " {} | {} |", opt(&t.kernel), opt(&t.oracle));
            let _ = writeln!(s, "{line}");
        }
    }
    let filled = t.entries.iter().filter(|e| e.ours.is_some()).count();
    let _ = writeln!(s, "\n{filled} of {} entries have results.", t.entries.len());
    let policies: Vec<String> = t
        .policies
        .iter()
        .map(|((repr, policy), n)| format!("{} {n} cell{} {}", repr.to_uppercase(), if *n == 1 { "" } else { "s" }, if policy == "best" { "the best validated policy" } else { "the final policy" }))
        .collect();
    if !policies.is_empty() {
        let _ = writeln!(s, "Policies evaluated: {}.", policies.join("; "));
    }
    if !t.at_edge.is_empty() {
        let edge: Vec<String> = t.at_edge.iter().map(|((a, r), v)| format!("{}-{} {v:.3}", a.to_uppercase(), r.to_uppercase())).collect();
        let _ = writeln!(s, "Largest share of one cell's test throws with an action component at the box's edge (|a| ≥ 0.999; cells evaluated since the column exists): {}.", edge.join(", "));
    }
    s
}

pub fn write_csv(t: &Table1, path: &Path) -> Result<()> {
    crate::pipeline::atomic_file::replace_atomically(path, |tmp| {
        let mut w = csv::Writer::from_path(tmp)?;
        w.write_record(["algorithm", "obstacles", "object", "representation", "ours_mean", "ours_min", "ours_max", "seeds", "paper", "diff"])?;
        let f = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x}"));
        for e in &t.entries {
            w.write_record([
                e.algorithm.to_string(),
                e.obstacles.to_string(),
                e.object.to_string(),
                e.representation.to_string(),
                f(e.ours.map(|o| o.mean)),
                f(e.ours.map(|o| o.min)),
                f(e.ours.map(|o| o.max)),
                e.ours.map_or(String::new(), |o| o.seeds.to_string()),
                f(e.paper),
                f(e.diff()),
            ])?;
        }
        Ok(w.flush()?)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(algo: &str, repr: &str, object: &str, k: usize, s: f64) -> CollectedRow {
        CollectedRow { algorithm: algo.into(), representation: repr.into(), object: object.into(), obstacles: k, steps: 30_000, success_rate: s, cell: Some(format!("{algo}-{repr}-{k}")), policy: Some("best".into()), at_edge: None, grid: None, episodes: None }
    }

    #[test]
    fn the_largest_edge_share_per_configuration_is_reported() {
        let mut rows = vec![row("td3", "pfr", "milk", 0, 0.9), row("td3", "pfr", "milk", 3, 0.8), row("sac", "epr", "milk", 0, 1.0)];
        rows[0].at_edge = Some(0.01);
        rows[1].at_edge = Some(0.30);
        let md = markdown(&build(&rows, &BTreeMap::new()));
        assert!(md.contains("(|a| ≥ 0.999; cells evaluated since the column exists): TD3-PFR 0.300."), "{md}");
        assert!(!markdown(&build(&rows[2..], &BTreeMap::new())).contains("box's edge"), "no line without the column");
    }

    #[test]
    fn entries_average_seeds_and_sit_beside_the_paper() {
        let rows = vec![row("sac", "epr", "milk", 3, 0.90), row("sac", "epr", "milk", 3, 0.96), row("td3", "pfr", "banana", 5, 0.5)];
        let mut paper = BTreeMap::new();
        paper.insert(("sac".to_string(), 3, "milk".to_string(), "epr".to_string()), 0.93);
        let t = build(&rows, &paper);
        assert_eq!(t.entries.len(), 3 * 4 * 4 * 2, "the paper's 96 cells");
        let e = t.entry("sac", 3, "milk", "epr").unwrap();
        let o = e.ours.unwrap();
        assert!((o.mean - 0.93).abs() < 1e-12 && o.min == 0.90 && o.max == 0.96 && o.seeds == 2);
        assert!(e.diff().unwrap().abs() < 1e-12);
        let md = markdown(&t);
        assert!(md.contains("| SAC | 3 | 0.93 [0.90–0.96] · 0.93 (+0.00) |"), "{md}");
        assert!(md.contains("0.50 · —"), "ours without a paper number");
        assert!(md.contains("2 of 96 entries have results."));
        assert!(md.contains("Policies evaluated: EPR 1 cell the best validated policy; PFR 1 cell the best validated policy."), "{md}");
        assert_eq!(t.steps["epr"], vec![30_000]);
    }
}
