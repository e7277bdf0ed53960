//! `safethrow report …`: the paper's tables from a sweep's collected results.
use super::say;
use crate::config::Config;
use crate::experiments::grid_ablation::CellCurve;
use crate::experiments::table1;
use anyhow::{Context, Result};
use std::path::PathBuf;

#[derive(clap::Subcommand, Debug)]
pub enum What {
    /// Table I in the paper's layout (table1.md, table1.csv, table1.png: ours minus the paper)
    /// from `sweep collect`'s CSV, with the kernel's and the oracle's numbers beside.
    Table1 {
        /// The CSV `safethrow sweep collect` wrote.
        #[arg(long)]
        csv: PathBuf,
        #[arg(long, default_value = "configs/paper/table1.csv")]
        paper: PathBuf,
        /// `safethrow baseline`'s summary (the kernel's success per count).
        #[arg(long, default_value = "results/baseline/summary.csv")]
        baseline: PathBuf,
        /// Folder of `safethrow oracle --json` outputs named milk_k{K}.json.
        #[arg(long, default_value = "results/oracle")]
        oracle: PathBuf,
        /// The sweep file: also draw each configuration's validation curve (mean and band over
        /// seeds) from its cells' eval.csv into OUT/curves/.
        #[arg(long)]
        sweep: Option<PathBuf>,
        #[arg(long)]
        out: PathBuf,
    },
    /// The PFR grid ablation (grid.md, grid.csv, success_vs_grid.png, validation_curves.png,
    /// training_curves.png) from `sweep collect`'s CSV of a sweep over grids, with the paper's
    /// numbers beside.
    Grid {
        /// The CSV `safethrow sweep collect` wrote.
        #[arg(long)]
        csv: PathBuf,
        #[arg(long, default_value = "configs/paper/grid_ablation.csv")]
        paper: PathBuf,
        /// The sweep file: its cells' validation curves (eval.csv) go on one plot, their training
        /// throws' success (progress.csv) on another.
        #[arg(long)]
        sweep: PathBuf,
        /// The obstacle count success_vs_grid.png is drawn at (the paper's: 3).
        #[arg(long, default_value_t = 3)]
        obstacles: usize,
        #[arg(long)]
        out: PathBuf,
    },
    /// The paper's claims (SAC against TD3 and DDPG, PFR against EPR, success against obstacle
    /// count, finer grids) per entry, with the seed range and pooled 95 % intervals: claims.md.
    Claims {
        /// Table I's CSV from `safethrow sweep collect`.
        #[arg(long)]
        csv: PathBuf,
        /// The grid ablation's collected CSV, for the grid claim: every pair of its grids,
        /// the coarsest against the finest first.
        #[arg(long)]
        grid_csv: Option<PathBuf>,
        /// A remedy column's collected CSV: its rows take the place of every algorithm it holds
        /// (that algorithm's other rows are dropped), and a first section compares them with the
        /// rows they replace.
        #[arg(long)]
        substitute: Option<PathBuf>,
        /// What the substituted cells are called in the report (e.g. "SAC, entropy init 0.05").
        #[arg(long, default_value = "substituted", requires = "substitute")]
        substitute_name: String,
        /// A heading naming the task preset the cells were trained on.
        #[arg(long, default_value = "the default task")]
        title: String,
        /// The markdown file to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Table I of two task presets side by side (a markdown file), each with its task check's
    /// random action, kernel, oracle and noise ceiling per count.
    Presets {
        /// The first preset's `sweep collect` CSV.
        #[arg(long, default_value = "results/table1/collect.csv")]
        left: PathBuf,
        /// Its `safethrow task-check` task_check.json.
        #[arg(long, default_value = "results/lab_workspace/task_check_default/task_check.json")]
        left_check: PathBuf,
        #[arg(long, default_value = "default task")]
        left_name: String,
        /// The second preset's `sweep collect` CSV.
        #[arg(long, default_value = "results/table1_lab/collect.csv")]
        right: PathBuf,
        #[arg(long, default_value = "results/lab_workspace/task_check/task_check.json")]
        right_check: PathBuf,
        #[arg(long, default_value = "lab workspace")]
        right_name: String,
        /// The markdown file to write.
        #[arg(long)]
        out: PathBuf,
        /// With --right-grid: the presets' grid-ablation sweeps (their `sweep collect` CSVs),
        /// side by side in a second file beside OUT (OUT with `_grid` before its extension).
        #[arg(long, requires = "right_grid")]
        left_grid: Option<PathBuf>,
        #[arg(long, requires = "left_grid")]
        right_grid: Option<PathBuf>,
    },
    /// The saturation diagnosis (diagnosis.md, diagnosis.csv) from short runs laid out as
    /// RUNS/<variant>/<algo>-s<seed>/ and SB3's checks as SB3/<variant>/<algo>-s<seed>.jsonl.
    Saturation {
        #[arg(long, default_value = "results/saturation/runs")]
        runs: PathBuf,
        #[arg(long, default_value = "results/saturation/sb3")]
        sb3: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// Success against each error source's level (a CSV of source,level,success,ci95_lo,ci95_hi
    /// with levels as multiples of the cited value; scripts/table2_sim.sh writes one) as a PNG.
    Levels {
        #[arg(long)]
        csv: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value = "success against error level")]
        title: String,
    },
}

