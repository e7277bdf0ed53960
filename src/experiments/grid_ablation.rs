//! `safethrow report grid`: the PFR grid ablation from a sweep's collected CSV. Per grid: the
//! training budget and wall time, the steps to first reach 90 % of the final success (on the
//! validation curve, one point per evaluation, and on the training throws' curve, one point per
//! 1000 steps), and test success per object and obstacle count (mean over seeds, 95 % interval of
//! a single seed), beside the paper's numbers (milk, three obstacles; its convergence steps).
use super::levels::LevelRow;
use super::table1::OBJECTS;
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::Path;

/// The columns of a `sweep collect` row this report reads.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct CollectedRow {
    pub algorithm: String,
    pub representation: String,
    pub grid: Option<usize>,
    pub object: String,
    pub obstacles: usize,
    pub seed: u64,
    pub steps: u64,
    pub success_rate: f64,
    pub ci95_lo: f64,
    pub ci95_hi: f64,
    pub train_wall_s: f64,
    pub steps_to_90pct_of_final: Option<u64>,
}

/// The paper's ablation numbers (`configs/paper/grid_ablation.csv`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct PaperRow {
    pub grid: usize,
    pub object: String,
    pub obstacles: usize,
    pub success: Option<f64>,
    pub converged_steps: Option<u64>,
}

/// One (grid, object, obstacle count) of the ablation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Point {
    pub grid: usize,
    pub object: String,
    pub obstacles: usize,
    pub seeds: usize,
    pub steps: u64,
    pub success: f64,
    /// The interval of the first seed's 500 throws (one seed per grid in the committed sweep).
    pub ci95_lo: f64,
    pub ci95_hi: f64,
    pub paper: Option<f64>,
}

/// One grid's training: budget, wall time and learning speed (mean over seeds).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Training {
    pub grid: usize,
    /// The finished cells' seeds.
    pub seed_ids: Vec<u64>,
    pub steps: u64,
    pub train_wall_s: f64,
    pub steps_to_90pct_of_final: Option<f64>,
    /// The same on the training throws' success (progress.csv), mean over seeds.
    pub train_steps_to_90pct_of_final: Option<f64>,
    pub paper_converged_steps: Option<u64>,
}

/// One cell's success against steps: its validation evaluations, or its training throws per
/// logging window (progress.csv).
#[derive(Debug, Clone, PartialEq)]
pub struct CellCurve {
    pub grid: usize,
    pub seed: u64,
    pub points: Vec<(u64, f64)>,
}

/// Windows averaged into a training curve's final level: one window of exploring throws is
/// noisy (±0.02 at 1000 throws), the last few together are not.
pub const FINAL_WINDOWS: usize = 5;

/// The first step at which `points` reach `share` of their final level (the mean of the last
/// `tail` points); None for a curve shorter than `tail` or one that never gets there.
pub fn steps_to_share_of_final(points: &[(u64, f64)], share: f64, tail: usize) -> Option<u64> {
    if tail == 0 || points.len() < tail {
        return None;
    }
    let last = &points[points.len() - tail..];
    let level = last.iter().map(|p| p.1).sum::<f64>() / tail as f64;
    points.iter().find(|p| p.1 >= share * level).map(|p| p.0)
}

#[derive(Debug, Clone, PartialEq)]
pub struct GridAblation {
    pub algorithm: String,
    pub points: Vec<Point>,
    pub training: Vec<Training>,
}

fn read<T: for<'de> Deserialize<'de>>(path: &Path, what: &str) -> Result<Vec<T>> {
    let mut r = csv::ReaderBuilder::new().comment(Some(b'#')).from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    r.deserialize::<T>().map(|row| row.map_err(|e| anyhow::anyhow!("{} is not {what}: {e}", path.display()))).collect()
}

pub fn read_collected(path: &Path) -> Result<Vec<CollectedRow>> {
    read(path, "a `sweep collect` CSV")
}

pub fn read_paper(path: &Path) -> Result<Vec<PaperRow>> {
    read(path, "a grid-ablation table (grid,object,obstacles,success,converged_steps)")
}

