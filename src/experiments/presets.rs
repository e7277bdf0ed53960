//! `safethrow report presets`: Table I of two task presets side by side, with what each task
//! allows per obstacle count (a random action, the demonstration kernel, the oracle's solvable
//! share and the noise ceiling, from `safethrow task-check` on the same pilot scenes), so a reader
//! sees how far each preset's learners sit from its own floor and ceiling.
use super::grid_ablation::CollectedRow as GridRow;
use super::table1::{self, ALGORITHMS, COUNTS, CollectedRow, OBJECTS, REPRS, Spread};
use anyhow::{Context, Result, ensure};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// One preset: its name, its collected cells and its task check per obstacle count.
pub struct Preset {
    pub name: String,
    pub rows: Vec<CollectedRow>,
    pub check: BTreeMap<usize, TaskReference>,
}

/// The columns of `task-check`'s per-count rows this report reads.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub struct TaskReference {
    pub obstacles: usize,
    pub random_success: f64,
    pub kernel_success: f64,
    pub solvable: f64,
    pub noise_ceiling: f64,
}

#[derive(Deserialize)]
struct TaskCheckFile {
    object: String,
    counts: Vec<TaskReference>,
}

/// Per obstacle count, the task check `safethrow task-check --out` wrote (task_check.json).
pub fn read_task_check(path: &Path) -> Result<BTreeMap<usize, TaskReference>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let f: TaskCheckFile = serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{} is not a `safethrow task-check` task_check.json: {e}", path.display()))?;
    ensure!(f.object == "milk", "{} checks the {}, but the references are the milk box's", path.display(), f.object);
    Ok(f.counts.into_iter().map(|c| (c.obstacles, c)).collect())
}

/// One per-count number a task check holds.
type Reading = fn(&TaskReference) -> f64;

fn spread(s: Option<Spread>) -> String {
    match s {
        Some(s) if s.seeds > 1 => format!("{:.2} [{:.2}–{:.2}]", s.mean, s.min, s.max),
        Some(s) => format!("{:.2} (1 seed)", s.mean),
        None => "—".to_string(),
    }
}

/// Below a milk table: per count, what each preset's task allows (its task check), "left · right".
fn reference_rows(s: &mut String, left: &Preset, right: &Preset) {
    let refs: [(&str, Reading); 4] = [
        ("random action", |r| r.random_success),
        ("kernel (a = 0)", |r| r.kernel_success),
        ("oracle solvable", |r| r.solvable),
        ("noise ceiling", |r| r.noise_ceiling),
    ];
    for (name, value) in refs {
        let cells = COUNTS.map(|k| {
            let get = |p: &Preset| p.check.get(&k).map_or("—".to_string(), |r| format!("{:.3}", value(r)));
            format!("{} · {}", get(left), get(right))
        });
        let _ = writeln!(s, "| *{name}* | {} |", cells.join(" | "));
    }
}

/// The side-by-side report: per object, rows algorithm × representation, columns obstacle count,
/// each entry "left · right"; for milk the task references follow.
pub fn markdown(left: &Preset, right: &Preset) -> String {
    let none = BTreeMap::new();
    let (a, b) = (table1::build(&left.rows, &none), table1::build(&right.rows, &none));
    let mut s = String::new();
    let _ = writeln!(s, "# Table I on two task presets: {} · {}\n", left.name, right.name);
    let _ = writeln!(
        s,
        "Each entry: the mean test success over seeds [min–max], {} first, {} after the dot; — where no cell is done. \
         Below milk: what each task allows at that count, from `safethrow task-check` (200 pilot scenes per count, milk).\n",
        left.name, right.name
    );
    for object in OBJECTS {
        let _ = writeln!(s, "## {object}\n");
        let _ = writeln!(s, "| | {} |", COUNTS.map(|k| format!("{k} obstacles")).join(" | "));
        let _ = writeln!(s, "| --- |{}", " --- |".repeat(COUNTS.len()));
        for algorithm in ALGORITHMS {
            for repr in REPRS {
                let cells = COUNTS.map(|k| {
                    let get = |t: &table1::Table1| t.entry(algorithm, k, object, repr).and_then(|e| e.ours);
                    format!("{} · {}", spread(get(&a)), spread(get(&b)))
                });
                let _ = writeln!(s, "| {}-{} | {} |", algorithm.to_uppercase(), repr.to_uppercase(), cells.join(" | "));
            }
        }
        if object == "milk" {
            reference_rows(&mut s, left, right);
        }
        let _ = writeln!(s);
    }
    let filled = |t: &table1::Table1| t.entries.iter().filter(|e| e.ours.is_some()).count();
    let _ = writeln!(s, "Entries with results: {} {} of {}, {} {} of {}.", left.name, filled(&a), a.entries.len(), right.name, filled(&b), b.entries.len());
    s
}

/// (grid, object, obstacle count) of a preset's PFR rows.
type GridKey<'a> = (usize, &'a str, usize);

/// A grid-ablation CSV's test successes per (grid, object, count), one per seed.
fn by_grid(rows: &[GridRow]) -> BTreeMap<GridKey<'_>, Vec<f64>> {
    let mut m: BTreeMap<GridKey<'_>, Vec<f64>> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.representation == "pfr") {
        m.entry((r.grid.unwrap_or(0), r.object.as_str(), r.obstacles)).or_default().push(r.success_rate);
    }
    m
}

