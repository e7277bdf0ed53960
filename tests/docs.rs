//! The docs stay true to the code: the README is short and links every page of docs/; every
//! relative link of the README, docs/ and the results index leads to a file that exists; and
//! every `safethrow …` command they show (fenced or inline) names subcommands and flags the
//! command line has. A renamed flag or a moved page fails here, not in a user's terminal.
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn pages() -> Vec<PathBuf> {
    let mut out = vec![PathBuf::from("README.md"), PathBuf::from("results/README.md"), PathBuf::from("mjcf/README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir("docs").unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|e| e == "md")).collect();
    docs.sort();
    out.extend(docs);
    out
}

/// Relative link targets of a markdown text: `[text](target)` and `![alt](target)`.
fn links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("](") {
        rest = &rest[i + 2..];
        if let Some(j) = rest.find(')') {
            let target = rest[..j].split('#').next().unwrap_or("").trim().to_string();
            if !target.is_empty() && !target.contains("://") && !target.starts_with("mailto:") {
                out.push(target);
            }
        }
    }
    out
}

#[test]
fn the_readme_is_short_and_links_every_page() {
    let readme = std::fs::read_to_string("README.md").unwrap();
    let lines = readme.lines().count();
    assert!(lines <= 250, "README.md has {lines} lines; the rest belongs in docs/");
    let linked: BTreeSet<String> = links(&readme).into_iter().collect();
    for page in pages().into_iter().filter(|p| p.starts_with("docs")) {
        let name = page.to_string_lossy().to_string();
        assert!(linked.contains(&name), "README.md does not link {name}");
    }
}

#[test]
fn every_relative_link_leads_somewhere() {
    let mut broken = Vec::new();
    for page in pages() {
        let text = std::fs::read_to_string(&page).unwrap();
        let base = page.parent().unwrap_or(Path::new(""));
        for target in links(&text) {
            if !base.join(&target).exists() {
                broken.push(format!("{}: {target}", page.display()));
            }
        }
    }
    assert!(broken.is_empty(), "links to nothing:\n{}", broken.join("\n"));
}

/// The `safethrow …` commands of a markdown text: each line of a fenced block that starts with
/// `safethrow` or `cargo run --release --` (indented lines continue it; ` | safethrow` starts
/// another), and inline code spans that start with `safethrow `.
fn commands(text: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut fenced = false;
    let mut open = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            open = false;
            continue;
        }
        if fenced {
            let t = line.trim();
            let t = t.strip_prefix("cargo run --release -- ").map(|r| format!("safethrow {r}")).unwrap_or_else(|| t.to_string());
            if t.starts_with("safethrow ") {
                out.push(t);
                open = true;
            } else if open && line.starts_with(' ') && !t.is_empty() {
                let last = out.last_mut().unwrap();
                last.push(' ');
                last.push_str(&t);
            } else {
                open = false;
            }
        } else {
            for (k, span) in line.split('`').enumerate() {
                if k % 2 == 1 && span.starts_with("safethrow ") {
                    out.push(span.to_string());
                }
            }
        }
    }
    out.into_iter().flat_map(|c| c.split(" | safethrow ").map(|p| if p.starts_with("safethrow ") { p.to_string() } else { format!("safethrow {p}") }).collect::<Vec<_>>()).collect()
}

/// What is wrong with one shown command: an unknown subcommand or a flag the command lacks.
fn check(def: &clap::Command, command: &str) -> Option<String> {
    let tokens: Vec<&str> = command.split_whitespace().skip(1).collect();
    let globals: BTreeSet<String> = def.get_arguments().filter_map(|a| a.get_long().map(str::to_string)).collect();
    let mut cmd = def;
    let mut path = vec!["safethrow".to_string()];
    let mut i = 0;
    // Global flags may come first, with their value.
    while i < tokens.len() && tokens[i].starts_with("--") {
        i += 2;
    }
    while i < tokens.len() {
        let t = tokens[i].trim_matches(|c| c == '[' || c == ']' || c == '(' || c == ')');
        match cmd.find_subcommand(t) {
            Some(sub) => {
                cmd = sub;
                path.push(t.to_string());
                i += 1;
            }
            None => break,
        }
    }
    if cmd.has_subcommands() && cmd.get_name() != "safethrow" {
        let shown = tokens.get(i).copied().unwrap_or("");
        if !shown.starts_with('<') && !shown.starts_with("--") && !shown.is_empty() && !shown.contains('|') {
            return Some(format!("`{}` has no subcommand `{shown}`", path.join(" ")));
        }
    }
    if path.len() == 1 {
        return Some(format!("no subcommand in `{command}`"));
    }
    let own: BTreeSet<String> = cmd.get_arguments().filter_map(|a| a.get_long().map(str::to_string)).collect();
    for t in &tokens[i..] {
        for piece in t.split('|') {
            let piece = piece.trim_start_matches(['[', '(']);
            let Some(flag) = piece.strip_prefix("--") else { continue };
            let flag: String = flag.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '-').collect();
            if flag.is_empty() || flag == "help" {
                continue;
            }
            if !own.contains(&flag) && !globals.contains(&flag) {
                return Some(format!("`{}` has no flag --{flag}", path.join(" ")));
            }
        }
    }
    None
}

#[test]
fn every_command_the_docs_show_exists() {
    let def = safethrow::cli::definition();
    let mut wrong = Vec::new();
    let mut seen = 0;
    for page in pages() {
        for c in commands(&std::fs::read_to_string(&page).unwrap()) {
            seen += 1;
            if let Some(why) = check(&def, &c) {
                wrong.push(format!("{}: {why}\n    {c}", page.display()));
            }
        }
    }
    assert!(seen > 50, "only {seen} commands found: the extraction is broken");
    assert!(wrong.is_empty(), "{} shown commands do not match the command line:\n{}", wrong.len(), wrong.join("\n"));
}