/// The ablation of the PFR rows of one algorithm (the only one in the CSV).
pub fn build(rows: &[CollectedRow], paper: &[PaperRow]) -> Result<GridAblation> {
    let pfr: Vec<&CollectedRow> = rows.iter().filter(|r| r.representation == "pfr").collect();
    let algorithms: BTreeSet<&str> = pfr.iter().map(|r| r.algorithm.as_str()).collect();
    let algorithm = match algorithms.into_iter().collect::<Vec<_>>()[..] {
        [a] => a.to_string(),
        [] => bail!("the CSV has no PFR rows: collect a sweep with PFR grids"),
        ref many => bail!("the CSV mixes algorithms {many:?}: an ablation compares grids of one algorithm"),
    };
    let mut groups: BTreeMap<(usize, String, usize), Vec<&CollectedRow>> = BTreeMap::new();
    for r in &pfr {
        let grid = r.grid.with_context(|| format!("a PFR row for {} has no grid", r.object))?;
        groups.entry((grid, r.object.clone(), r.obstacles)).or_default().push(r);
    }
    let paper_success = |g: usize, o: &str, k: usize| paper.iter().find(|p| p.grid == g && p.object == o && p.obstacles == k).and_then(|p| p.success);
    let points = groups
        .iter()
        .map(|((grid, object, obstacles), rs)| Point {
            grid: *grid,
            object: object.clone(),
            obstacles: *obstacles,
            seeds: rs.len(),
            steps: rs[0].steps,
            success: rs.iter().map(|r| r.success_rate).sum::<f64>() / rs.len() as f64,
            ci95_lo: rs[0].ci95_lo,
            ci95_hi: rs[0].ci95_hi,
            paper: paper_success(*grid, object, *obstacles),
        })
        .collect();
    // A cell's training figures repeat on each of its rows: take them once per (grid, seed).
    let mut cells: BTreeMap<usize, BTreeMap<u64, &CollectedRow>> = BTreeMap::new();
    for r in &pfr {
        cells.entry(r.grid.unwrap_or(0)).or_default().entry(r.seed).or_insert(r);
    }
    let training = cells
        .into_iter()
        .map(|(grid, seeds)| {
            let n = seeds.len() as f64;
            let reached: Vec<f64> = seeds.values().filter_map(|r| r.steps_to_90pct_of_final.map(|s| s as f64)).collect();
            Training {
                grid,
                seed_ids: seeds.keys().copied().collect(),
                steps: seeds.values().map(|r| r.steps).max().unwrap_or(0),
                train_wall_s: seeds.values().map(|r| r.train_wall_s).sum::<f64>() / n,
                steps_to_90pct_of_final: (reached.len() == seeds.len()).then(|| reached.iter().sum::<f64>() / n),
                train_steps_to_90pct_of_final: None,
                paper_converged_steps: paper.iter().find(|p| p.grid == grid).and_then(|p| p.converged_steps),
            }
        })
        .collect();
    Ok(GridAblation { algorithm, points, training })
}

impl GridAblation {
    /// Fills each grid's training-curve figure from its seeds' curves: the mean over the seeds
    /// the CSV has, and only when every one of them has a curve that reaches 90 %. Curves of
    /// cells the CSV lacks (unfinished) are left out.
    pub fn attach_training_curves(&mut self, curves: &[CellCurve]) {
        for t in &mut self.training {
            let reached: Vec<f64> = curves
                .iter()
                .filter(|c| c.grid == t.grid && t.seed_ids.contains(&c.seed))
                .filter_map(|c| steps_to_share_of_final(&c.points, 0.9, FINAL_WINDOWS).map(|s| s as f64))
                .collect();
            t.train_steps_to_90pct_of_final = (reached.len() == t.seed_ids.len()).then(|| reached.iter().sum::<f64>() / reached.len() as f64);
        }
    }

    pub fn grids(&self) -> Vec<usize> {
        self.training.iter().map(|t| t.grid).collect()
    }

    pub fn point(&self, grid: usize, object: &str, obstacles: usize) -> Option<&Point> {
        self.points.iter().find(|p| p.grid == grid && p.object == object && p.obstacles == obstacles)
    }

    pub fn counts(&self) -> Vec<usize> {
        self.points.iter().map(|p| p.obstacles).collect::<BTreeSet<_>>().into_iter().collect()
    }

    pub fn objects(&self) -> Vec<&str> {
        let present: BTreeSet<&str> = self.points.iter().map(|p| p.object.as_str()).collect();
        OBJECTS.iter().copied().filter(|o| present.contains(o)).collect()
    }
}