/// The grid ablations of two presets side by side: per object, one row per grid, columns the
/// obstacle counts, each entry "left · right" as the mean test success over seeds [min–max]; for
/// milk each preset's task check follows, as in the Table I report.
pub fn grid_markdown((left_preset, left): (&Preset, &[GridRow]), (right_preset, right): (&Preset, &[GridRow])) -> String {
    let (left_name, right_name) = (&left_preset.name, &right_preset.name);
    let (a, b) = (by_grid(left), by_grid(right));
    let grids: std::collections::BTreeSet<usize> = a.keys().chain(b.keys()).map(|k| k.0).collect();
    let of = |m: &BTreeMap<GridKey, Vec<f64>>, k: GridKey| m.get(&k).map(|v| Spread::of(v));
    let mut s = String::new();
    let _ = writeln!(s, "# The grid ablation on two task presets: {left_name} · {right_name}\n");
    let _ = writeln!(s, "Each entry: SAC-PFR's mean test success over seeds [min–max] at that grid, {left_name} first, {right_name} after the dot; — where no cell is done. \
         Below milk: what each task allows at that count, from `safethrow task-check` (milk).\n");
    for object in OBJECTS {
        let _ = writeln!(s, "## {object}\n");
        let _ = writeln!(s, "| grid | {} |", COUNTS.map(|k| format!("{k} obstacles")).join(" | "));
        let _ = writeln!(s, "| --- |{}", " --- |".repeat(COUNTS.len()));
        for &g in &grids {
            let cells = COUNTS.map(|k| format!("{} · {}", spread(of(&a, (g, object, k))), spread(of(&b, (g, object, k)))));
            let _ = writeln!(s, "| {g}×{g} | {} |", cells.join(" | "));
        }
        if object == "milk" {
            reference_rows(&mut s, left_preset, right_preset);
        }
        let _ = writeln!(s);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(algorithm: &str, repr: &str, object: &str, obstacles: usize, success: f64) -> CollectedRow {
        CollectedRow {
            algorithm: algorithm.into(),
            representation: repr.into(),
            object: object.into(),
            obstacles,
            steps: 1000,
            success_rate: success,
            cell: Some(format!("{algorithm}-{repr}-{success}")),
            policy: Some("best".into()),
            at_edge: None,
            grid: None,
            episodes: Some(500),
        }
    }

    /// Each preset's numbers land in its own half of the entry, the seeds' range beside the mean,
    /// and the milk references under milk.
    #[test]
    fn the_presets_stand_side_by_side_in_their_own_halves() {
        let reference = |k, noise| TaskReference { obstacles: k, random_success: 0.1, kernel_success: 0.2, solvable: 0.99, noise_ceiling: noise };
        let left = Preset { name: "easy".into(), rows: vec![row("sac", "epr", "milk", 3, 0.98), row("sac", "epr", "milk", 3, 1.0)], check: [(3, reference(3, 0.99))].into() };
        let right = Preset { name: "hard".into(), rows: vec![row("sac", "epr", "milk", 3, 0.70)], check: [(3, reference(3, 0.81))].into() };
        let md = markdown(&left, &right);
        let line = |start: &str| md.lines().find(|l| l.starts_with(start)).unwrap_or_else(|| panic!("no line {start} in\n{md}")).to_string();
        let sac: Vec<String> = line("| SAC-EPR").split('|').map(|c| c.trim().to_string()).collect();
        assert_eq!(sac[4], "0.99 [0.98–1.00] · 0.70 (1 seed)", "{md}");
        assert_eq!(sac[2], "— · —", "no cell at 0 obstacles");
        let noise: Vec<String> = line("| *noise ceiling*").split('|').map(|c| c.trim().to_string()).collect();
        assert_eq!(noise[4], "0.990 · 0.810");
        assert!(md.contains("easy 1 of 96, hard 1 of 96"), "{md}");
    }

    fn grid_row(grid: usize, obstacles: usize, seed: u64, success: f64) -> GridRow {
        GridRow {
            algorithm: "sac".into(),
            representation: "pfr".into(),
            grid: Some(grid),
            object: "milk".into(),
            obstacles,
            seed,
            steps: 1000,
            success_rate: success,
            ci95_lo: 0.0,
            ci95_hi: 1.0,
            train_wall_s: 1.0,
            steps_to_90pct_of_final: None,
        }
    }

    /// Each preset's grids in its own half, seeds pooled per grid and count, a grid only one
    /// preset has shown with a dash on the other side.
    #[test]
    fn the_grid_ablations_stand_side_by_side_per_grid() {
        let left = [grid_row(10, 3, 0, 0.9), grid_row(10, 3, 1, 0.8), grid_row(15, 3, 0, 0.95)];
        let right = [grid_row(15, 3, 0, 0.7), grid_row(20, 3, 0, 0.75)];
        let reference = |noise| [(3, TaskReference { obstacles: 3, random_success: 0.1, kernel_success: 0.2, solvable: 0.99, noise_ceiling: noise })].into();
        let (easy, hard) = (Preset { name: "easy".into(), rows: vec![], check: reference(0.99) }, Preset { name: "hard".into(), rows: vec![], check: reference(0.81) });
        let md = grid_markdown((&easy, &left), (&hard, &right));
        let row = |g: &str| -> Vec<String> { md.lines().find(|l| l.starts_with(&format!("| {g} "))).unwrap_or_else(|| panic!("no row {g} in\n{md}")).split('|').map(|c| c.trim().to_string()).collect() };
        assert_eq!(row("10×10")[4], "0.85 [0.80–0.90] · —", "{md}");
        assert_eq!(row("15×15")[4], "0.95 (1 seed) · 0.70 (1 seed)", "{md}");
        assert_eq!(row("20×20")[4], "— · 0.75 (1 seed)", "{md}");
        assert_eq!(row("15×15")[2], "— · —", "no cell at 0 obstacles");
        assert_eq!(row("*noise ceiling*")[4], "0.990 · 0.810", "the task checks under milk");
    }
}