/// One PNG per configuration (a cell id without its seed) from the cells' validation curves.
fn seed_curves(sweep: &std::path::Path, out: &std::path::Path) -> Result<usize> {
    use crate::pipeline::run_log::{EVAL, EvalRow, read_csv};
    let spec = crate::experiments::sweep::SweepSpec::load(&Config::locate(sweep))?;
    let folder = Config::locate(&spec.out);
    let mut groups: std::collections::BTreeMap<String, Vec<Vec<EvalRow>>> = std::collections::BTreeMap::new();
    for cell in spec.cells() {
        let config = cell.id.rsplit_once("-s").map_or(cell.id.clone(), |(head, _)| head.to_string());
        if let Ok(rows) = read_csv::<EvalRow>(&folder.join(&cell.id).join(EVAL))
            && !rows.is_empty()
        {
            groups.entry(config).or_default().push(rows);
        }
    }
    let dir = out.join("curves");
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    for (config, seeds) in &groups {
        let title = format!("{config}  validation success");
        crate::report::learning_curve::plot_seed_band(seeds, &title, &dir.join(format!("{config}.png"))).with_context(|| format!("curves of {config}"))?;
    }
    Ok(groups.len())
}

/// Each started cell of a sweep over grids with a non-empty `file` (eval.csv: validation
/// success; progress.csv: the training throws'), as (step, success) points of its grid and seed.
fn grid_curves<T: for<'de> serde::Deserialize<'de>>(sweep: &std::path::Path, file: &str, point: impl Fn(&T) -> (u64, f64)) -> Result<Vec<CellCurve>> {
    let spec = crate::experiments::sweep::SweepSpec::load(&Config::locate(sweep))?;
    let folder = Config::locate(&spec.out);
    let mut curves = Vec::new();
    for cell in spec.cells() {
        let (Some(grid), Ok(rows)) = (cell.grid, crate::pipeline::run_log::read_csv::<T>(&folder.join(&cell.id).join(file))) else { continue };
        if !rows.is_empty() {
            curves.push(CellCurve { grid, seed: cell.seed, points: rows.iter().map(&point).collect() });
        }
    }
    anyhow::ensure!(!curves.is_empty(), "no cell of {} with a grid has a {file} yet", sweep.display());
    Ok(curves)
}

/// Curves as a plot draws them, named "grid M s<seed>".
fn named(curves: &[CellCurve]) -> Vec<(String, Vec<(f64, f64)>)> {
    curves.iter().map(|c| (format!("grid {} s{}", c.grid, c.seed), c.points.iter().map(|&(x, y)| (x as f64, y)).collect())).collect()
}

/// The line a report ends with: the command that made it and the commit the binary was built from.
fn made_by(command: &str) -> String {
    format!("Made by `{command}` at commit {}.", crate::experiments::sweep::source_commit())
}

