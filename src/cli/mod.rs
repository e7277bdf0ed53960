//! The command line: one subcommand per job; each resolves the config, then calls the library.
mod baseline;
mod bench;
mod demo;
mod episode;
mod eval;
mod handover;
mod oracle;
mod plot;
mod render;
mod report;
mod scenes;
mod sweep;
mod task_check;
mod train;

use crate::config::Config;
use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(name = "safethrow", version, about = "MuJoCo-backed trainer for robots that learn to throw objects safely")]
pub struct Cli {
    /// JSON config (configs/*.json); defaults apply to every key it leaves out.
    #[arg(long, global = true)]
    config: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Throw the demonstration kernel at random scenes for every object and obstacle count.
    Baseline(baseline::Args),
    /// One throw in one scene, scored.
    Episode(episode::Args),
    /// Search each scene for a safe successful throw and report the solvable fraction.
    Oracle(oracle::Args),
    /// How hard a task preset is before training: a random action, the kernel, the oracle and
    /// the noise ceiling (the oracle's throw under the execution errors) per obstacle count.
    TaskCheck(task_check::Args),
    /// Benchmarks.
    Bench {
        #[command(subcommand)]
        what: bench::What,
    },
    /// Pictures.
    Render {
        #[command(subcommand)]
        what: render::What,
    },
    /// The demonstration: synthesize the shipped one, or fit and show its kernel.
    Demo {
        #[command(subcommand)]
        what: demo::What,
    },
    /// Train a policy (SAC, TD3 or DDPG on EPR or PFR) with a pool of simulation workers.
    Train(train::Args),
    /// Evaluate a trained policy per object and obstacle count on held-out scenes.
    Eval(eval::Args),
    /// Throw or hand over by the critic's value: ROC on validation scenes, a threshold for a
    /// stated recall, its effect on test scenes per obstacle count, the oracle beside it.
    Handover(handover::Args),
    /// How many obstacles the scene sampler places reliably, per count and obstacle size.
    Scenes(scenes::Args),
    /// Batch experiments from a sweep file (configs/sweeps/*.json).
    Sweep {
        #[command(subcommand)]
        what: sweep::What,
    },
    /// The paper's tables from collected sweep results.
    Report {
        #[command(subcommand)]
        what: report::What,
    },
    /// Draw a run's learning curve (training and evaluation success, reward) as a PNG.
    Plot(plot::Args),
    /// Print the resolved configuration (file + defaults) as JSON.
    Config,
}

/// The command line's definition (subcommands and flags), for checks of the docs against it.
pub fn definition() -> clap::Command {
    <Cli as clap::CommandFactory>::command()
}

/// An error and its causes on one line, as the CLI prints it: a cause whose text the message
/// before it already holds is left out (an I/O error wrapped by a library repeats its source),
/// and line breaks inside a message become "; ".
pub fn error_line(err: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        let text = text.trim();
        if text.is_empty() || out.contains(text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(text);
    }
    out.lines().map(str::trim).filter(|l| !l.is_empty()).collect::<Vec<_>>().join("; ")
}

/// clap's own message is its first line with the indented lines that finish it (the missing
/// arguments' names); the usage block after it is left out.
fn one_line(e: &clap::Error) -> anyhow::Error {
    let text = e.to_string();
    let mut lines = text.lines();
    let mut first = lines.next().unwrap_or("invalid arguments").trim_start_matches("error: ").to_string();
    for l in lines.take_while(|l| l.starts_with(char::is_whitespace) && !l.trim().is_empty()) {
        first.push(' ');
        first.push_str(l.trim());
    }
    anyhow::anyhow!("{first} (see --help)")
}

/// The configuration `safethrow <argv…>` would train a new run with, when argv is a `train`
/// command (what `train --print-config` prints); an error for any other command.
pub fn train_config<I: IntoIterator<Item = String>>(argv: I) -> Result<Config> {
    let cli = Cli::try_parse_from(std::iter::once("safethrow".to_string()).chain(argv)).map_err(|e| one_line(&e))?;
    let Command::Train(args) = cli.command else { anyhow::bail!("not a train command") };
    train::resolve(Config::load(cli.config.as_deref())?, &args)
}

pub fn run() -> Result<()> {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => e.exit(), // --help, --version
        Err(e) => return Err(one_line(&e)),
    };
    let cfg = Config::load(cli.config.as_deref())?;
    match cli.command {
        Command::Baseline(a) => baseline::run(cfg, a),
        Command::Episode(a) => episode::run(cfg, a),
        Command::Oracle(a) => oracle::run(cfg, a),
        Command::TaskCheck(a) => task_check::run(cfg, a),
        Command::Bench { what } => bench::run(cfg, what),
        Command::Render { what } => render::run(cfg, what),
        Command::Demo { what } => demo::run(cfg, what),
        Command::Train(a) => train::run(cfg, a),
        Command::Eval(a) => eval::run(cfg, a),
        Command::Handover(a) => handover::run(cfg, a),
        Command::Plot(a) => plot::run(cfg, a),
        Command::Scenes(a) => scenes::run(cfg, a),
        Command::Sweep { what } => sweep::run(cfg, what),
        Command::Report { what } => report::run(cfg, what),
        Command::Config => print_json(&cfg),
    }
}

/// Writes one line to stdout, returning the error instead of panicking (println! panics when
/// stdout is a closed pipe, e.g. `safethrow … | head -1`).
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*).map_err(anyhow::Error::from)
    }};
}
pub(crate) use say;

/// Prints a value as pretty JSON on stdout.
/// An `--obstacles` list of counts ("0,1,3,5"); a value that is not a count is named.
fn parse_counts(list: &str) -> Result<Vec<usize>> {
    list.split(',').map(|s| s.trim().parse::<usize>().with_context(|| format!("--obstacles: '{s}' is not a count"))).collect()
}

fn print_json<T: serde::Serialize>(value: &T) -> Result<()> {
    say!("{}", serde_json::to_string_pretty(value)?)
}
