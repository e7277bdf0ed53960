//! `train`, `eval` and `plot` end to end on tiny runs: the files a run writes, resuming, refusing
//! to overwrite, reproducibility of --sync, and one-line errors for bad input.
use candle_core::Device;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn safethrow(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_safethrow")).args(args).output().expect("binary runs")
}

fn ok(args: &[&str]) -> String {
    let out = safethrow(args);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("safethrow-train-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[track_caller]
fn assert_fails_naming(args: &[&str], needle: &str) {
    let out = safethrow(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} succeeded");
    assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{args:?}: not one line: {stderr}");
    assert!(stderr.contains(needle), "{args:?}: '{needle}' not in: {stderr}");
}

/// A tiny EPR run: 100 uniform warm-up throws, then 40 SAC updates on small networks.
fn tiny_run(out: &Path, extra: &[&str]) -> String {
    let cfg = out.with_extension("json");
    std::fs::write(&cfg, r#"{"learner": {"hidden": [32, 32], "batch_size": 32}, "train": {"eval_episodes": 20, "eval_every": 0, "checkpoint_every": 70, "log_every": 50}}"#).unwrap();
    let mut args = vec!["--config", cfg.to_str().unwrap(), "train", "--steps", "140", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    ok(&args)
}

fn rows(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path).unwrap().lines().skip(1).map(str::to_string).collect()
}

#[test]
fn a_run_writes_its_files_resumes_and_refuses_to_be_overwritten() {
    let out = dir("files");
    let said = tiny_run(&out, &["--sync"]);
    assert!(said.contains("evaluation success"), "{said}");
    for f in ["config.json", "progress.csv", "eval.csv", "policy.safetensors", "checkpoint.safetensors"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let tb: Vec<_> = std::fs::read_dir(out.join("tb")).unwrap().collect();
    assert_eq!(tb.len(), 1, "one TensorBoard event file");
    let config: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("config.json")).unwrap()).unwrap();
    assert_eq!(config["learner"]["batch_size"], 32, "the resolved config is written");
    assert_eq!(config["learner"]["n_critics"], 2, "algorithm defaults are written out");
    let progress = rows(&out.join("progress.csv"));
    assert_eq!(progress.len(), 3, "rows at 50, 100 and the last step: {progress:?}");

    let o = out.to_str().unwrap();
    assert_fails_naming(&["train", "--steps", "140", "--out", o], "already holds a run");
    assert_fails_naming(&["train", "--resume", o, "--steps", "100"], "already has 140 steps");
    ok(&["train", "--resume", o, "--steps", "160", "--sync"]);
    let progress = rows(&out.join("progress.csv"));
    assert!(progress.last().unwrap().starts_with("160,"), "the curve continues: {progress:?}");
    assert_eq!(rows(&out.join("eval.csv")).len(), 2);

    // eval needs only config.json and policy.safetensors.
    let json = ok(&["eval", "--run", o, "--objects", "milk,banana", "--obstacles", "0", "--episodes", "8", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 2);
    for key in ["object", "obstacles", "episodes", "success_rate", "ci95", "collision_rate", "mean_reward"] {
        assert!(cells[0].get(key).is_some(), "cell lacks {key}");
    }
    assert!(out.join("eval_grid.csv").exists());
    let demo: serde_json::Value = serde_json::from_str(&ok(&["eval", "--run", o, "--objects", "milk", "--obstacles", "0", "--episodes", "8", "--demo", "--json"])).unwrap();
    assert_eq!(demo["cells"][0]["episodes"], 8);
    assert!(out.join("eval_grid_demo.csv").exists());
    assert_fails_naming(&["eval", "--run", o, "--obstacles", "3", "--episodes", "4"], "trained with 0 obstacles");
    ok(&["plot", "--run", o, "--out", out.join("curve.png").to_str().unwrap()]);
    assert!(std::fs::metadata(out.join("curve.png")).unwrap().len() > 1000);

    // A truncated checkpoint is refused with a sentence, never loaded half-way.
    let ckpt = out.join("checkpoint.safetensors");
    let bytes = std::fs::read(&ckpt).unwrap();
    std::fs::write(&ckpt, &bytes[..bytes.len() / 2]).unwrap();
    assert_fails_naming(&["train", "--resume", o, "--steps", "200"], "corrupt or truncated");
    // --force replaces the run.
    tiny_run(&out, &["--sync", "--force"]);
    assert_eq!(rows(&out.join("eval.csv")).len(), 1);
    std::fs::remove_dir_all(&out).ok();
}

fn policy_tensors(path: &Path) -> Vec<(String, Vec<f32>)> {
    let map = candle_core::safetensors::load(path, &Device::Cpu).unwrap();
    let mut v: Vec<_> = map
        .into_iter()
        .filter(|(k, _)| k.starts_with("actor."))
        .map(|(k, t)| (k, t.flatten_all().unwrap().to_vec1::<f32>().unwrap()))
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

#[test]
fn sync_runs_with_one_seed_give_identical_weights() {
    let (a, b) = (dir("sync-a"), dir("sync-b"));
    tiny_run(&a, &["--sync", "--seed", "11"]);
    tiny_run(&b, &["--sync", "--seed", "11"]);
    let (pa, pb) = (policy_tensors(&a.join("policy.safetensors")), policy_tensors(&b.join("policy.safetensors")));
    assert!(!pa.is_empty());
    assert!(pa == pb, "two --sync runs with the same seed differ");
    std::fs::remove_dir_all(&a).ok();
    std::fs::remove_dir_all(&b).ok();
}

#[test]
fn the_worker_pool_trains_too() {
    let out = dir("workers");
    let said = tiny_run(&out, &["--workers", "1"]);
    assert!(said.contains("evaluation success"), "{said}");
    let last = rows(&out.join("progress.csv")).pop().unwrap();
    let cols: Vec<&str> = last.split(',').collect();
    assert_eq!(cols[0], "140");
    assert_eq!(cols[3], "0", "no invalid throw: {last}");
    assert_eq!(cols[4], "40", "updates = steps − learning_starts at UTD 1: {last}");
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn bad_training_input_gets_one_line_errors() {
    let out = dir("bad");
    let o = out.to_str().unwrap();
    assert_fails_naming(&["train", "--steps", "0", "--out", o], "--steps 0");
    assert_fails_naming(&["train", "--obstacles", "mixed", "--out", o], "use --repr pfr");
    assert_fails_naming(&["train", "--obstacles", "twelve", "--out", o], "'twelve'");
    assert_fails_naming(&["train", "--workers", "8", "--learner-threads", "1", "--steps", "10", "--out", o], "--oversubscribe");
    assert_fails_naming(&["train", "--resume", o], "holds no run");
    let cfg = out.with_extension("json");
    std::fs::write(&cfg, r#"{"learner": {"batchsize": 3}}"#).unwrap();
    assert_fails_naming(&["--config", cfg.to_str().unwrap(), "train", "--out", o], "batchsize");
    assert_fails_naming(&["eval", "--run", o], "holds no run");
}

#[test]
fn a_policy_for_another_grid_is_refused() {
    let out = dir("grid");
    let cfg = out.with_extension("json");
    std::fs::write(&cfg, r#"{"learner": {"hidden": [16], "batch_size": 8, "learning_starts": 20}, "train": {"eval_episodes": 4, "eval_every": 0}}"#).unwrap();
    let o = out.to_str().unwrap();
    ok(&["--config", cfg.to_str().unwrap(), "train", "--repr", "pfr", "--grid", "6", "--obstacles", "mixed", "--steps", "24", "--sync", "--out", o]);
    let path = out.join("config.json");
    let text = std::fs::read_to_string(&path).unwrap().replace("\"grid\": 6", "\"grid\": 8");
    std::fs::write(&path, text).unwrap();
    assert_fails_naming(&["eval", "--run", o, "--objects", "milk", "--obstacles", "1", "--episodes", "2"], "PFR grid 6×6");
    assert_fails_naming(&["train", "--resume", o, "--steps", "30"], "does not match this run's networks");
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn bench_learner_reports_updates_per_second() {
    for repr in ["epr", "pfr"] {
        let json = ok(&["bench", "learner", "--algo", "td3", "--repr", repr, "--grid", "10", "--seconds", "0.3", "--threads", "1", "--json"]);
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert!(v["updates_per_s"].as_f64().unwrap() > 0.0, "{json}");
        assert_eq!(v["threads"], 1);
        assert!(v["blas"] == "mkl" || v["blas"] == "gemm");
        assert_eq!(v["batch_size"], 100);
        // Windows of whole actor cycles: TD3 steps its actor every 2nd update, 4 cycles each.
        assert_eq!(v["updates"].as_u64().unwrap() % 8, 0, "{json}");
        let (best, median, mean) = (v["best_window_ms"].as_f64().unwrap(), v["median_window_ms"].as_f64().unwrap(), v["ms_per_update"].as_f64().unwrap());
        assert!(0.0 < best && best <= median && best <= mean, "{json}");
    }
    assert_fails_naming(&["bench", "learner", "--seconds", "0"], "--seconds");
}

/// The floor is the update's own products: SAC on the PFR-10 networks makes its two conv
/// products and the 2-layer heads', and the floor adds up to the FLOPs it claims.
#[test]
fn bench_floor_sums_the_updates_products() {
    let json = ok(&["bench", "floor", "--algo", "sac", "--repr", "pfr", "--grid", "10", "--seconds", "0.3", "--threads", "1", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let products = v["products"].as_array().unwrap();
    let (mut flops, mut ms) = (0.0, 0.0);
    for p in products {
        let s = &p["shape"];
        let count = p["count"].as_f64().unwrap();
        flops += count * 2.0 * s["m"].as_f64().unwrap() * s["n"].as_f64().unwrap() * s["k"].as_f64().unwrap();
        ms += count * p["best_ms"].as_f64().unwrap();
    }
    assert!((flops / 2.0 / 1e9 - v["gflop_per_update"].as_f64().unwrap()).abs() < 1e-9, "{json}");
    assert!((ms / 2.0 - v["floor_ms"].as_f64().unwrap()).abs() < 1e-9);
    // conv1 as im2col at batch 256: (256·8·8) × 9 · 9 × 16, forward.
    assert!(products.iter().any(|p| p["shape"]["m"] == 256 * 64 && p["shape"]["k"] == 9 && p["shape"]["n"] == 16), "{json}");
    assert!(v["measured_ms"].as_f64().unwrap() > 0.0 && v["floor_ms"].as_f64().unwrap() > 0.0);
    let best_ratio = v["learner"]["best_window_ms"].as_f64().unwrap() / v["floor_ms"].as_f64().unwrap();
    assert!((v["best_window_over_floor"].as_f64().unwrap() - best_ratio).abs() < 1e-9, "{json}");
}

/// `learner.precision: bf16` trains where the CPU has bf16 instructions (and the run's config
/// says so) and is refused in one line where it has none; an unknown precision is named.
#[test]
fn bf16_precision_runs_or_is_refused_by_what_the_cpu_has() {
    let out = dir("bf16");
    let o = out.to_str().unwrap();
    let args = ["train", "--precision", "bf16", "--repr", "pfr", "--grid", "6", "--obstacles", "mixed", "--steps", "24", "--sync", "--eval-every", "0", "--out", o];
    match safethrow::learning::precision::bf16_supported() {
        Ok(()) => {
            ok(&args);
            let config = std::fs::read_to_string(out.join("config.json")).unwrap();
            assert!(config.contains(r#""precision": "bf16""#), "{config}");
        }
        Err(_) => assert_fails_naming(&args, "learner.precision \"bf16\""),
    }
    let cfg = out.with_extension("json");
    std::fs::write(&cfg, r#"{"learner": {"precision": "fp8"}}"#).unwrap();
    assert_fails_naming(&["--config", cfg.to_str().unwrap(), "train", "--out", o], "fp8");
    std::fs::remove_dir_all(&out).ok();
}

/// The bf16 check moves losses and gradient norms by little but not by nothing (bf16 ran),
/// and starts the two bf16 learners from f32's exact state.
#[test]
fn bench_precision_compares_bf16_with_f32() {
    let args = ["bench", "precision", "--updates", "3", "--transitions", "64", "--threads", "1", "--json"];
    if !safethrow::learning::blas::has_bf16() {
        return assert_fails_naming(&args, "bf16 products need MKL");
    }
    let v: serde_json::Value = serde_json::from_str(&ok(&args)).unwrap();
    for (key, moved) in [("same_weights", true), ("own_weights", true), ("f32_nudged", false)] {
        for d in v[key].as_array().unwrap() {
            let max = d["max"].as_f64().unwrap();
            assert!(max < 0.05 && (max > 0.0 || !moved), "{key} {}: {max}", d["quantity"]);
        }
    }
    assert_eq!(v["updates"], 3);
}

#[test]
fn ctrl_c_writes_a_checkpoint_and_the_run_resumes() {
    let out = dir("sigint");
    let cfg = out.with_extension("json");
    std::fs::write(&cfg, r#"{"learner": {"hidden": [16], "batch_size": 16}, "train": {"eval_episodes": 4, "eval_every": 0, "log_every": 50, "checkpoint_every": 100000}}"#).unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_safethrow"))
        .args(["--config", cfg.to_str().unwrap(), "train", "--steps", "100000", "--sync", "--out", out.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the first progress row, then interrupt as a terminal's Ctrl-C would.
    let progress = out.join("progress.csv");
    let start = std::time::Instant::now();
    while rows_or_empty(&progress).is_empty() {
        assert!(start.elapsed().as_secs() < 120, "no progress row appeared");
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    let done = child.wait_with_output().unwrap();
    let said = String::from_utf8_lossy(&done.stdout);
    assert!(done.status.success(), "exit after Ctrl-C: {}", String::from_utf8_lossy(&done.stderr));
    assert!(said.contains("interrupted at step"), "{said}");
    let step: u64 = said.split("interrupted at step ").nth(1).unwrap().split(':').next().unwrap().parse().unwrap();
    assert!(out.join("checkpoint.safetensors").exists() && out.join("policy.safetensors").exists());
    // The checkpoint holds every step taken: the resumed run starts exactly there.
    let target = (step + 20).to_string();
    ok(&["train", "--resume", out.to_str().unwrap(), "--steps", &target, "--sync"]);
    assert!(rows(&progress).last().unwrap().starts_with(&format!("{target},")));
    std::fs::remove_dir_all(&out).ok();
}

fn rows_or_empty(path: &Path) -> Vec<String> {
    if path.exists() { rows(path) } else { Vec::new() }
}

/// The critic is saved with the run; `handover` reads the threshold for a recall off validation
/// scenes; `eval --handover-threshold` hands over exactly the throws whose value (written per
/// throw) lies below it; a run with only a checkpoint gives the same critic.
#[test]
fn handover_thresholds_the_saved_critic() {
    let out = dir("handover");
    tiny_run(&out, &["--sync"]);
    assert!(out.join("critic.safetensors").exists(), "critic.safetensors missing");
    let run = out.to_str().unwrap();
    let hdir = out.join("handover");
    let handover = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec!["handover", "--run", run, "--obstacles", "0", "--validation-episodes", "40", "--test-episodes", "30", "--oracle-scenes", "3", "--oracle-budget", "25", "--recall", "0.9", "--out", hdir.to_str().unwrap(), "--json"];
        args.extend_from_slice(extra);
        serde_json::from_str(&ok(&args)).unwrap()
    };
    let h = handover(&[]);
    let cell = &h[0];
    let threshold = cell["threshold"].as_f64().unwrap();
    assert!(cell["validation"]["recall"].as_f64().unwrap() >= 0.9, "{cell}");
    assert_eq!(cell["oracle"]["scenes"], 3);
    for f in ["handover.json", "handover.csv", "roc.png", "roc_milk_k0.csv"] {
        assert!(hdir.join(f).exists(), "{f} missing");
    }
    // eval on the same test scenes with that threshold, every throw's value written out.
    let throws = out.join("throws.csv");
    let t = format!("{threshold:e}");
    let e: serde_json::Value = serde_json::from_str(&ok(&[
        "eval", "--run", run, "--objects", "milk", "--obstacles", "0", "--episodes", "30", "--seed", "700000000", "--csv", out.join("grid.csv").to_str().unwrap(),
        "--episodes-csv", throws.to_str().unwrap(), "--handover-threshold", &t, "--json",
    ]))
    .unwrap();
    let mut reader = csv::Reader::from_path(&throws).unwrap();
    let values: Vec<f64> = reader.deserialize::<std::collections::HashMap<String, String>>().map(|r| r.unwrap()["value"].parse().unwrap()).collect();
    let below = values.iter().filter(|v| (**v as f32) < threshold as f32).count() as f64 / values.len() as f64;
    assert_eq!(e["handover"][0]["handover_rate"].as_f64().unwrap(), below);
    assert_eq!(e["handover"][0]["handover_rate"], cell["test"]["handover_rate"]);
    // A run from before best policies and saved critics (this one's only validation is its
    // last step, so its best is its final policy): the checkpoint's critic is used (and
    // written out again).
    for f in ["critic.safetensors", "policy_best.safetensors", "critic_best.safetensors", "best.json"] {
        std::fs::remove_file(out.join(f)).unwrap();
    }
    assert_eq!(handover(&[])[0]["threshold"], cell["threshold"]);
    assert!(out.join("critic.safetensors").exists());
    assert_fails_naming(&["handover", "--run", run, "--obstacles", "0", "--validation-seed", "700000010", "--out", hdir.to_str().unwrap()], "overlap");
    assert_fails_naming(&["handover", "--run", run, "--obstacles", "0", "--recall", "1.5", "--validation-episodes", "5", "--test-episodes", "5", "--oracle-scenes", "0", "--out", hdir.to_str().unwrap()], "--recall");
    assert_fails_naming(&["eval", "--run", run, "--obstacles", "0", "--episodes", "2", "--handover-threshold", "NaN", "--csv", out.join("g2.csv").to_str().unwrap()], "finite");
}