pub fn run(_cfg: Config, what: What) -> Result<()> {
    match what {
        What::Table1 { csv, paper, baseline, oracle, sweep, out } => {
            let rows = table1::read_collected(&csv)?;
            let paper = crate::experiments::sweep::paper_table(&Config::locate(&paper))?;
            let mut t = table1::build(&rows, &paper);
            let baseline = Config::locate(&baseline);
            if baseline.exists() {
                t.kernel = table1::read_kernel(&baseline)?;
            }
            let oracle = Config::locate(&oracle);
            if oracle.is_dir() {
                t.oracle = table1::read_oracle(&oracle)?;
            }
            std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
            let md = table1::markdown(&t);
            crate::pipeline::atomic_file::replace_atomically(&out.join("table1.md"), |tmp| Ok(std::fs::write(tmp, &md)?))?;
            table1::write_csv(&t, &out.join("table1.csv"))?;
            crate::report::heatmap::write_table1_png(&t, &out.join("table1.png"))?;
            let failures = crate::experiments::failures::markdown(&crate::experiments::failures::tally(&crate::experiments::failures::read(&csv)?));
            crate::pipeline::atomic_file::replace_atomically(&out.join("failures.md"), |tmp| Ok(std::fs::write(tmp, &failures)?))?;
            let filled = t.entries.iter().filter(|e| e.ours.is_some()).count();
            say!("Table I: {filled} of {} entries from {} rows; table1.md, table1.csv, table1.png and failures.md in {}", t.entries.len(), rows.len(), out.display())?;
            if let Some(sweep) = sweep {
                let n = seed_curves(&sweep, &out)?;
                say!("learning curves of {n} configurations in {}", out.join("curves").display())?;
            }
            Ok(())
        }
        What::Grid { csv, paper, sweep, obstacles, out } => {
            use crate::experiments::grid_ablation as ga;
            use crate::pipeline::run_log::{EVAL, EvalRow, PROGRESS, ProgressRow};
            let mut a = ga::build(&ga::read_collected(&csv)?, &ga::read_paper(&Config::locate(&paper))?)?;
            if !a.counts().contains(&obstacles) {
                anyhow::bail!("--obstacles {obstacles}: the CSV has counts {:?}", a.counts());
            }
            let training = grid_curves(&sweep, PROGRESS, |r: &ProgressRow| (r.step, r.success_rate))?;
            a.attach_training_curves(&training);
            std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
            let command = format!("safethrow report grid --csv {} --sweep {} --paper {} --obstacles {obstacles} --out {}", csv.display(), sweep.display(), paper.display(), out.display());
            let md = format!("{}\n{}\n", ga::markdown(&a), made_by(&command));
            crate::pipeline::atomic_file::replace_atomically(&out.join("grid.md"), |tmp| Ok(std::fs::write(tmp, &md)?))?;
            ga::write_csv(&a, &out.join("grid.csv"))?;
            let title = format!("{}-PFR test success against grid side, {obstacles} obstacles", a.algorithm.to_uppercase());
            crate::report::level_plot::plot_series(&ga::success_series(&a, obstacles), &title, "grid side M", &out.join("success_vs_grid.png"))?;
            let validation = grid_curves(&sweep, EVAL, |r: &EvalRow| (r.step, r.success_rate))?;
            let title = format!("{}-PFR validation success per grid", a.algorithm.to_uppercase());
            crate::report::learning_curve::plot_validation_curves(&named(&validation), &title, &out.join("validation_curves.png"))?;
            let title = format!("{}-PFR success of the exploring training throws per grid", a.algorithm.to_uppercase());
            crate::report::learning_curve::plot_validation_curves(&named(&training), &title, &out.join("training_curves.png"))?;
            say!(
                "grid ablation: grids {:?}, {} points; grid.md, grid.csv, success_vs_grid.png, validation_curves.png and training_curves.png in {}",
                a.grids(),
                a.points.len(),
                out.display()
            )
        }
        What::Saturation { runs, sb3, out } => {
            use crate::experiments::saturation as sat;
            let mut points = sat::read_ours(&runs)?;
            if sb3.is_dir() {
                points.extend(sat::read_sb3(&sb3)?);
            }
            anyhow::ensure!(!points.is_empty(), "no runs with an eval.csv under {}", runs.display());
            std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
            crate::pipeline::atomic_file::write_csv_rows(&out.join("diagnosis.csv"), &points)?;
            let provenance = format!(
                "Made by `safethrow report saturation --runs {} --sb3 {} --out {}` (runs: `bash scripts/saturation_diagnosis.sh`; SB3: `bash scripts/sb3_saturation.sh`) at commit {}.",
                runs.display(),
                sb3.display(),
                out.display(),
                crate::experiments::sweep::source_commit()
            );
            let md = crate::experiments::saturation::markdown(&points, &provenance);
            crate::pipeline::atomic_file::replace_atomically(&out.join("diagnosis.md"), |tmp| Ok(std::fs::write(tmp, &md)?))?;
            say!("{} points; diagnosis.md and diagnosis.csv in {}", points.len(), out.display())
        }
        What::Claims { csv, grid_csv, substitute, substitute_name, title, out } => {
            use crate::experiments::claims;
            let mut rows = table1::read_collected(&csv)?;
            let grid = grid_csv.as_deref().map(table1::read_collected).transpose()?;
            let mut found = Vec::new();
            let mut flags = grid_csv.as_ref().map(|g| format!(" --grid-csv {}", g.display())).unwrap_or_default();
            if let Some(path) = &substitute {
                let swap = table1::read_collected(path)?;
                found.push(claims::versus(&rows, &swap, &substitute_name));
                rows = claims::substitute(&rows, &swap);
                flags += &format!(" --substitute {} --substitute-name \"{substitute_name}\"", path.display());
            }
            found.extend(claims::claims(&rows, grid.as_deref()));
            let mut md = claims::markdown(&found, &title);
            md += &made_by(&format!("safethrow report claims --csv {}{flags} --title \"{title}\" --out {}", csv.display(), out.display()));
            md.push('\n');
            crate::pipeline::atomic_file::replace_atomically(&out, |tmp| Ok(std::fs::write(tmp, &md)?))?;
            for c in &found {
                let (seeds, _) = claims::tally(c);
                say!("\"{}\" ({} vs {}): {} entries; beyond the seed range {} ahead in {}, {} in {}, unresolved {}", c.text, c.a, c.b, c.comparisons.len(), c.a, seeds[0], c.b, seeds[1], seeds[2])?;
            }
            say!("claims.md: {}", out.display())
        }
        What::Presets { left, left_check, left_name, right, right_check, right_name, out, left_grid, right_grid } => {
            use crate::experiments::presets::{Preset, markdown, read_task_check};
            let load = |name: String, csv: &PathBuf, check: &PathBuf| -> Result<Preset> { Ok(Preset { name, rows: table1::read_collected(csv)?, check: read_task_check(check)? }) };
            let (l, r) = (load(left_name, &left, &left_check)?, load(right_name, &right, &right_check)?);
            let mut md = markdown(&l, &r);
            let command = format!(
                "safethrow report presets --left {} --left-check {} --right {} --right-check {} --out {}",
                left.display(),
                left_check.display(),
                right.display(),
                right_check.display(),
                out.display()
            );
            md += &format!("\n{}\n", made_by(&command));
            crate::pipeline::atomic_file::replace_atomically(&out, |tmp| Ok(std::fs::write(tmp, &md)?))?;
            if let (Some(lg), Some(rg)) = (&left_grid, &right_grid) {
                use crate::experiments::grid_ablation::read_collected;
                let (lrows, rrows) = (read_collected(lg)?, read_collected(rg)?);
                let mut gmd = crate::experiments::presets::grid_markdown((&l, &lrows), (&r, &rrows));
                gmd += &format!("\n{}\n", made_by(&format!("safethrow report presets ... --left-grid {} --right-grid {}", lg.display(), rg.display())));
                let grid_out = out.with_file_name(format!("{}_grid.md", out.file_stem().and_then(|s| s.to_str()).unwrap_or("presets")));
                crate::pipeline::atomic_file::replace_atomically(&grid_out, |tmp| Ok(std::fs::write(tmp, &gmd)?))?;
                say!("both presets' grid ablations side by side in {}", grid_out.display())?;
            }
            say!("both presets side by side in {}", out.display())
        }
        What::Levels { csv, out, title } => {
            let series = crate::experiments::levels::read_levels(&csv)?;
            crate::report::level_plot::plot_levels(&series, &title, &out)?;
            say!("{} sources drawn to {}", series.len(), out.display())
        }
    }
}
