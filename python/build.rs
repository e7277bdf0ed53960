//! The extension module loads libmujoco.so.3.17.0 from the clone it was built in (the folder
//! scripts/setup_mujoco.sh fills), through an rpath: nothing to set in the environment.
use std::path::PathBuf;

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let lib_dir = root.join("..").join(".mujoco").join("lib");
    let lib_dir = lib_dir.canonicalize().unwrap_or(lib_dir);
    println!("cargo::rustc-link-arg=-Wl,-rpath,{}", lib_dir.display());
}
