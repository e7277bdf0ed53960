//! The rooms of `src/` point one way, as `src/lib.rs` states: a file names (`crate::room`) only
//! its own room and those below it. `config` is the hub below all: it composes the sections the
//! rooms define, and may name only those section modules, which in turn never reach `config`
//! (so nothing depends on itself through it). `learning` names no other room (no MuJoCo, no task).
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Lowest first.
const ROOMS: [&str; 8] = ["config", "sim", "learning", "task", "pipeline", "experiments", "report", "cli"];
/// What the configuration composes: each room's own section of it.
const CONFIG_SECTIONS: [&str; 5] = ["learning::hyperparams", "learning::precision", "task::demo_format", "task::execution", "pipeline::settings"];

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let p = entry.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The room a file under `src/` belongs to (None for `lib.rs` and `fuzz_counters.rs`, which
/// anything may use).
fn room_of(file: &Path) -> Option<&'static str> {
    let first = file.strip_prefix(src()).ok()?.components().next()?.as_os_str().to_str()?.trim_end_matches(".rs").to_string();
    ROOMS.iter().copied().find(|r| *r == first)
}

/// Every `crate::a::b…` path a file names, as "a::b…" (identifiers only).
fn crate_paths(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (i, _) in text.match_indices("crate::") {
        let rest = &text[i + "crate::".len()..];
        let path: String = rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':').collect();
        out.push(path.trim_end_matches(':').to_string());
    }
    out
}

/// The file a module path names: src/a/b.rs or src/a/b/mod.rs (the longest prefix that exists).
fn module_file(path: &str) -> Option<PathBuf> {
    let parts: Vec<&str> = path.split("::").collect();
    (1..=parts.len()).rev().find_map(|n| {
        let base = parts[..n].iter().fold(src(), |p, s| p.join(s));
        [base.with_extension("rs"), base.join("mod.rs")].into_iter().find(|f| f.is_file())
    })
}

fn rank(room: &str) -> usize {
    ROOMS.iter().position(|r| *r == room).unwrap()
}

#[test]
fn rooms_name_only_themselves_and_those_below() {
    let mut files = Vec::new();
    rust_files(&src(), &mut files);
    let mut wrong = Vec::new();
    for file in &files {
        let Some(room) = room_of(file) else { continue };
        let text = std::fs::read_to_string(file).unwrap();
        for path in crate_paths(&text) {
            let Some(target) = ROOMS.iter().copied().find(|r| path == *r || path.starts_with(&format!("{r}::"))) else { continue };
            let allowed = if room == "config" {
                target == "config" || CONFIG_SECTIONS.iter().any(|s| path.starts_with(s))
            } else if room == "learning" {
                target == "learning"
            } else {
                rank(target) <= rank(room)
            };
            if !allowed {
                wrong.push(format!("{}: {room} names crate::{path}", file.strip_prefix(src()).unwrap().display()));
            }
        }
    }
    assert!(wrong.is_empty(), "imports that point up:\n{}", wrong.join("\n"));
}

/// The sections the configuration composes, and every module they name in turn, never name
/// `config`.
#[test]
fn the_configurations_sections_do_not_reach_back_into_it() {
    let mut seen = BTreeSet::new();
    let mut todo: Vec<PathBuf> = CONFIG_SECTIONS.iter().map(|s| module_file(s).unwrap_or_else(|| panic!("no module for {s}"))).collect();
    let mut wrong = Vec::new();
    while let Some(file) = todo.pop() {
        if !seen.insert(file.clone()) {
            continue;
        }
        let text = std::fs::read_to_string(&file).unwrap();
        // `super::x` within the section's own folder.
        let dir = file.parent().unwrap().to_path_buf();
        for line in text.lines().filter(|l| l.trim_start().starts_with("use super::")) {
            let name: String = line.trim_start()["use super::".len()..].chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
            let parent = if file.ends_with("mod.rs") { dir.parent().unwrap().to_path_buf() } else { dir.clone() };
            todo.extend([parent.join(format!("{name}.rs")), parent.join(&name).join("mod.rs")].into_iter().filter(|f| f.is_file()));
        }
        for path in crate_paths(&text) {
            if path == "config" || path.starts_with("config::") {
                wrong.push(format!("{} names crate::{path}", file.strip_prefix(src()).unwrap().display()));
            } else if let Some(f) = module_file(&path) {
                todo.push(f);
            }
        }
    }
    assert!(wrong.is_empty(), "the configuration depends on itself through:\n{}", wrong.join("\n"));
    assert!(seen.len() >= CONFIG_SECTIONS.len());
}
