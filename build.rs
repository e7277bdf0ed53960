//! Embeds an rpath to the repo's MuJoCo so the binary and tests run without LD_LIBRARY_PATH,
//! and stops the build with the command to run when MuJoCo has not been installed yet.
use std::path::PathBuf;

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let lib_dir = root.join(".mujoco").join("lib");
    println!("cargo::rerun-if-changed={}", lib_dir.join("libmujoco.so").display());
    if !lib_dir.join("libmujoco.so").exists() {
        println!(
            "cargo::error=MuJoCo 3.17.0 is not installed in {}: run `bash scripts/setup_mujoco.sh` first",
            lib_dir.display()
        );
        return;
    }
    println!("cargo::rustc-link-arg=-Wl,-rpath,{}", lib_dir.display());
}