pub fn markdown(a: &GridAblation) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Grid ablation: {}-PFR, trained on milk with mixed obstacle counts\n", a.algorithm.to_uppercase());
    let _ = writeln!(
        s,
        "Training per grid (steps to 90 %: the first point at or above 90 % of the final level; validation: the last evaluation, \
         one every evaluation interval; training throws: the mean of the last {FINAL_WINDOWS} windows of 1000 exploring throws):\n"
    );
    let _ = writeln!(s, "| grid | seeds | steps | wall (min) | steps to 90 %, validation | steps to 90 %, training throws | paper: converged after |");
    let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- |");
    let steps = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.0}"));
    for t in &a.training {
        let paper = t.paper_converged_steps.map_or("—".to_string(), |v| format!("~{}k", v / 1000));
        let (validation, training) = (steps(t.steps_to_90pct_of_final), steps(t.train_steps_to_90pct_of_final));
        let _ = writeln!(s, "| {0}×{0} | {1} | {2} | {3:.0} | {validation} | {training} | {paper} |", t.grid, t.seed_ids.len(), t.steps, t.train_wall_s / 60.0);
    }
    let objects = a.objects();
    let _ = writeln!(s, "\nTest success (500 held-out scenes a cell; [95 % interval]; the paper's number after the bar):\n");
    let _ = writeln!(s, "| grid | obstacles | {} |", objects.join(" | "));
    let _ = writeln!(s, "| --- | --- |{}", " --- |".repeat(objects.len()));
    for g in a.grids() {
        for k in a.counts() {
            let cells: Vec<String> = objects
                .iter()
                .map(|o| match a.point(g, o, k) {
                    None => "—".into(),
                    Some(p) => {
                        let paper = p.paper.map_or(String::new(), |v| format!(" ∣ {v:.2}"));
                        format!("{:.3} [{:.2}, {:.2}]{paper}", p.success, p.ci95_lo, p.ci95_hi)
                    }
                })
                .collect();
            let _ = writeln!(s, "| {g}×{g} | {k} | {} |", cells.join(" | "));
        }
    }
    s
}

pub fn write_csv(a: &GridAblation, path: &Path) -> Result<()> {
    crate::pipeline::atomic_file::write_csv_rows(path, &a.points)
}

