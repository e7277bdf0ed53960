//! A file that survives power loss: every checkpoint, policy, critic and log a run rewrites goes
//! through a temporary file that is fsynced before it is renamed into place, and the folder is
//! fsynced after the rename (else the rename itself may be lost). A crash cannot be staged here,
//! so the test watches the system calls of a real tiny run under strace(1) and checks that order
//! for every file the run replaces. Skipped, with the reason, where strace is missing or not
//! allowed to trace.
use std::path::Path;
use std::process::Command;

/// A path strace printed for a descriptor (`-y`): `3</tmp/run/x.tmp>` → `/tmp/run/x.tmp`.
fn fd_path(arg: &str) -> Option<&str> {
    let start = arg.find('<')? + 1;
    let end = arg.rfind('>')?;
    (start < end).then(|| &arg[start..end])
}

/// The quoted strings of a strace line, in order (rename's old and new path).
fn quoted(line: &str) -> Vec<String> {
    line.split('"').skip(1).step_by(2).map(str::to_string).collect()
}

#[test]
fn every_replaced_file_is_flushed_before_its_rename_and_its_folder_after() {
    if Command::new("strace").arg("-V").output().is_err() {
        eprintln!("skipped: strace is not installed (apt-get install strace)");
        return;
    }
    let root = std::env::temp_dir().join(format!("safethrow-durable-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let cfg = root.join("tiny.json");
    std::fs::write(&cfg, r#"{"learner": {"hidden": [32, 32], "batch_size": 32}, "train": {"eval_episodes": 10, "eval_every": 70, "checkpoint_every": 70, "log_every": 50}}"#).unwrap();
    let run = root.join("run");
    let log = root.join("strace.txt");
    let out = Command::new("strace")
        .args(["-f", "-y", "-qq", "-e", "trace=fsync,fdatasync,rename,renameat,renameat2", "-o"])
        .arg(&log)
        .arg(env!("CARGO_BIN_EXE_safethrow"))
        .args(["--config", cfg.to_str().unwrap(), "train", "--steps", "140", "--sync", "--out", run.to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() && (stderr.contains("ptrace") || stderr.contains("Operation not permitted")) {
        eprintln!("skipped: strace may not trace here ({})", stderr.trim());
        return;
    }
    assert!(out.status.success(), "the traced run failed: {stderr}");
    let trace = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<&str> = trace.lines().collect();
    let run_dir = run.canonicalize().unwrap().display().to_string();
    let mut replaced = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let call = line.split_whitespace().nth(1).unwrap_or("");
        if !call.starts_with("rename") || !line.contains(&run_dir) {
            continue;
        }
        let paths = quoted(line);
        let (Some(tmp), Some(dest)) = (paths.first(), paths.last()) else { continue };
        // The safetensors writer renames its own scratch file onto our temporary one: not a
        // replacement yet; ours follows.
        if dest.ends_with(".tmp") {
            continue;
        }
        let name = Path::new(dest).file_name().unwrap().to_string_lossy().to_string();
        let flushed_before = lines[..i].iter().any(|l| l.contains("fsync(") && fd_path(l).is_some_and(|p| p.ends_with(tmp.trim_start_matches("./")) || p == tmp));
        let folder = Path::new(dest).parent().unwrap().display().to_string();
        let folder_after = lines[i + 1..].iter().any(|l| l.contains("fsync(") && fd_path(l).is_some_and(|p| p == folder));
        assert!(flushed_before, "{name}: renamed into place without an fsync of {tmp} first");
        assert!(folder_after, "{name}: its folder {folder} is not fsynced after the rename");
        replaced.push(name);
    }
    for must in ["checkpoint.safetensors", "policy.safetensors", "critic.safetensors", "eval.csv"] {
        assert!(replaced.iter().any(|n| n == must), "{must} was never replaced through a temporary file (replaced: {replaced:?})");
    }
    std::fs::remove_dir_all(&root).ok();
}
