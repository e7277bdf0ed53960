//! `safethrow report claims`: the paper's claims read from collected cells. Each claim is a
//! comparison of two settings at many entries (object × obstacle count, and algorithm or
//! representation where they are not the factor): for each entry the difference of the seed
//! means, whether it exceeds the seed range (every seed of one side above every seed of the
//! other) and whether the pooled 95 % intervals (all seeds' test throws together) are apart.
//! A claim is only as resolved as its entries: the report counts them per direction.
use super::table1::{COUNTS, CollectedRow, OBJECTS};
use crate::pipeline::stats::wilson95;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// One side of a comparison at one entry: its seeds' success and the pooled interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Side {
    pub mean: f64,
    pub min: f64,
    pub max: f64,
    pub seeds: usize,
    pub ci95: [f64; 2],
}

#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// What is held fixed (e.g. "epr, milk, 3 obstacles").
    pub entry: String,
    pub a: Side,
    pub b: Side,
}

impl Comparison {
    pub fn diff(&self) -> f64 {
        self.a.mean - self.b.mean
    }

    /// Whether both sides have a seed range (two seeds or more): one seed against one says
    /// nothing of how far seeds spread, so it resolves nothing by seeds.
    pub fn has_seed_ranges(&self) -> bool {
        self.a.seeds >= 2 && self.b.seeds >= 2
    }

    /// +1 when every seed of a is above every seed of b, −1 the other way, 0 when they overlap
    /// or a side has a single seed.
    pub fn beyond_seeds(&self) -> i8 {
        if !self.has_seed_ranges() {
            0
        } else if self.a.min > self.b.max {
            1
        } else if self.b.min > self.a.max {
            -1
        } else {
            0
        }
    }