/// Success against grid side for each object at `obstacles`, and the paper's points, as the
/// rows a level plot draws (x = grid side).
pub fn success_series(a: &GridAblation, obstacles: usize) -> BTreeMap<String, Vec<LevelRow>> {
    let mut series: BTreeMap<String, Vec<LevelRow>> = BTreeMap::new();
    for p in a.points.iter().filter(|p| p.obstacles == obstacles) {
        let row = LevelRow { source: p.object.clone(), level: p.grid as f64, success: p.success, ci95_lo: p.ci95_lo, ci95_hi: p.ci95_hi };
        series.entry(format!("{} K{obstacles}", p.object)).or_default().push(row);
        if let Some(v) = p.paper {
            series.entry(format!("paper {} K{obstacles}", p.object)).or_default().push(LevelRow { source: "paper".into(), level: p.grid as f64, success: v, ci95_lo: v, ci95_hi: v });
        }
    }
    series
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(grid: usize, object: &str, obstacles: usize, seed: u64, success: f64, reached: Option<u64>) -> CollectedRow {
        CollectedRow {
            algorithm: "sac".into(),
            representation: "pfr".into(),
            grid: Some(grid),
            object: object.into(),
            obstacles,
            seed,
            steps: 60000,
            success_rate: success,
            ci95_lo: success - 0.01,
            ci95_hi: success + 0.01,
            train_wall_s: 600.0 * (seed + 1) as f64,
            steps_to_90pct_of_final: reached,
        }
    }

    #[test]
    fn grids_average_their_seeds_and_carry_the_papers_numbers() {
        let rows = vec![
            row(10, "milk", 0, 0, 1.0, Some(10000)),
            row(10, "milk", 3, 0, 0.90, Some(10000)),
            row(10, "milk", 3, 1, 0.94, Some(20000)),
            row(10, "sneaker", 3, 0, 0.80, Some(10000)),
            row(10, "sneaker", 3, 1, 0.84, Some(20000)),
            row(20, "milk", 3, 0, 0.97, None),
        ];
        let paper = vec![PaperRow { grid: 10, object: "milk".into(), obstacles: 3, success: Some(0.89), converged_steps: Some(200000) }];
        let a = build(&rows, &paper).unwrap();
        assert_eq!(a.grids(), [10, 20]);
        let p = a.point(10, "milk", 3).unwrap();
        assert!((p.success - 0.92).abs() < 1e-12 && p.seeds == 2 && p.paper == Some(0.89));
        assert_eq!(a.point(10, "sneaker", 3).unwrap().paper, None);
        // Training figures once per cell, not per evaluation row (seed 0 has more rows).
        assert_eq!((a.training[0].seed_ids.len(), a.training[0].train_wall_s), (2, 900.0));
        assert_eq!(a.training[0].steps_to_90pct_of_final, Some(15000.0));
        assert_eq!(a.training[0].paper_converged_steps, Some(200000));
        assert_eq!(a.training[1].steps_to_90pct_of_final, None);
        let md = markdown(&a);
        assert!(md.contains("| 10×10 | 3 | 0.920 [0.89, 0.91] ∣ 0.89 | 0.820 [0.79, 0.81] |"), "{md}");
        let s = success_series(&a, 3);
        assert_eq!(s["milk K3"].iter().map(|r| r.level).collect::<Vec<_>>(), [10.0, 20.0]);
        assert_eq!(s["paper milk K3"].len(), 1);
    }

    #[test]
    fn training_curves_reach_ninety_percent_of_their_averaged_final_level() {
        // Final level: mean of the last five windows = 0.9; 90 % of it is 0.81, first met at 3000.
        let rising: Vec<(u64, f64)> = [0.1, 0.5, 0.85, 0.8, 0.95, 0.85, 0.9, 0.9, 0.9].iter().enumerate().map(|(i, &v)| ((i as u64 + 1) * 1000, v)).collect();
        assert_eq!(steps_to_share_of_final(&rising, 0.9, 5), Some(3000));
        // A last spike moves a one-window level (to 1.0: first met at 5000), not the averaged one.
        let mut spiky = rising.clone();
        spiky.push((10000, 1.0));
        assert_eq!(steps_to_share_of_final(&spiky, 0.9, 1), Some(5000));
        assert_eq!(steps_to_share_of_final(&spiky, 0.9, 5), Some(3000));
        assert_eq!(steps_to_share_of_final(&rising[..4], 0.9, 5), None);

        let rows = vec![row(10, "milk", 3, 0, 0.9, Some(10000)), row(10, "milk", 3, 1, 0.9, Some(10000)), row(15, "milk", 3, 0, 0.9, Some(10000))];
        let mut a = build(&rows, &[]).unwrap();
        let late: Vec<(u64, f64)> = rising.iter().map(|&(s, v)| (s + 2000, v)).collect();
        let curves = vec![
            CellCurve { grid: 10, seed: 0, points: rising.clone() },
            CellCurve { grid: 10, seed: 1, points: late },
            // An unfinished seed the CSV does not have: left out.
            CellCurve { grid: 10, seed: 2, points: vec![(1000, 0.9); 5] },
        ];
        a.attach_training_curves(&curves);
        assert_eq!(a.training[0].train_steps_to_90pct_of_final, Some(4000.0));
        // Grid 15's seed has no curve: no figure rather than a partial one.
        assert_eq!(a.training[1].train_steps_to_90pct_of_final, None);
        assert!(markdown(&a).contains("| 10×10 | 2 | 60000 | 15 | 10000 | 4000 | — |"), "{}", markdown(&a));
    }

    #[test]
    fn mixed_algorithms_or_no_pfr_rows_are_refused() {
        let mut rows = vec![row(10, "milk", 3, 0, 0.9, None), row(15, "milk", 3, 0, 0.9, None)];
        rows[1].algorithm = "td3".into();
        let e = build(&rows, &[]).unwrap_err().to_string();
        assert!(e.contains("mixes algorithms"), "{e}");
        rows.iter_mut().for_each(|r| r.representation = "epr".into());
        let e = build(&rows, &[]).unwrap_err().to_string();
        assert!(e.contains("no PFR rows"), "{e}");
    }
}
