//! Finds the MuJoCo that scripts/setup_mujoco.sh installs into .mujoco/lib: adds it to the link
//! search path (scripts/link/libmujoco.so is a linker script that pulls it in) and embeds an
//! rpath, so the binary and tests run without LD_LIBRARY_PATH. Stops the build with the command
//! to run when MuJoCo has not been installed yet.
use std::path::PathBuf;

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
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
