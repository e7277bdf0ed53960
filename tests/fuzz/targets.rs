//! Every parser a user or a file feeds, as a fuzz target: its seeds (real files of the
//! repository) and how one input reaches it. Parsers that read a path get the input written to
//! a scratch file first, so the path they take is the one a user's file takes.
use anyhow::Result;
use safethrow::config::Config;
use safethrow::learning::net_spec::NetSpec;
use safethrow::pipeline::run_dir::read_run_config;
use safethrow::pipeline::settings::Obstacles;
use safethrow::pipeline::learner_task::input_spec;
use safethrow::pipeline::trainer::{CHECKPOINT, Trainer};
use std::path::{Path, PathBuf};

/// One input through a parser: a value (dropped) or an error.
pub type Parse = Box<dyn Fn(&[u8]) -> Result<()>>;

pub struct Target {
    pub name: &'static str,
    pub seeds: Vec<Vec<u8>>,
    pub parse: Parse,
}

/// The files under `dir` (not recursive) whose name ends with `suffix`, sorted.
fn files(dir: &str, suffix: &str) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_file() && p.to_string_lossy().ends_with(suffix)).collect())
        .unwrap_or_default();
    out.sort();
    out
}

/// A seed from a file, cut to its first `max_lines` lines (a 5000-row CSV mutates no better
/// than a 60-row one, only slower).
fn seed(path: &Path, max_lines: usize) -> Vec<u8> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("seed {}: {e}", path.display()));
    let mut end = bytes.len();
    let mut lines = 0;
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'\n' {
            lines += 1;
            if lines == max_lines {
                end = i + 1;
                break;
            }
        }
    }
    bytes[..end].to_vec()
}

fn seeds(paths: &[PathBuf], max_lines: usize) -> Vec<Vec<u8>> {
    assert!(!paths.is_empty(), "a fuzz target has no seed files");
    paths.iter().map(|p| seed(p, max_lines)).collect()
}

/// Writes `input` to `path` (in the target's scratch folder) for a parser that reads a file.
fn put(path: &Path, input: &[u8]) -> Result<()> {
    std::fs::write(path, input).map_err(|e| anyhow::anyhow!("scratch write {}: {e}", path.display()))
}

/// The seed lines of a text file in tests/fuzz/seeds, one input per line.
fn seed_lines(name: &str) -> Vec<Vec<u8>> {
    let text = std::fs::read_to_string(format!("tests/fuzz/seeds/{name}")).expect("seed file");
    text.lines().filter(|l| !l.trim().is_empty() && !l.starts_with('#')).map(|l| l.as_bytes().to_vec()).collect()
}

/// The network spec the run in `dir` saves its policy and critic with.
fn run_spec(dir: &str) -> NetSpec {
    let cfg = read_run_config(Path::new(dir)).expect("seed run config");
    let k = match cfg.train.obstacles {
        Obstacles::Fixed(k) => k,
        Obstacles::Mixed => 0,
    };
    NetSpec::new(&cfg.learner, input_spec(&cfg, cfg.train.repr, Obstacles::Fixed(k)).expect("input spec"), 4)
}

const SEED_RUNS: [&str; 4] = [
    "results/sweeps/table1/sac-epr-k3-milk-s0",
    "results/sweeps/table1/td3-epr-k1-milk-s0",
    "results/sweeps/table1/ddpg-epr-k0-milk-s0",
    "results/runs/sac_pfr15_milk_mixed",
];

/// Every target, its seeds joined by the committed corpus of earlier campaigns
/// (tests/fuzz/corpus/<target>/).
pub fn all(scratch: &Path) -> Vec<Target> {
    let mut targets = targets(scratch);
    for t in &mut targets {
        let dir = Path::new("tests/fuzz/corpus").join(t.name);
        let mut kept: Vec<PathBuf> = std::fs::read_dir(&dir).map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect()).unwrap_or_default();
        kept.sort();
        t.seeds.extend(kept.iter().filter_map(|p| std::fs::read(p).ok()));
    }
    targets
}

