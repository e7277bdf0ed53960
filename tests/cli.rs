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
    assert_fails_naming(&["episode", "--action", "0,1.5,0,0"], "outside [-1, 1]");
    assert_fails_naming(&["episode", "--action", "NaN,0,0,0"], "finite");
    assert_fails_naming(&["episode", "--action", "0,0"], "4 comma-separated");
    assert_fails_naming(&["episode", "--seed", "-1"], "unexpected argument '-1'");
    assert_fails_naming(&["throw"], "unrecognized subcommand 'throw'");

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
