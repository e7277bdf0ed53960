//! `sweep run` survives being killed: a small --sync sweep is killed with SIGKILL at seeded
//! moments several times, then finished; every cell appears once, done, and its policy is bit for
//! bit the one an uninterrupted run of the same sweep trains. A stale cell is refused.
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_safethrow"))
}

fn root(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("safethrow-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Two SAC-EPR cells (seeds 0 and 1), tiny networks, one thread (--sync), checkpoints every
/// 40 of 160 steps; evaluated on 8 test scenes of milk with no obstacles.
fn write_sweep(dir: &Path, steps: u64) -> PathBuf {
    let base = dir.join("base.json");
    std::fs::write(&base, r#"{"learner": {"hidden": [16, 16], "batch_size": 16, "learning_starts": 20},
        "train": {"sync": true, "checkpoint_every": 40, "log_every": 40, "eval_every": 0, "eval_episodes": 4}}"#).unwrap();
    let spec = serde_json::json!({
        "name": "tiny", "out": dir.join("out"), "base_config": base,
        "algorithms": ["sac"], "objects": ["milk"],
        "epr": {"train_obstacles": ["0"], "steps": steps, "seeds": [0, 1]},
        "evaluation": {"objects": ["milk"], "obstacles": [0], "episodes": 8},
        "validation_seed": 900000000u64, "test_seed": 700000000u64
    });
    let path = dir.join("sweep.json");
    std::fs::write(&path, spec.to_string()).unwrap();
    path
}

fn run(sweep: &Path) -> Output {
    bin().args(["sweep", "run", sweep.to_str().unwrap()]).output().unwrap()
}

fn policy(dir: &Path) -> Vec<u8> {
    std::fs::read(dir.join("policy.safetensors")).unwrap()
}

#[test]
fn a_killed_sweep_continues_to_the_same_result() {
    let cells = ["sac-epr-k0-milk-s0", "sac-epr-k0-milk-s1"];
    let clean = root("clean");
    let sweep = write_sweep(&clean, 160);
    let out = run(&sweep);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for c in cells {
        assert!(clean.join("out").join(c).join("evaluation.csv").exists(), "{c} not done");
    }
    // After each cell, the whole sweep's bar and the time left.
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("sweep tiny [############------------] 1/2 cells done, ~"), "{stdout}");
    assert!(stdout.contains("sweep tiny [########################] 2/2 cells done, ~0:00:00 left"), "{stdout}");

    let killed = root("killed");
    let sweep = write_sweep(&killed, 160);
    // Seeded kill moments (ms): some before the first checkpoint, some between, some in the
    // evaluation of a finished cell.
    let mut kills = 0;
    for ms in [350u64, 900, 600, 1300, 450, 1700] {
        let mut child = bin().args(["sweep", "run", sweep.to_str().unwrap()]).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
        std::thread::sleep(Duration::from_millis(ms));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        child.wait().unwrap();
    }
    assert!(kills >= 3, "only {kills} runs were still going when killed: the test kills nothing");
    let out = run(&sweep);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let folders: Vec<_> = std::fs::read_dir(killed.join("out")).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(folders.len(), 2, "{folders:?}");
    for c in cells {
        let (a, b) = (clean.join("out").join(c), killed.join("out").join(c));
        assert!(b.join("evaluation.csv").exists(), "{c} not done");
        assert_eq!(policy(&a), policy(&b), "{c}: the killed and resumed sweep trained another policy");
        assert_eq!(std::fs::read_to_string(a.join("evaluation.csv")).unwrap(), std::fs::read_to_string(b.join("evaluation.csv")).unwrap());
        // The log has each logged step once.
        let steps: Vec<String> = std::fs::read_to_string(b.join("progress.csv")).unwrap().lines().skip(1).map(|l| l.split(',').next().unwrap().to_string()).collect();
        assert_eq!(steps, ["40", "80", "120", "160"], "{c}");
    }
    // collect: a row per cell × evaluation cell, the paper's number beside it.
    let csv_path = killed.join("collect.csv");
    let out = bin().args(["sweep", "collect", sweep.to_str().unwrap(), "--csv", csv_path.to_str().unwrap()]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mut r = csv::Reader::from_path(&csv_path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    for col in ["algorithm", "representation", "grid", "train_obstacles", "object", "obstacles", "seed", "steps", "episodes", "success_rate", "ci95_lo", "ci95_hi", "collision_rate", "mean_reward", "train_wall_s", "steps_to_90pct_of_final", "paper_success", "steps_to_paper_milk", "test_seed"] {
        assert!(header.iter().any(|h| h == col), "no column {col}: {header:?}");
    }
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 2);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    assert_eq!(&rows[0][col("paper_success")], "0.95", "SAC, EPR, milk, 0 obstacles in the paper's Table I");
    assert_eq!(&rows[0][col("grid")], "", "EPR has no grid");
    assert_eq!(&rows[0][col("test_seed")], "700000000");
    // Every failed test throw is counted under exactly one cause.
    let causes: Vec<usize> = header.iter().enumerate().filter(|(_, h)| h.starts_with("failed_")).map(|(i, _)| i).collect();
    assert_eq!(causes.len(), 9, "{header:?}");
    for r in &rows {
        let episodes: usize = r[col("episodes")].parse().unwrap();
        let failed = episodes - (r[col("success_rate")].parse::<f64>().unwrap() * episodes as f64).round() as usize;
        let counted: usize = causes.iter().map(|&i| r[i].parse::<usize>().unwrap()).sum();
        assert_eq!(counted, failed, "{r:?}");
    }
    // The Table I report from that CSV: both seeds' mean beside the paper's 0.95.
    let report = killed.join("table1");
    let out = bin().args(["report", "table1", "--csv", csv_path.to_str().unwrap(), "--out", report.to_str().unwrap()]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let md = std::fs::read_to_string(report.join("table1.md")).unwrap();
    let s: Vec<f64> = rows.iter().map(|r| r[col("success_rate")].parse().unwrap()).collect();
    let (lo, hi) = (s[0].min(s[1]), s[0].max(s[1]));
    let diff = format!("{:+.2}", (s[0] + s[1]) / 2.0 - 0.95).replace("-0.00", "+0.00");
    let entry = format!("| SAC | 0 | {:.2} [{lo:.2}–{hi:.2}] · 0.95 ({diff}) |", (s[0] + s[1]) / 2.0);
    assert!(md.contains(&entry), "{entry} not in\n{md}");
    assert!(report.join("table1.png").exists() && report.join("table1.csv").exists());
    assert!(std::fs::read_to_string(report.join("failures.md")).unwrap().contains("| SAC | EPR | 0 |"));
    // A second run finds everything done and trains nothing.
    let again = run(&sweep);
    assert!(String::from_utf8_lossy(&again.stdout).contains("2 of 2 cells done"), "{}", String::from_utf8_lossy(&again.stdout));

    // The same folders under a changed sweep (another budget) are stale: refused, not reused.
    let sweep = write_sweep(&killed, 200);
    let out = run(&sweep);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("made with other settings") && err.trim().lines().count() == 1, "{err}");
    let _ = std::fs::remove_dir_all(&clean);
    let _ = std::fs::remove_dir_all(&killed);
}

/// Killed while a cell is between checkpoints (watched with `sweep plan`), the next run
/// continues that cell from its checkpoint instead of starting it again.
#[test]
fn a_cell_killed_midway_continues_from_its_checkpoint() {
    let dir = root("midway");
    let sweep = write_sweep(&dir, 160);
    let mut child = bin().args(["sweep", "run", sweep.to_str().unwrap()]).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let mut midway = None;
    for _ in 0..400 {
        std::thread::sleep(Duration::from_millis(5));
        let plan = bin().args(["sweep", "plan", sweep.to_str().unwrap(), "--json"]).output().unwrap();
        let Ok(plan) = serde_json::from_slice::<serde_json::Value>(&plan.stdout) else { continue };
        if let Some(c) = plan["cells"].as_array().unwrap().iter().find(|c| c["status"]["status"] == "training" && c["status"]["step"].as_u64() < Some(160)) {
            midway = Some(c["cell"]["id"].as_str().unwrap().to_string());
            break;
        }
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let id = midway.expect("no cell was ever seen between checkpoints");
    let out = run(&sweep);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.lines().any(|l| l.contains(id.as_str()) && l.contains("continued from step")), "{id} did not continue from its checkpoint: {said}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_cell_outside_the_sweep_is_a_one_line_error() {
    let dir = root("bad");
    let sweep = write_sweep(&dir, 100);
    for args in [vec!["--index", "2"], vec!["--cells", "sac-epr-k0-milk-s9"]] {
        let out = bin().args(["sweep", "run", sweep.to_str().unwrap()]).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.trim().lines().count() == 1, "{args:?}: {err}");
        assert!(err.contains("out of range") || err.contains("no cell"), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Two `sweep run` processes started together on one sweep: each cell is trained by one of them
/// (the other skips it while its lock is held, or finds it done), and the cells are what one
/// runner makes under --sync.
#[test]
fn two_runners_train_every_cell_once() {
    let cells = ["sac-epr-k0-milk-s0", "sac-epr-k0-milk-s1"];
    let one = root("one-runner");
    let sweep = write_sweep(&one, 160);
    assert!(run(&sweep).status.success());
    let two = root("two-runners");
    let sweep = write_sweep(&two, 160);
    let spawn = || bin().args(["sweep", "run", sweep.to_str().unwrap()]).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let (a, b) = (spawn(), spawn());
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(a.status.success() && b.status.success(), "{}{}", String::from_utf8_lossy(&a.stderr), String::from_utf8_lossy(&b.stderr));
    let said = format!("{}{}", String::from_utf8_lossy(&a.stdout), String::from_utf8_lossy(&b.stdout));
    for c in cells {
        let trained = said.lines().filter(|l| l.contains(&format!("] {c} done in"))).count();
        assert_eq!(trained, 1, "{c} trained {trained} times:\n{said}");
        let (x, y) = (one.join("out").join(c), two.join("out").join(c));
        assert_eq!(policy(&x), policy(&y), "{c}");
        assert_eq!(std::fs::read_to_string(x.join("evaluation.csv")).unwrap(), std::fs::read_to_string(y.join("evaluation.csv")).unwrap());
    }
    let _ = std::fs::remove_dir_all(&one);
    let _ = std::fs::remove_dir_all(&two);
}

/// The committed sweep results stay valid: every committed cell folder of the shipped sweeps
/// (one with a cell.json) is still `done` under the current settings. A config key added with a
/// default that changes the hash of every cell (a new field written into every config) fails here
/// before it silently makes hours of committed results stale. Two kinds of cell were made stale
/// on purpose and may stay so until they are trained again: PFR cells made before `pfr.state`
/// (their config.json has none), and cells that kept only their final policy though their
/// validation peaked earlier.
#[test]
fn committed_sweep_cells_stay_done() {
    use safethrow::experiments::sweep::{CellStatus, SweepSpec, cell_status};
    let mut checked = 0;
    for sweep in ["configs/sweeps/table1.json", "configs/sweeps/grid_ablation.json"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(sweep);
        let spec = SweepSpec::load(&path).unwrap();
        let out = Path::new(env!("CARGO_MANIFEST_DIR")).join(&spec.out);
        for cell in spec.cells() {
            let dir = out.join(&cell.id);
            if !dir.join("evaluation.csv").exists() {
                continue;
            }
            let status = cell_status(&spec, &cell, &dir).unwrap();
            let config: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("config.json")).unwrap()).unwrap();
            let before_pfr_state = cell.id.contains("-pfr") && config["pfr"].get("state").is_none();
            let expected = matches!(status, CellStatus::Done) || matches!(status, CellStatus::BestNotKept) || (before_pfr_state && matches!(status, CellStatus::Stale { .. }));
            assert!(expected, "{sweep}: committed cell {} is now {status:?}", cell.id);
            checked += 1;
        }
    }
    assert!(checked >= 20, "only {checked} committed cells found");
}