fn targets(scratch: &Path) -> Vec<Target> {
    let s = scratch.to_path_buf();
    let mut out = Vec::new();

    let mut config_seeds = Vec::new();
    for dir in ["configs", "configs/perturb", "configs/saturation", "configs/precision"] {
        config_seeds.extend(files(dir, ".json"));
    }
    config_seeds.extend(SEED_RUNS.iter().map(|r| Path::new(r).join("config.json")));
    let path = s.join("config.json");
    out.push(Target {
        name: "config",
        seeds: seeds(&config_seeds, usize::MAX),
        parse: Box::new(move |input| {
            put(&path, input)?;
            Config::from_file(&path).map(drop)
        }),
    });

    // A run folder's config.json, which also reads the formats of older builds.
    let run = s.join("run");
    std::fs::create_dir_all(&run).expect("scratch run folder");
    out.push(Target {
        name: "run_config",
        seeds: seeds(&SEED_RUNS.iter().map(|r| Path::new(r).join("config.json")).collect::<Vec<_>>(), usize::MAX),
        parse: Box::new(move |input| {
            put(&run.join("config.json"), input)?;
            read_run_config(&run).map(drop)
        }),
    });

    // `safethrow train …` flags over a config file: the configuration a run would get.
    out.push(Target {
        name: "train_args",
        seeds: seed_lines("train_args.txt"),
        parse: Box::new(|input| {
            let argv = String::from_utf8_lossy(input).split_whitespace().map(str::to_string).collect::<Vec<_>>();
            safethrow::cli::train_config(argv).map(drop)
        }),
    });

    let path = s.join("sweep.json");
    out.push(Target {
        name: "sweep",
        seeds: seeds(&files("configs/sweeps", ".json"), usize::MAX),
        parse: Box::new(move |input| {
            put(&path, input)?;
            let spec = safethrow::experiments::sweep::SweepSpec::load(&path)?;
            for cell in spec.cells() {
                spec.cell_hash(&cell)?;
            }
            Ok(())
        }),
    });

    // Demonstrations: the shipped CSVs and the RTDE layouts, read the three ways a user can ask.
    let path = s.join("demo.csv");
    out.push(Target {
        name: "demo",
        seeds: seeds(&[files("configs/demos", ".csv"), vec![PathBuf::from("tests/fuzz/seeds/rtde_demo.txt")]].concat(), usize::MAX),
        parse: Box::new(move |input| {
            use safethrow::task::demo::Demo;
            use safethrow::task::demo_format::{DemoFormat, JointSource, ReleaseSource};
            put(&path, input)?;
            let formats = [
                DemoFormat::default(),
                DemoFormat { joints: JointSource::TargetQ, release: ReleaseSource::Bit { column: "actual_digital_output_bits".into(), bit: 0, closed_when_high: false } },
                DemoFormat { joints: JointSource::ActualQ, release: ReleaseSource::Time { seconds: 0.5 } },
            ];
            let mut last = Ok(());
            for f in &formats {
                last = Demo::read_with(&path, f).and_then(|(demo, _)| safethrow::task::kernel::Kernel::fit(&demo)).map(drop);
            }
            last
        }),
    });

    let path = s.join("workload.csv");
    out.push(Target {
        name: "workload",
        seeds: seeds(&files("tests/fuzz/seeds", "workload.csv"), usize::MAX),
        parse: Box::new(move |input| {
            put(&path, input)?;
            safethrow::experiments::bench::read_workload(&path).map(drop)
        }),
    });

    // `sweep collect` CSVs as the reports read them: Table I, the grid ablation, failure modes.
    let path = s.join("collect.csv");
    let paper = safethrow::experiments::sweep::paper_table(Path::new("configs/paper/table1.csv")).expect("paper table");
    let grid_paper = safethrow::experiments::grid_ablation::read_paper(Path::new("configs/paper/grid_ablation.csv")).expect("paper grid table");
    out.push(Target {
        name: "collect_csv",
        seeds: seeds(&[PathBuf::from("results/table1/collect.csv"), PathBuf::from("results/grid_ablation/collect.csv")], 80),
        parse: Box::new(move |input| {
            use safethrow::experiments::{failures, grid_ablation, table1};
            put(&path, input)?;
            let a = table1::read_collected(&path).map(|rows| table1::markdown(&table1::build(&rows, &paper)));
            let b = grid_ablation::read_collected(&path).and_then(|rows| grid_ablation::build(&rows, &grid_paper)).map(|g| grid_ablation::markdown(&g));
            let c = failures::read(&path).map(|rows| failures::markdown(&failures::tally(&rows)));
            a.and(b).and(c).map(drop)
        }),
    });

    let path = s.join("paper.csv");
    out.push(Target {
        name: "paper_csv",
        seeds: seeds(&files("configs/paper", ".csv"), usize::MAX),
        parse: Box::new(move |input| {
            put(&path, input)?;
            let a = safethrow::experiments::sweep::paper_table(&path).map(drop);
            let b = safethrow::experiments::grid_ablation::read_paper(&path).map(drop);
            a.and(b)
        }),
    });

    // A run folder's logs, as `plot`, resuming and the best-policy rule read them.
    let path = s.join("log.csv");
    let mut logs = Vec::new();
    for r in SEED_RUNS {
        logs.extend(files(r, ".csv"));
    }
    logs.extend(files("results/table2/sac_epr_milk_k3", ".csv"));
    out.push(Target {
        name: "run_csv",
        seeds: seeds(&logs, 80),
        parse: Box::new(move |input| {
            use safethrow::pipeline::run_log::{EvalRow, ProgressRow, read_csv};
            put(&path, input)?;
            let a = read_csv::<EvalRow>(&path).map(drop);
            let b = read_csv::<ProgressRow>(&path).map(drop);
            let c = safethrow::pipeline::run_dir::read_grid_csv(&path).map(drop);
            let d = safethrow::experiments::levels::read_levels(&path).map(drop);
            a.and(b).and(c).and(d)
        }),
    });

    let best = s.join("best");
    std::fs::create_dir_all(&best).expect("scratch best folder");
    let best_seeds: Vec<PathBuf> = SEED_RUNS.iter().map(|r| Path::new(r).join("best.json")).filter(|p| p.exists()).collect();
    out.push(Target {
        name: "best_json",
        seeds: if best_seeds.is_empty() { vec![br#"{"step": 5000, "success": 0.9}"#.to_vec()] } else { seeds(&best_seeds, usize::MAX) },
        parse: Box::new(move |input| {
            put(&best.join("best.json"), input)?;
            safethrow::pipeline::best_policy::read_record(&best).map(drop)
        }),
    });

    // Policy and critic files from someone else: each is loaded for every seed run's network.
    let specs: Vec<NetSpec> = SEED_RUNS.iter().map(|r| run_spec(r)).collect();
    let mut nets = Vec::new();
    for r in SEED_RUNS {
        nets.extend(files(r, ".safetensors"));
    }
    // The same networks as today's files write them (the spec in the header's metadata; the
    // committed runs' files keep it in a tensor).
    for (i, f) in nets.clone().iter().enumerate() {
        if let Ok((spec, map)) = safethrow::pipeline::policy_file::read_net(f, "seed") {
            let (names, tensors): (Vec<String>, Vec<_>) = map.into_iter().unzip();
            let resaved = s.join(format!("seed-{i}.safetensors"));
            safethrow::pipeline::policy_file::save_net(&names, &tensors, &spec, &resaved).expect("seed policy in today's format");
            nets.push(resaved);
        }
    }
    let path = s.join("net.safetensors");
    let missing = s.join("no-checkpoint.safetensors");
    out.push(Target {
        name: "policy_file",
        seeds: seeds(&nets, usize::MAX),
        parse: Box::new(move |input| {
            use safethrow::pipeline::policy_file::{load_critic, load_policy};
            put(&path, input)?;
            let mut last = Ok(());
            for spec in &specs {
                last = load_policy(&path, spec).map(drop).and(load_critic(&path, &missing, spec).map(drop));
            }
            last
        }),
    });

    // A checkpoint (networks, optimizer, replay buffer, trainer state) resumed by a new trainer.
    let ck = s.join("checkpointed");
    std::fs::create_dir_all(&ck).expect("scratch checkpoint folder");
    let mut cfg = Config::default();
    cfg.learner.buffer_size = 64;
    let input = input_spec(&cfg, cfg.train.repr, cfg.train.obstacles).expect("input spec");
    let mut trainer = Trainer::new(&cfg, input, 4, Some(&ck)).expect("trainer");
    trainer.checkpoint().expect("seed checkpoint");
    let seed_ck = std::fs::read(ck.join(CHECKPOINT)).expect("seed checkpoint");
    out.push(Target {
        name: "checkpoint",
        seeds: vec![seed_ck],
        parse: Box::new(move |input_bytes| {
            put(&ck.join(CHECKPOINT), input_bytes)?;
            Trainer::checkpointed_steps(&ck)?;
            Trainer::resume(&cfg, input, 4, &ck).map(drop)
        }),
    });

    out
}
