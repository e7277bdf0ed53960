//! `safethrow report …`: the paper's tables from a sweep's collected results.
use super::say;
use crate::config::Config;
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
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn run(_cfg: Config, what: What) -> Result<()> {
    match what {
        What::Table1 { csv, paper, baseline, oracle, out } => {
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
            let filled = t.entries.iter().filter(|e| e.ours.is_some()).count();
            say!("Table I: {filled} of {} entries from {} rows; table1.md, table1.csv and table1.png in {}", t.entries.len(), rows.len(), out.display())
        }
    }
}
