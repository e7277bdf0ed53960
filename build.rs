//! Finds the MuJoCo that scripts/setup_mujoco.sh installs into .mujoco/lib: adds it to the link
//! search path (scripts/link/libmujoco.so is a linker script that pulls it in) and embeds an
//! rpath, so the binary and tests run without LD_LIBRARY_PATH. Stops the build with the command
//! to run when MuJoCo has not been installed yet. Also stamps the commit the build is made from
//! into it (`SAFETHROW_BUILD_COMMIT`), so a run or a sweep cell records what computed it, not
//! what the repository's head was when it started.
use std::path::{Path, PathBuf};
use std::process::Command;

/// The last commit that changed the sources (`git log -1 -- src build.rs Cargo.*`: a commit of
/// results or docs alone builds the same binary), with `+changes` when its tracked or new source
/// files differ from the head; "unknown" outside a git checkout.
fn stamp_commit(root: &Path) {
    let git = |args: &[&str]| {
        Command::new("git").arg("-C").arg(root).args(args).output().ok().filter(|o| o.status.success()).map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    const SOURCES: [&str; 4] = ["src", "build.rs", "Cargo.toml", "Cargo.lock"];
    let stamp = match git(&[&["log", "-1", "--format=%h", "--"][..], &SOURCES].concat()).filter(|h| !h.is_empty()) {
        None => "unknown".to_string(),
        Some(head) => match git(&[&["status", "--porcelain", "--"][..], &SOURCES].concat()) {
            Some(changes) if changes.is_empty() => head,
            _ => format!("{head}+changes"),
        },
    };
    println!("cargo::rustc-env=SAFETHROW_BUILD_COMMIT={stamp}");
    // Rerunning this script rebuilds the whole crate, so it watches only what can change the
    // stamp: the sources, and, while they differ from the head, the head's log too (the commit
    // that takes the changes in). A commit of results or docs alone then rebuilds nothing.
    for f in SOURCES {
        println!("cargo::rerun-if-changed={f}");
    }
    if stamp.ends_with("+changes")
        && let Some(git_dir) = git(&["rev-parse", "--absolute-git-dir"])
    {
        // A missing path would rerun this script on every build: only existing ones.
        for f in ["HEAD", "logs/HEAD"].map(|f| Path::new(&git_dir).join(f)).iter().filter(|f| f.is_file()) {
            println!("cargo::rerun-if-changed={}", f.display());
        }
    }
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    stamp_commit(&root);
    let lib_dir = root.join(".mujoco").join("lib");
    let lib = lib_dir.join("libmujoco.so.3.17.0");
    println!("cargo::rerun-if-changed={}", lib.display());
    println!("cargo::rerun-if-changed=scripts/link/libmujoco.so");
    if !lib.is_file() {
        println!("cargo::error=MuJoCo 3.17.0 is not installed ({} is missing): run `bash scripts/setup_mujoco.sh` first", lib.display());
        return;
    }
    println!("cargo::rustc-link-search=native={}", lib_dir.display());
    println!("cargo::rustc-link-arg=-Wl,-rpath,{}", lib_dir.display());
}
