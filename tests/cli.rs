//! The command line: JSON fields later work relies on, pictures, and bad input. Bad input must
//! give a one-line error naming the problem and a non-zero exit, never a panic.
use std::process::{Command, Output};

fn safethrow(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_safethrow")).args(args).output().expect("binary runs")
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("safethrow-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[track_caller]
fn assert_fails_naming(args: &[&str], needle: &str) {
    let out = safethrow(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} succeeded");
    assert!(!stderr.contains("panicked") && !stderr.contains("RUST_BACKTRACE"), "{args:?} panicked: {stderr}");
    assert_eq!(stderr.trim().lines().count(), 1, "{args:?}: not one line: {stderr}");
    assert!(stderr.contains(needle), "{args:?}: '{needle}' not in: {stderr}");
}

#[test]
fn episode_json_has_the_stable_fields() {
    let out = safethrow(&["episode", "--seed", "3", "--object", "milk", "--obstacles", "3", "--action", "-0.2,0.1,0,0.3", "--grid", "10", "--trace", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["obs_epr", "pfr", "reward", "success", "collision", "valid", "landed", "d_g", "d_r", "basket", "obstacles", "landing", "release", "trace"] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["obs_epr"].as_array().unwrap().len(), 13 + 6 * 3);
    assert_eq!(v["pfr"].as_array().unwrap().len(), 10);
    assert_eq!(v["obstacles"].as_array().unwrap().len(), 3);
    assert!(v["obstacles"][0]["centre"].is_array() && v["obstacles"][0]["half_size"].is_array());
    for key in ["t", "pos", "vel"] {
        assert!(v["release"].get(key).is_some(), "release.{key}");
    }
    assert!(v["trace"][0]["t"].is_number() && v["trace"][0]["pos"].is_array());
}

#[test]
fn render_pfr_writes_a_png() {
    let path = tmp("pfr.png");
    let out = safethrow(&["render", "pfr", "--seed", "1", "--obstacles", "3", "--grid", "15", "--out", path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
}

#[test]
fn bench_and_oracle_report_their_fields() {
    let out = safethrow(&["bench", "env", "--workers", "1", "--seconds", "0.3", "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["throws_per_s"].as_f64().unwrap() > 0.0 && v["per_worker"].as_array().unwrap().len() == 1);
    let out = safethrow(&["oracle", "--episodes", "2", "--obstacles", "1", "--seed", "0", "--budget", "50", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["solvable_fraction"].is_number() && v["budget"] == 50 && v["scenes"].as_array().unwrap().len() == 2);
}

#[test]
fn bad_input_gets_one_line_errors() {
    assert_fails_naming(&["episode", "--object", "apple"], "unknown object 'apple'");
    assert_fails_naming(&["episode", "--obstacles", "9"], "only 8 obstacle slots");
    assert_fails_naming(&["episode", "--grid", "4"], "grid 4 is too small");
    assert_fails_naming(&["episode", "--grid", "100000"], "grid 100000 is too large");
    assert_fails_naming(&["episode", "--action", "0,1.5,0,0"], "outside [-1, 1]");
    assert_fails_naming(&["episode", "--action", "NaN,0,0,0"], "finite");
    assert_fails_naming(&["episode", "--action", "0,0"], "4 comma-separated");
    assert_fails_naming(&["episode", "--seed", "-1"], "unexpected argument '-1'");
    assert_fails_naming(&["throw"], "unrecognized subcommand 'throw'");
    assert_fails_naming(&["report", "presets"], "not provided: --out");
    assert_fails_naming(&["report", "presets", "--out", "/tmp/p.md", "--left-grid", "a.csv"], "--right-grid");
    assert_fails_naming(&["bench", "fast-path", "--nudge", "0.5"], "--nudge 0.5 must be in (0, 1e-3]");

    let bad_factor = tmp("bad_factor.json");
    std::fs::write(&bad_factor, r#"{"sim": {"swing_timestep_factor": 0}}"#).unwrap();
    assert_fails_naming(&["--config", bad_factor.to_str().unwrap(), "episode"], "swing_timestep_factor 0 must be 1 to 4");

    let missing_demo = tmp("missing_demo.json");
    std::fs::write(&missing_demo, r#"{"demo_file": "configs/demos/nope.csv"}"#).unwrap();
    assert_fails_naming(&["--config", missing_demo.to_str().unwrap(), "episode"], "cannot read demonstration");

    let corrupt = tmp("corrupt.csv");
    std::fs::write(&corrupt, "timestamp,actual_q_0,actual_q_1\n0,1,2\n").unwrap();
    let corrupt_cfg = tmp("corrupt_demo.json");
    std::fs::write(&corrupt_cfg, format!(r#"{{"demo_file": "{}"}}"#, corrupt.display())).unwrap();
    assert_fails_naming(&["--config", corrupt_cfg.to_str().unwrap(), "episode"], "missing column");

    let no_mjcf = tmp("no_mjcf.json");
    std::fs::write(&no_mjcf, r#"{"mjcf_dir": "/nonexistent/mjcf"}"#).unwrap();
    assert_fails_naming(&["--config", no_mjcf.to_str().unwrap(), "episode"], "MJCF file /nonexistent/mjcf/throw_milk.xml not found");

    let unknown_key = tmp("unknown_key.json");
    std::fs::write(&unknown_key, r#"{"sim": {"timestpe": 0.002}}"#).unwrap();
    assert_fails_naming(&["--config", unknown_key.to_str().unwrap(), "episode"], "timestpe");

    let malformed = tmp("malformed.json");
    std::fs::write(&malformed, "{ not json").unwrap();
    assert_fails_naming(&["--config", malformed.to_str().unwrap(), "episode"], "malformed.json");
    assert_fails_naming(&["--config", "/nonexistent.json", "episode"], "cannot read config");
}

#[test]
fn a_closed_stdout_pipe_is_not_a_panic() {
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_safethrow"))
        .args(["config"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away before the binary writes
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(out.status.success(), "{stderr}");
}

/// A recording as UR's `record.py` writes it (space-separated, Unix timestamps, extra columns, the
/// gripper in bit 3 of the digital outputs), made from the shipped demonstration: `demo kernel`
/// reads it with the options and shows what it read and the kernel it fitted, which is the
/// shipped demonstration's.
#[test]
fn demo_kernel_reads_an_rtde_recording_and_shows_what_it_fitted() {
    let shipped = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/demos/throw_demo.csv")).unwrap();
    let mut rec = String::from("timestamp target_q_0 target_q_1 target_q_2 target_q_3 target_q_4 target_q_5 actual_q_0 actual_q_1 actual_q_2 actual_q_3 actual_q_4 actual_q_5 actual_digital_output_bits robot_mode\n");
    for line in shipped.lines().filter(|l| !l.starts_with('#')).skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let t: f64 = f[0].parse().unwrap();
        let bits = if f[7] == "1" { 9 } else { 1 };
        rec += &format!("{:.6} {} {} {bits} 7\n", 1_765_700_000.0 + t, f[1..7].join(" "), f[1..7].join(" "));
    }
    let path = tmp("rtde_recording.txt");
    std::fs::write(&path, rec).unwrap();
    let p = path.to_str().unwrap();
    let out = safethrow(&["demo", "kernel", "--file", p, "--release-column", "actual_digital_output_bits", "--release-bit", "3", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["read"]["delimiter"], "space");
    assert_eq!(v["read"]["columns_found"], 15);
    assert_eq!(v["format"]["release"]["source"], "bit");
    let shipped_kernel: serde_json::Value = serde_json::from_slice(&safethrow(&["demo", "kernel", "--json"]).stdout).unwrap();
    for key in ["pan_start", "pan_end", "release_time", "duration"] {
        let (a, b) = (v["demo"][key].as_f64().unwrap(), shipped_kernel["demo"][key].as_f64().unwrap());
        assert!((a - b).abs() < 5e-3, "{key}: {a} from the recording, {b} from the shipped file");
    }
    assert_fails_naming(&["demo", "kernel", "--file", p], "missing column 'gripper'");
    assert_fails_naming(&["demo", "kernel", "--file", p, "--release-column", "actual_digital_output_bits", "--release-bit", "0"], "no release");
    assert_fails_naming(&["demo", "kernel", "--file", p, "--release-low-while-holding"], "needs --release-column");
}

#[test]
fn bench_drop_and_arcs_report_their_fields() {
    let out = safethrow(&["bench", "drop", "--objects", "coke_can", "--episodes", "5", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["drops"][0]["drops"], 64);
    assert_eq!(v["drops"][0]["failed"], 0, "{}", v["drops"][0]["failures"]);
    assert_eq!(v["episodes"][0]["throws"], 5);
    let out = safethrow(&["bench", "arcs", "--obstacles", "3", "--scenes", "8", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["scenes"], 8);
    assert!(v["share_before_early"].is_number());
    assert_fails_naming(&["bench", "drop", "--objects", "brick"], "brick");
    assert_fails_naming(&["bench", "arcs", "--obstacles", "0"], "--obstacles");
}

#[test]
fn sweep_plan_lists_table_one_and_refuses_bad_sweeps() {
    let out = safethrow(&["sweep", "plan", "configs/sweeps/table1.json", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cells = v["cells"].as_array().unwrap();
    // 3 algorithms × 4 EPR counts × 3 seeds, and 3 algorithms × PFR15 × 3 seeds.
    assert_eq!(cells.len(), 45);
    assert_eq!(v["test_seed"], 700000000);
    assert!(cells.iter().any(|c| c["cell"]["id"] == "td3-pfr15-kmixed-milk-s2"));
    // PFR cells validate every 5000 steps (the best validated policy is picked among those).
    let pfr = cells.iter().find(|c| c["cell"]["id"] == "ddpg-pfr15-kmixed-milk-s1").unwrap();
    assert_eq!(pfr["cell"]["eval_every"], 5000);
    // The committed Table I stays valid: a change to how cells are hashed (the thread defaults
    // among them) or to what they train on would mark these folders stale.
    for c in cells {
        assert_eq!(c["status"]["status"], "done", "{} is no longer done: {}", c["cell"]["id"], c["status"]);
    }
    let bad = tmp("bad_sweep.json");
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/configs/sweeps/table1.json")).unwrap();
    std::fs::write(&bad, text.replace("\"objects\": [\"milk\"]", "\"objects\": []")).unwrap();
    assert_fails_naming(&["sweep", "plan", bad.to_str().unwrap()], "objects is empty");
    std::fs::write(&bad, text.replace("\"episodes\": 500", "\"episodes\": 500, \"episode\": 1")).unwrap();
    assert_fails_naming(&["sweep", "plan", bad.to_str().unwrap()], "episode");
    assert_fails_naming(&["sweep", "plan", "configs/sweeps/nope.json"], "cannot read sweep");
}

#[test]
fn sweep_emit_slurm_writes_the_array_for_table_one_and_refuses_bad_input() {
    let dir = tmp("slurm_emit");
    let out = safethrow(&["sweep", "emit", "slurm", "configs/sweeps/table1.json", "--dir", dir.to_str().unwrap(), "--partition", "cpu", "--max-parallel", "8"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let array = std::fs::read_to_string(dir.join("array.sbatch")).unwrap();
    assert!(array.contains("#SBATCH --array=0-44%8"), "{array}");
    let tsv = std::fs::read_to_string(dir.join("cells.tsv")).unwrap();
    assert_eq!(tsv.lines().count(), 46, "a header and 45 cells");
    assert!(tsv.contains("\ttd3-pfr15-kmixed-milk-s0\t"));
    assert_fails_naming(&["sweep", "emit", "slurm", "configs/sweeps/nope.json"], "cannot read sweep");
    assert_fails_naming(&["sweep", "emit", "slurm", "configs/sweeps/table1.json", "--dir", dir.to_str().unwrap(), "--time", "soon"], "not a SLURM time");
}

#[test]
fn eval_perturb_files_are_checked() {
    let run = "results/runs/sac_epr_milk_k3";
    let unknown = tmp("perturb_unknown.json");
    std::fs::write(&unknown, r#"{"perturb": {"depth_noise": 0.001}}"#).unwrap();
    let wide = tmp("perturb_wide.json");
    std::fs::write(&wide, r#"{"scene": {"basket_scale": 9}}"#).unwrap();
    let csv = tmp("perturb_grid.csv");
    let args = |f: &std::path::Path| -> Vec<String> {
        ["eval", "--run", run, "--obstacles", "3", "--episodes", "2", "--csv", csv.to_str().unwrap(), "--perturb", f.to_str().unwrap()].map(String::from).to_vec()
    };
    let a = args(&unknown);
    assert_fails_naming(&a.iter().map(String::as_str).collect::<Vec<_>>(), "unknown field `depth_noise`");
    let a = args(&wide);
    assert_fails_naming(&a.iter().map(String::as_str).collect::<Vec<_>>(), "basket_scale");
    let a = args(std::path::Path::new("configs/perturb/no_such_file.json"));
    assert_fails_naming(&a.iter().map(String::as_str).collect::<Vec<_>>(), "no_such_file.json");
    // A real one runs.
    let out = safethrow(&args(std::path::Path::new("configs/perturb/real_robot_wide_basket.json")).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}
