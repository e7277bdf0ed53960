//! Full disks and read-only folders mid-run. Each test mounts a small tmpfs of its own (root and
//! mount(8) needed; otherwise it says why it is skipped and passes), runs a tiny --sync training
//! or sweep there, takes the space (or the write permission) away mid-run, and checks that the
//! run stops with a one-line error naming the path, that the last checkpoint still loads, and
//! that once the space is back the run resumes to the same weights as an uninterrupted one.
use safethrow::pipeline::trainer::Trainer;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn safethrow(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_safethrow")).args(args).output().expect("binary runs")
}

#[track_caller]
fn ok(args: &[&str]) {
    let out = safethrow(args);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
}

/// Runs `args`, which must fail with no panic and one `error:` line naming `path` (the progress
/// lines before it go to stderr too).
#[track_caller]
fn fails_naming_path(args: &[&str], path: &Path) -> String {
    let out = safethrow(args);
    let stderr = String::from_utf8_lossy(&out.stderr).trim().to_string();
    assert!(!out.status.success(), "{args:?} succeeded on a full or read-only disk");
    assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    let errors: Vec<&str> = stderr.lines().filter(|l| !l.starts_with("step ")).collect();
    assert_eq!(errors.len(), 1, "{args:?}: not one error line: {stderr}");
    assert!(errors[0].starts_with("error: "), "{args:?}: {stderr}");
    assert!(errors[0].contains(&path.display().to_string()), "{args:?}: the error does not name {}: {stderr}", path.display());
    errors[0].to_string()
}

/// A tmpfs of `mib` MiB mounted on a fresh folder, unmounted (and the folder removed) on drop.
struct SmallDisk {
    dir: PathBuf,
}

