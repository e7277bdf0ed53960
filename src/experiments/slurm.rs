//! `safethrow sweep emit slurm`: a sweep as a SLURM job array, one array task per cell, and a
//! collect job that runs after the array (afterany). The cell list is frozen beside the scripts
//! (index → id and hash), so a task always runs the cell it was submitted for; a task that SLURM
//! requeues (`scontrol requeue`, a node failure) runs `sweep run` again, which continues the cell
//! from its checkpoint. Nothing here talks to SLURM: it writes files.
use super::sweep::{Cell, SweepSpec};
use crate::config::Config;
use anyhow::{Context, Result, bail, ensure};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, PartialEq)]
pub struct SlurmOptions {
    pub partition: Option<String>,
    /// Wall-time limit per task, as sbatch reads it (e.g. 01:30:00).
    pub time: String,
    /// At most this many tasks at once (the `%N` of `--array`).
    pub max_parallel: Option<usize>,
    /// Where the scripts go (default: the sweep's folder/slurm).
    pub dir: Option<PathBuf>,
    /// The safethrow binary the tasks run.
    pub binary: PathBuf,
    /// The folder the tasks run in (relative paths in the sweep resolve from there).
    pub workdir: PathBuf,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Emitted {
    pub dir: PathBuf,
    pub cells: usize,
    pub cpus_per_task: usize,
}

pub const CELLS_FILE: &str = "cells.tsv";
pub const ARRAY_SCRIPT: &str = "array.sbatch";
pub const COLLECT_SCRIPT: &str = "collect.sbatch";
pub const SUBMIT_SCRIPT: &str = "submit.sh";

/// CPUs one cell's training asks for (see `Threads::cpus`): what is left to be chosen is chosen
/// for two here, and again inside the job on the CPUs SLURM binds to it.
pub fn cpus_per_cell(spec: &SweepSpec, cell: &Cell) -> Result<usize> {
    Ok(spec.cell_config(cell)?.train.threads_on(2).cpus())
}

fn check_time(t: &str) -> Result<()> {
    // sbatch's forms: minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS.
    let ok = !t.is_empty() && t.chars().all(|c| c.is_ascii_digit() || c == ':' || c == '-') && t.split(['-', ':']).all(|p| !p.is_empty());
    ensure!(ok, "--time '{t}' is not a SLURM time (e.g. 90, 01:30:00 or 1-00:00:00)");
    Ok(())
}

/// Single-quotes a value for the shell: nothing in it is expanded or splits it, newlines included.
fn quoted(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// A value written where no quoting helps (`#SBATCH` lines, which sbatch reads itself, and
/// comments, which a newline would end): refused unless it is plain, with a one-line error.
fn plain(what: &str, s: &str) -> Result<()> {
    let ok = !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "_-./+,:@%=".contains(c));
    ensure!(ok, "{what} {s:?} would be written into an #SBATCH line: use only letters, digits and _-./+,:@%=");
    Ok(())
}

pub fn emit(spec: &SweepSpec, sweep_file: &Path, opt: &SlurmOptions) -> Result<Emitted> {
    check_time(&opt.time)?;
    if let Some(p) = &opt.partition {
        ensure!(!p.is_empty() && p.chars().all(|c| c.is_ascii_alphanumeric() || "_-.,".contains(c)), "--partition '{p}' is not a partition name");
    }
    let cells = spec.cells();
    ensure!(!cells.is_empty(), "sweep {} has no cells", spec.name);
    if opt.max_parallel == Some(0) {
        bail!("--max-parallel must be at least 1");
    }
    let cpus = cells.iter().map(|c| cpus_per_cell(spec, c)).collect::<Result<Vec<_>>>()?.into_iter().max().unwrap_or(1);
    let dir = opt.dir.clone().unwrap_or_else(|| Config::locate(&spec.out).join("slurm"));
    std::fs::create_dir_all(dir.join("logs")).with_context(|| format!("cannot create {}", dir.display()))?;
    let dir = dir.canonicalize().with_context(|| format!("cannot resolve {}", dir.display()))?;
    plain("the sweep name", &spec.name)?;
    plain("the scripts' folder", &dir.display().to_string())?;
    let sweep_abs = sweep_file.canonicalize().with_context(|| format!("cannot resolve sweep {}", sweep_file.display()))?;

    let mut tsv = String::from("index\tid\thash\n");
    for (i, c) in cells.iter().enumerate() {
        writeln!(tsv, "{i}\t{}\t{}", c.id, spec.cell_hash(c)?)?;
    }
    let last = cells.len() - 1;
    let throttle = opt.max_parallel.map(|n| format!("%{n}")).unwrap_or_default();
    let partition = opt.partition.as_ref().map(|p| format!("#SBATCH --partition={p}\n")).unwrap_or_default();
    let (bin, work, sweep) = (quoted(&opt.binary.display().to_string()), quoted(&opt.workdir.display().to_string()), quoted(&sweep_abs.display().to_string()));
    let cells_file = quoted(&dir.join(CELLS_FILE).display().to_string());
    let logs = dir.join("logs");
    let array = format!(
        "#!/bin/bash\n\
         # safethrow sweep {name}: one array task per cell of the frozen list {CELLS_FILE}. A requeued task\n\
         # runs the same cell again and `sweep run` continues it from its checkpoint.\n\
         #SBATCH --job-name=safethrow-{name}\n\
         #SBATCH --array=0-{last}{throttle}\n\
         #SBATCH --cpus-per-task={cpus}\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --time={time}\n\
         {partition}\
         #SBATCH --requeue\n\
         #SBATCH --open-mode=append\n\
         #SBATCH --output={logs}/%A_%a.out\n\
         set -euo pipefail\n\
         cd {work}\n\
         id=$(awk -F'\\t' -v i=\"$SLURM_ARRAY_TASK_ID\" 'NR > 1 && $1 == i {{ print $2 }}' {cells_file})\n\
         if [ -z \"$id\" ]; then echo \"array index $SLURM_ARRAY_TASK_ID is not in {CELLS_FILE}\" >&2; exit 2; fi\n\
         echo \"task $SLURM_ARRAY_TASK_ID (restart ${{SLURM_RESTART_COUNT:-0}}) on $(hostname): cell $id\"\n\
         exec {bin} sweep run {sweep} --cells \"$id\" --eval-workers \"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
        name = spec.name,
        time = opt.time,
        logs = logs.display(),
    );
    let collect = format!(
        "#!/bin/bash\n\
         # Runs after every task of the array has ended (afterany), successful or not.\n\
         #SBATCH --job-name=safethrow-{name}-collect\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --time=00:30:00\n\
         {partition}\
         #SBATCH --output={logs}/collect_%j.out\n\
         set -euo pipefail\n\
         cd {work}\n\
         exec {bin} sweep collect {sweep}\n",
        name = spec.name,
        logs = logs.display(),
    );
    let submit = format!(
        "#!/bin/bash\n\
         # Submits the array, then the collect job that waits for all of it.\n\
         set -euo pipefail\n\
         here=\"$(cd \"$(dirname \"$0\")\" && pwd)\"\n\
         array=$(sbatch --parsable \"$here/{ARRAY_SCRIPT}\")\n\
         array=${{array%%;*}}\n\
         collect=$(sbatch --parsable --dependency=afterany:\"$array\" \"$here/{COLLECT_SCRIPT}\")\n\
         echo \"array job $array ({n} tasks), collect job ${{collect%%;*}}\"\n",
        n = cells.len(),
    );
    write_file(&dir.join(CELLS_FILE), &tsv, false)?;
    write_file(&dir.join(ARRAY_SCRIPT), &array, true)?;
    write_file(&dir.join(COLLECT_SCRIPT), &collect, true)?;
    write_file(&dir.join(SUBMIT_SCRIPT), &submit, true)?;
    Ok(Emitted { dir, cells: cells.len(), cpus_per_task: cpus })
}

fn write_file(path: &Path, text: &str, executable: bool) -> Result<()> {
    crate::pipeline::atomic_file::replace_atomically(path, |tmp| Ok(std::fs::write(tmp, text)?))?;
    if executable {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755)).with_context(|| format!("cannot make {} executable", path.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(dir: &Path) -> (SweepSpec, PathBuf) {
        let text = serde_json::json!({
            "name": "t", "out": dir.join("out"),
            "algorithms": ["sac", "td3"], "objects": ["milk"],
            "epr": {"train_obstacles": ["0", "3"], "steps": 100, "seeds": [0]},
            "evaluation": {"objects": ["milk"], "obstacles": [0, 3], "episodes": 4},
            "validation_seed": 900000000u64, "test_seed": 700000000u64
        });
        let path = dir.join("sweep.json");
        std::fs::write(&path, text.to_string()).unwrap();
        (SweepSpec::load(&path).unwrap(), path)
    }

    fn options(dir: &Path) -> SlurmOptions {
        SlurmOptions { partition: Some("debug".into()), time: "01:30:00".into(), max_parallel: Some(2), dir: Some(dir.join("slurm")), binary: "/opt/safethrow".into(), workdir: dir.to_path_buf() }
    }

    #[test]
    fn one_task_per_cell_in_plan_order_and_a_dependent_collect() {
        let dir = std::env::temp_dir().join(format!("safethrow-slurm-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (spec, path) = spec(&dir);
        let e = emit(&spec, &path, &options(&dir)).unwrap();
        assert_eq!(e.cells, 4);
        assert_eq!(e.cpus_per_task, 2, "1 worker + 1 learner thread by default");
        let tsv = std::fs::read_to_string(e.dir.join(CELLS_FILE)).unwrap();
        let ids: Vec<&str> = tsv.lines().skip(1).map(|l| l.split('\t').nth(1).unwrap()).collect();
        let plan_ids: Vec<String> = spec.cells().into_iter().map(|c| c.id).collect();
        assert_eq!(ids, plan_ids);
        let array = std::fs::read_to_string(e.dir.join(ARRAY_SCRIPT)).unwrap();
        for line in ["#SBATCH --array=0-3%2", "#SBATCH --cpus-per-task=2", "#SBATCH --requeue", "#SBATCH --partition=debug", "#SBATCH --time=01:30:00"] {
            assert!(array.contains(line), "{line} missing:\n{array}");
        }
        assert!(array.contains("sweep run") && array.contains("--cells \"$id\""));
        let submit = std::fs::read_to_string(e.dir.join(SUBMIT_SCRIPT)).unwrap();
        assert!(submit.contains("--dependency=afterany:"));
        let collect = std::fs::read_to_string(e.dir.join(COLLECT_SCRIPT)).unwrap();
        assert!(collect.contains("sweep collect"));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn bad_options_are_one_line_errors() {
        let dir = std::env::temp_dir().join(format!("safethrow-slurm-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (spec, path) = spec(&dir);
        let mut o = options(&dir);
        o.time = "ninety".into();
        assert!(emit(&spec, &path, &o).unwrap_err().to_string().contains("not a SLURM time"));
        let mut o = options(&dir);
        o.max_parallel = Some(0);
        assert!(emit(&spec, &path, &o).unwrap_err().to_string().contains("--max-parallel"));
        let mut o = options(&dir);
        o.partition = Some("a b".into());
        assert!(emit(&spec, &path, &o).unwrap_err().to_string().contains("not a partition name"));
        std::fs::remove_dir_all(&dir).ok();
    }
}

/// Hostile names: what the scripts run is what was asked for, and nothing else runs.
#[cfg(test)]
mod shell_tests {
    use super::*;

    const HOSTILE: &str = "it's a \"dir\" $(touch INJECTED_1) `touch INJECTED_2`\nnext; touch INJECTED_3";

    fn sweep_in(dir: &Path, name: &str) -> (SweepSpec, PathBuf) {
        let text = serde_json::json!({
            "name": name, "out": dir.join("out"),
            "algorithms": ["sac"], "objects": ["milk"],
            "epr": {"train_obstacles": ["0"], "steps": 100, "seeds": [0]},
            "evaluation": {"objects": ["milk"], "obstacles": [0], "episodes": 4},
            "validation_seed": 900000000u64, "test_seed": 700000000u64
        });
        let path = dir.join("sweep.json");
        std::fs::write(&path, text.to_string()).unwrap();
        (SweepSpec::load(&path).unwrap(), path)
    }

    fn no_injection(root: &Path) {
        for entry in walk(root) {
            let name = entry.file_name().unwrap_or_default().to_string_lossy().to_string();
            assert!(!name.starts_with("INJECTED_"), "a command ran: {}", entry.display());
        }
        for dir in [std::env::temp_dir(), std::env::current_dir().unwrap()] {
            for i in 1..=3 {
                assert!(!dir.join(format!("INJECTED_{i}")).exists(), "a command ran in {}", dir.display());
            }
        }
    }

    fn walk(root: &Path) -> Vec<PathBuf> {
        let mut out = Vec::new();
        let mut todo = vec![root.to_path_buf()];
        while let Some(d) = todo.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    todo.push(p.clone());
                }
                out.push(p);
            }
        }
        out
    }

    #[test]
    fn hostile_paths_are_quoted_and_hostile_sbatch_values_refused() {
        let root = std::env::temp_dir().join(format!("safethrow-slurm-hostile-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        // The sweep file, the working folder and the binary live under a hostile name.
        let work = root.join(HOSTILE);
        std::fs::create_dir_all(&work).unwrap();
        let (spec, sweep) = sweep_in(&work, "tiny");
        let record = root.join("argv.txt");
        let binary = work.join("safe throw $(touch INJECTED_1)");
        std::fs::write(&binary, format!("#!/bin/bash\nprintf '%s\\n' \"$PWD\" \"$@\" > '{}'\n", record.display())).unwrap();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&binary, std::fs::Permissions::from_mode(0o755)).unwrap();
        let opt = SlurmOptions { partition: None, time: "10".into(), max_parallel: None, dir: Some(root.join("slurm")), binary: binary.clone(), workdir: work.clone() };
        let e = emit(&spec, &sweep, &opt).unwrap();
        for script in [ARRAY_SCRIPT, COLLECT_SCRIPT, SUBMIT_SCRIPT] {
            let out = std::process::Command::new("bash").arg("-n").arg(e.dir.join(script)).output().unwrap();
            assert!(out.status.success(), "{script}: {}", String::from_utf8_lossy(&out.stderr));
        }
        // A dry run of the array task: it runs the binary with exactly the sweep's arguments.
        let out = std::process::Command::new("bash").arg(e.dir.join(ARRAY_SCRIPT)).env("SLURM_ARRAY_TASK_ID", "0").current_dir(&root).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let argv: Vec<String> = std::fs::read_to_string(&record).unwrap().trim_end_matches('\n').split('\n').map(str::to_string).collect();
        let sweep_abs = sweep.canonicalize().unwrap().display().to_string();
        // $PWD and the sweep path hold a newline: compare the printed lines as a whole.
        let expected = [work.canonicalize().unwrap().display().to_string(), "sweep".into(), "run".into(), sweep_abs.clone(), "--cells".into(), "sac-epr-k0-milk-s0".into(), "--eval-workers".into(), "1".into()].join("\n");
        assert_eq!(argv.join("\n"), expected);
        let out = std::process::Command::new("bash").arg(e.dir.join(COLLECT_SCRIPT)).current_dir(&root).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        assert!(std::fs::read_to_string(&record).unwrap().ends_with(&format!("sweep\ncollect\n{sweep_abs}\n")));
        no_injection(&root);

        // Where quoting cannot help (#SBATCH lines, comments) a hostile value is refused.
        let (hostile_name, path) = sweep_in(&work, "t $(touch INJECTED_1)\n#");
        let err = emit(&hostile_name, &path, &opt).unwrap_err().to_string();
        assert!(err.contains("the sweep name") && !err.contains('\n'), "{err}");
        let (spec, path) = sweep_in(&work, "tiny");
        let err = emit(&spec, &path, &SlurmOptions { dir: Some(work.join("slurm")), ..opt.clone() }).unwrap_err().to_string();
        assert!(err.contains("the scripts' folder"), "{err}");
        no_injection(&root);
        std::fs::remove_dir_all(&root).ok();
    }
}