    /// The same for the pooled 95 % intervals.
    pub fn beyond_intervals(&self) -> i8 {
        if self.a.ci95[0] > self.b.ci95[1] {
            1
        } else if self.b.ci95[0] > self.a.ci95[1] {
            -1
        } else {
            0
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Claim {
    pub text: &'static str,
    pub a: String,
    pub b: String,
    pub comparisons: Vec<Comparison>,
}

/// A setting's rows: what the grouping key leaves free are the seeds.
type Key = (String, String, Option<usize>, String, usize);

fn key(r: &CollectedRow) -> Key {
    (r.algorithm.clone(), r.representation.clone(), r.grid, r.object.clone(), r.obstacles)
}

fn side(rows: &[&CollectedRow]) -> Option<Side> {
    if rows.is_empty() {
        return None;
    }
    let s: Vec<f64> = rows.iter().map(|r| r.success_rate).collect();
    let episodes: usize = rows.iter().map(|r| r.episodes.unwrap_or(0)).sum();
    let successes: usize = rows.iter().map(|r| (r.success_rate * r.episodes.unwrap_or(0) as f64).round() as usize).sum();
    Some(Side {
        mean: s.iter().sum::<f64>() / s.len() as f64,
        min: s.iter().copied().fold(f64::INFINITY, f64::min),
        max: s.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        seeds: s.len(),
        ci95: if episodes == 0 { [0.0, 1.0] } else { wilson95(successes, episodes) },
    })
}

struct Index<'a> {
    by: BTreeMap<Key, Vec<&'a CollectedRow>>,
}

impl<'a> Index<'a> {
    fn new(rows: &'a [CollectedRow]) -> Self {
        let mut by: BTreeMap<Key, Vec<&CollectedRow>> = BTreeMap::new();
        for r in rows {
            by.entry(key(r)).or_default().push(r);
        }
        Self { by }
    }

    /// The rows of (algorithm, representation, any grid unless given, object, count).
    fn side(&self, algo: &str, repr: &str, grid: Option<usize>, object: &str, k: usize) -> Option<Side> {
        let rows: Vec<&CollectedRow> = self
            .by
            .iter()
            .filter(|((a, r, g, o, n), _)| a == algo && r == repr && (grid.is_none() || *g == grid) && o == object && *n == k)
            .flat_map(|(_, v)| v.iter().copied())
            .collect();
        side(&rows)
    }

    fn grids(&self) -> Vec<usize> {
        let mut g: Vec<usize> = self.by.keys().filter_map(|k| k.2).collect();
        g.sort_unstable();
        g.dedup();
        g
    }
}

fn push(out: &mut Vec<Comparison>, entry: String, a: Option<Side>, b: Option<Side>) {
    if let (Some(a), Some(b)) = (a, b) {
        out.push(Comparison { entry, a, b });
    }
}

/// The paper's claims that Table I's cells decide, and the grid claim when `grid_rows` are given.
pub fn claims(table1: &[CollectedRow], grid_rows: Option<&[CollectedRow]>) -> Vec<Claim> {
    let t = Index::new(table1);
    let mut out = Vec::new();
    for rival in ["td3", "ddpg"] {
        let mut c = Vec::new();
        for repr in ["epr", "pfr"] {
            for object in OBJECTS {
                for k in COUNTS {
                    push(&mut c, format!("{repr}, {object}, {k} obstacles"), t.side("sac", repr, None, object, k), t.side(rival, repr, None, object, k));
                }
            }
        }
        out.push(Claim { text: "SAC outperforms TD3 and DDPG", a: "sac".into(), b: rival.into(), comparisons: c });
    }
    let mut c = Vec::new();
    for algo in ["sac", "td3", "ddpg"] {
        for object in OBJECTS {
            for k in COUNTS {
                push(&mut c, format!("{algo}, {object}, {k} obstacles"), t.side(algo, "pfr", None, object, k), t.side(algo, "epr", None, object, k));
            }
        }
    }
    out.push(Claim { text: "PFR often surpasses EPR", a: "pfr".into(), b: "epr".into(), comparisons: c });
    let mut c = Vec::new();
    for algo in ["sac", "td3", "ddpg"] {
        for repr in ["epr", "pfr"] {
            for object in OBJECTS {
                push(&mut c, format!("{algo}-{repr}, {object}"), t.side(algo, repr, None, object, 0), t.side(algo, repr, None, object, 5));
            }
        }
    }
    out.push(Claim { text: "success falls as obstacles are added", a: "0 obstacles".into(), b: "5 obstacles".into(), comparisons: c });
    if let Some(rows) = grid_rows {
        let g = Index::new(rows);
        for (coarse, fine) in grid_pairs(&g.grids()) {
            let mut c = Vec::new();
            for object in OBJECTS {
                for k in COUNTS {
                    push(&mut c, format!("sac-pfr, {object}, {k} obstacles"), g.side("sac", "pfr", Some(fine), object, k), g.side("sac", "pfr", Some(coarse), object, k));
                }
            }
            out.push(Claim { text: "finer grids do better", a: format!("grid {fine}"), b: format!("grid {coarse}"), comparisons: c });
        }
    }
    out
}

/// Every (coarser, finer) pair of the sorted grids, the coarsest against the finest first (the
/// claim's widest reach), then each finer grid against each coarser one, coarse grids first.
fn grid_pairs(grids: &[usize]) -> Vec<(usize, usize)> {
    let (Some(&coarsest), Some(&finest)) = (grids.first(), grids.last()) else { return Vec::new() };
    if coarsest == finest {
        return Vec::new();
    }
    let mut pairs = vec![(coarsest, finest)];
    for (i, &c) in grids.iter().enumerate() {
        pairs.extend(grids[i + 1..].iter().map(|&f| (c, f)).filter(|&p| p != (coarsest, finest)));
    }
    pairs
}

/// Table I's rows with every algorithm that `swap` holds taken from `swap` instead (a remedy
/// column in that algorithm's place): its other rows are dropped, not mixed with the remedy's, so
/// an entry the remedy has no cells for is simply absent from the claims.
pub fn substitute(table1: &[CollectedRow], swap: &[CollectedRow]) -> Vec<CollectedRow> {
    let replaced: std::collections::BTreeSet<&str> = swap.iter().map(|r| r.algorithm.as_str()).collect();
    table1.iter().filter(|r| !replaced.contains(r.algorithm.as_str())).chain(swap).cloned().collect()
}

/// `swap`'s rows against the Table I rows of the same setting, at every entry both have, in
/// Table I's order (setting, object, count).
pub fn versus(table1: &[CollectedRow], swap: &[CollectedRow], swap_name: &str) -> Claim {
    let (t, s) = (Index::new(table1), Index::new(swap));
    let settings: std::collections::BTreeSet<(&str, &str, Option<usize>)> = s.by.keys().map(|(a, r, g, _, _)| (a.as_str(), r.as_str(), *g)).collect();
    let mut c = Vec::new();
    for (algo, repr, grid) in settings {
        let name = format!("{algo}-{repr}{}", grid.map(|g| g.to_string()).unwrap_or_default());
        for object in OBJECTS {
            for k in COUNTS {
                push(&mut c, format!("{name}, {object}, {k} obstacles"), s.side(algo, repr, grid, object, k), t.side(algo, repr, grid, object, k));
            }
        }
    }
    Claim { text: "the substituted cells against the Table I cells they replace", a: swap_name.into(), b: "Table I".into(), comparisons: c }
}

/// How a claim's entries split: (a ahead beyond the seed range, b ahead beyond it, within it),
/// and the same by the pooled intervals.
pub fn tally(c: &Claim) -> ([usize; 3], [usize; 3]) {
    let count = |f: &dyn Fn(&Comparison) -> i8| {
        let v: Vec<i8> = c.comparisons.iter().map(f).collect();
        [v.iter().filter(|&&x| x > 0).count(), v.iter().filter(|&&x| x < 0).count(), v.iter().filter(|&&x| x == 0).count()]
    };
    (count(&|x| x.beyond_seeds()), count(&|x| x.beyond_intervals()))
}

pub fn markdown(claims: &[Claim], title: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# The paper's claims: {title}\n");
    let _ = writeln!(
        s,
        "Per entry: the difference of the seed means (a − b), whether every seed of one side is above every seed of the other (\"seeds\"), and whether the pooled 95 % Wilson intervals of all seeds' test throws are apart (\"95 %\"). `a` / `b` ahead: resolved in that direction; `—`: not resolved; `1 seed`: a side has a single seed, so no seed range (unresolved).\n"
    );
    let mark = |v: i8, a: &str, b: &str| match v {
        1 => a.to_string(),
        -1 => b.to_string(),
        _ => "—".to_string(),
    };
    for c in claims {
        let (seeds, ci) = tally(c);
        let _ = writeln!(s, "## \"{}\": {} against {}\n", c.text, c.a, c.b);
        let _ = writeln!(
            s,
            "{} entries. Beyond the seed range: {} ahead in {}, {} ahead in {}, unresolved in {}. Beyond the 95 % intervals: {} ahead in {}, {} ahead in {}, unresolved in {}.\n",
            c.comparisons.len(),
            c.a,
            seeds[0],
            c.b,
            seeds[1],
            seeds[2],
            c.a,
            ci[0],
            c.b,
            ci[1],
            ci[2]
        );
        if c.comparisons.is_empty() {
            continue;
        }
        let _ = writeln!(s, "| entry | {} (seeds: mean [min–max]) | {} | a − b | seeds | 95 % |", c.a, c.b);
        let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- |");
        let side = |x: &Side| format!("{:.3} [{:.3}–{:.3}] ({})", x.mean, x.min, x.max, x.seeds);
        let seed_mark = |x: &Comparison| if x.has_seed_ranges() { mark(x.beyond_seeds(), &c.a, &c.b) } else { "1 seed".to_string() };
        for x in &c.comparisons {
            let _ = writeln!(s, "| {} | {} | {} | {:+.3} | {} | {} |", x.entry, side(&x.a), side(&x.b), x.diff(), seed_mark(x), mark(x.beyond_intervals(), &c.a, &c.b));
        }
        let _ = writeln!(s);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(algo: &str, repr: &str, k: usize, seed_success: f64) -> CollectedRow {
        CollectedRow {
            algorithm: algo.into(),
            representation: repr.into(),
            object: "milk".into(),
            obstacles: k,
            steps: 1,
            success_rate: seed_success,
            cell: None,
            policy: None,
            at_edge: None,
            grid: (repr == "pfr").then_some(15),
            episodes: Some(500),
        }
    }

    #[test]
    fn an_entry_is_resolved_only_when_the_seeds_are_apart() {
        // SAC 0.95–0.97 against TD3 0.80–0.85 at 3 obstacles: apart. At 5: overlapping seeds.
        let rows = [
            row("sac", "epr", 3, 0.95), row("sac", "epr", 3, 0.97), row("td3", "epr", 3, 0.80), row("td3", "epr", 3, 0.85),
            row("sac", "epr", 5, 0.90), row("sac", "epr", 5, 0.70), row("td3", "epr", 5, 0.80), row("td3", "epr", 5, 0.82),
        ];
        let c = &claims(&rows, None)[0];
        assert_eq!(c.comparisons.len(), 2);
        let at3 = c.comparisons.iter().find(|x| x.entry.contains("3 obstacles")).unwrap();
        assert!((at3.diff() - 0.135).abs() < 1e-12);
        assert_eq!((at3.beyond_seeds(), at3.beyond_intervals()), (1, 1));
        let at5 = c.comparisons.iter().find(|x| x.entry.contains("5 obstacles")).unwrap();
        assert_eq!(at5.beyond_seeds(), 0);
        assert_eq!(tally(c).0, [1, 0, 1]);
    }

    #[test]
    fn close_means_over_many_throws_can_be_apart_by_interval_but_not_by_seed() {
        let rows = [row("sac", "pfr", 0, 0.99), row("sac", "pfr", 0, 0.90), row("sac", "epr", 0, 0.80), row("sac", "epr", 0, 0.95)];
        let c = claims(&rows, None).into_iter().find(|c| c.text.starts_with("PFR")).unwrap();
        let x = &c.comparisons[0];
        assert_eq!(x.beyond_seeds(), 0, "0.90 < 0.95: the seeds overlap");
        assert_eq!(x.beyond_intervals(), 1, "1000 throws each at 0.945 against 0.875 are apart");
    }

    /// A remedy column takes its algorithm's place wholly: SAC-EPR from the remedy, no SAC-PFR
    /// (the remedy has none), TD3 untouched; and it is compared with the SAC-EPR rows it replaced.
    #[test]
    fn a_substituted_algorithm_is_read_only_from_the_remedy() {
        let table1 = [row("sac", "epr", 3, 0.80), row("sac", "epr", 3, 0.82), row("sac", "pfr", 3, 0.90), row("td3", "epr", 3, 0.85), row("td3", "pfr", 3, 0.70)];
        let remedy = [row("sac", "epr", 3, 0.95), row("sac", "epr", 3, 0.97)];
        let v = versus(&table1, &remedy, "init 0.05");
        assert_eq!(v.comparisons.len(), 1, "only the entry the remedy has");
        let x = &v.comparisons[0];
        assert_eq!((x.entry.as_str(), x.a.seeds, x.b.seeds), ("sac-epr, milk, 3 obstacles", 2, 2));
        assert!((x.diff() - 0.15).abs() < 1e-12);
        assert_eq!(x.beyond_seeds(), 1);
        let rows = substitute(&table1, &remedy);
        assert_eq!(rows.len(), 4, "SAC's three Table I rows out, the remedy's two in");
        let sac_td3 = &claims(&rows, None)[0];
        assert_eq!(sac_td3.comparisons.len(), 1, "no SAC-PFR left to compare: {:?}", sac_td3.comparisons);
        assert!((sac_td3.comparisons[0].a.mean - 0.96).abs() < 1e-12, "SAC read from the remedy");
    }

    /// A single seed has no range: 1.00 against 0.80, one seed each, is far apart by the
    /// intervals but unresolved by seeds, and the table says why.
    #[test]
    fn one_seed_a_side_resolves_nothing_by_seeds() {
        let rows = [row("sac", "epr", 3, 1.0), row("td3", "epr", 3, 0.80)];
        let c = &claims(&rows, None)[0];
        let x = &c.comparisons[0];
        assert!(!x.has_seed_ranges());
        assert_eq!((x.beyond_seeds(), x.beyond_intervals()), (0, 1));
        assert_eq!(tally(c).0, [0, 0, 1]);
        let md = markdown(std::slice::from_ref(c), "test");
        assert!(md.lines().any(|l| l.starts_with("| epr") && l.contains("| 1 seed |")), "{md}");
    }

    /// Three grids give three grid claims, 20 against 10 first, and each reads only its two grids.
    #[test]
    fn every_pair_of_grids_is_a_grid_claim() {
        let at = |grid: usize, seed_success: f64| CollectedRow { grid: Some(grid), ..row("sac", "pfr", 3, seed_success) };
        let rows = [at(10, 0.80), at(10, 0.82), at(15, 0.90), at(15, 0.92), at(20, 0.70), at(20, 0.72)];
        let grid: Vec<Claim> = claims(&[], Some(&rows)).into_iter().filter(|c| c.text.starts_with("finer")).collect();
        let pairs: Vec<(&str, &str)> = grid.iter().map(|c| (c.a.as_str(), c.b.as_str())).collect();
        assert_eq!(pairs, [("grid 20", "grid 10"), ("grid 15", "grid 10"), ("grid 20", "grid 15")]);
        let diffs: Vec<f64> = grid.iter().map(|c| c.comparisons[0].diff()).collect();
        for (d, want) in diffs.iter().zip([-0.10, 0.10, -0.20]) {
            assert!((d - want).abs() < 1e-12, "{diffs:?}");
        }
        assert!(!claims(&[], Some(&rows[..2])).iter().any(|c| c.text.starts_with("finer")), "one grid: nothing to compare");
    }
}