impl SmallDisk {
    fn mount(name: &str, mib: u32) -> Option<Self> {
        let dir = std::env::temp_dir().join(format!("safethrow-disk-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).ok()?;
        let size = format!("size={mib}m");
        match Command::new("mount").args(["-t", "tmpfs", "-o", &size, "tmpfs"]).arg(&dir).output() {
            Ok(o) if o.status.success() => Some(Self { dir }),
            Ok(o) => {
                eprintln!("skipped: cannot mount a tmpfs ({}); run as root to test full disks", String::from_utf8_lossy(&o.stderr).trim());
                let _ = std::fs::remove_dir(&dir);
                None
            }
            Err(e) => {
                eprintln!("skipped: mount(8) is not available ({e})");
                let _ = std::fs::remove_dir(&dir);
                None
            }
        }
    }

    fn remount(&self, read_only: bool) {
        let opt = if read_only { "remount,ro" } else { "remount,rw" };
        let st = Command::new("mount").args(["-o", opt]).arg(&self.dir).status().unwrap();
        assert!(st.success(), "mount -o {opt}");
    }

    fn free_bytes(&self) -> u64 {
        let out = Command::new("df").args(["-B1", "--output=avail"]).arg(&self.dir).output().unwrap();
        String::from_utf8_lossy(&out.stdout).lines().nth(1).unwrap().trim().parse().unwrap()
    }

    /// Fills the disk until about `leave` bytes are free; returns the ballast file.
    fn fill(&self, leave: u64) -> PathBuf {
        let ballast = self.dir.join("ballast");
        let take = self.free_bytes().saturating_sub(leave);
        std::fs::write(&ballast, vec![0u8; take as usize]).unwrap();
        ballast
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&self.dir).status();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Tiny SAC-EPR networks, checkpoints every 70 steps, no evaluation until the end (one thread
/// in order, for the sweep: its cells must match an uninterrupted sweep's bit for bit).
fn tiny_config(path: &Path) {
    std::fs::write(path, r#"{"learner": {"hidden": [32, 32], "batch_size": 32}, "train": {"eval_episodes": 10, "eval_every": 0, "checkpoint_every": 70, "log_every": 50, "sync": true}}"#).unwrap();
}

fn actor(dir: &Path) -> Vec<(String, Vec<f32>)> {
    let map = candle_core::safetensors::load(dir.join("policy.safetensors"), &candle_core::Device::Cpu).unwrap();
    let mut v: Vec<_> = map.into_iter().filter(|(k, _)| k.starts_with("actor.")).map(|(k, t)| (k, t.flatten_all().unwrap().to_vec1::<f32>().unwrap())).collect();
    v.sort_by(|a, b| a.0.cmp(&b.0));
    v
}

fn uninterrupted(name: &str, cfg: &Path) -> Vec<(String, Vec<f32>)> {
    let out = std::env::temp_dir().join(format!("safethrow-disk-{}-{name}-reference", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    ok(&["--config", cfg.to_str().unwrap(), "train", "--steps", "140", "--sync", "--seed", "5", "--out", out.to_str().unwrap()]);
    let a = actor(&out);
    std::fs::remove_dir_all(&out).ok();
    a
}

/// Trains to step 70 on the small disk, takes the disk away with `break_disk`, resumes to 140
/// (which must fail naming a path in the run), gives the disk back and resumes again.
fn train_through(name: &str, break_disk: impl Fn(&SmallDisk, u64), mend_disk: impl Fn(&SmallDisk)) {
    let Some(disk) = SmallDisk::mount(name, 16) else { return };
    let cfg = disk.dir.with_extension("json");
    tiny_config(&cfg);
    let reference = uninterrupted(name, &cfg);
    let run = disk.dir.join("run");
    let c = cfg.to_str().unwrap();
    let r = run.to_str().unwrap();
    ok(&["--config", c, "train", "--steps", "70", "--sync", "--seed", "5", "--out", r]);
    let checkpoint = std::fs::metadata(run.join("checkpoint.safetensors")).unwrap().len();
    break_disk(&disk, checkpoint);
    let said = fails_naming_path(&["train", "--resume", r, "--steps", "140"], &run);
    eprintln!("{name}: {said}");
    assert_eq!(Trainer::checkpointed_steps(&run).unwrap(), 70, "the last good checkpoint loads");
    mend_disk(&disk);
    ok(&["train", "--resume", r, "--steps", "140"]);
    assert_eq!(Trainer::checkpointed_steps(&run).unwrap(), 140);
    assert!(actor(&run) == reference, "the resumed run's weights differ from an uninterrupted run's");
    std::fs::remove_file(&cfg).ok();
}

#[test]
fn a_full_disk_stops_training_with_the_path_and_the_run_resumes_once_space_is_back() {
    let ballast = std::cell::RefCell::new(None);
    train_through(
        "full",
        // Room for the logs of 70 more steps, not for a second checkpoint beside the first.
        |disk, checkpoint| *ballast.borrow_mut() = Some(disk.fill(checkpoint / 2)),
        |_| std::fs::remove_file(ballast.borrow().as_ref().unwrap()).unwrap(),
    );
}

#[test]
fn a_read_only_folder_stops_training_with_the_path_and_the_run_resumes_once_writable() {
    train_through("readonly", |disk, _| disk.remount(true), |disk| disk.remount(false));
}

#[test]
fn a_full_disk_stops_a_sweep_with_the_path_and_the_sweep_finishes_once_space_is_back() {
    let Some(disk) = SmallDisk::mount("sweep", 16) else { return };
    let base = disk.dir.with_extension("base.json");
    tiny_config(&base);
    let spec = serde_json::json!({
        "name": "tiny", "out": disk.dir.join("out"), "base_config": base,
        "algorithms": ["sac"], "objects": ["milk"],
        "epr": {"train_obstacles": ["0"], "steps": 140, "seeds": [0, 1]},
        "evaluation": {"objects": ["milk"], "obstacles": [0], "episodes": 8},
        "validation_seed": 900000000u64, "test_seed": 700000000u64
    });
    let sweep = disk.dir.with_extension("sweep.json");
    std::fs::write(&sweep, spec.to_string()).unwrap();
    // The same sweep, uninterrupted, off the small disk: what the resumed one must end as.
    let reference_out = disk.dir.with_extension("reference");
    let mut reference = spec.clone();
    reference["out"] = serde_json::json!(reference_out);
    let reference_sweep = disk.dir.with_extension("reference.json");
    std::fs::write(&reference_sweep, reference.to_string()).unwrap();
    ok(&["sweep", "run", reference_sweep.to_str().unwrap()]);
    let s = sweep.to_str().unwrap();
    // The first cell trains; then the disk fills, leaving too little for the second's checkpoint.
    ok(&["sweep", "run", s, "--cells", "sac-epr-k0-milk-s0"]);
    let first = disk.dir.join("out/sac-epr-k0-milk-s0");
    let checkpoint = std::fs::metadata(first.join("checkpoint.safetensors")).unwrap().len();
    let kept = std::fs::read(first.join("policy.safetensors")).unwrap();
    let ballast = disk.fill(checkpoint / 2);
    let said = fails_naming_path(&["sweep", "run", s], &disk.dir.join("out"));
    eprintln!("sweep: {said}");
    assert_eq!(std::fs::read(first.join("policy.safetensors")).unwrap(), kept, "a finished cell is untouched");
    std::fs::remove_file(&ballast).unwrap();
    ok(&["sweep", "run", s]);
    let plan = safethrow(&["sweep", "plan", s]);
    let plan = String::from_utf8_lossy(&plan.stdout);
    assert_eq!(plan.matches(" done").count(), 2, "both cells done: {plan}");
    for cell in ["sac-epr-k0-milk-s0", "sac-epr-k0-milk-s1"] {
        assert!(actor(&disk.dir.join("out").join(cell)) == actor(&reference_out.join(cell)), "{cell} differs from the uninterrupted sweep's");
    }
    std::fs::remove_dir_all(&reference_out).ok();
    for f in [&base, &sweep, &reference_sweep] {
        std::fs::remove_file(f).ok();
    }
}
