//! Whole-or-absent, durable files: write to a temporary name of this writer's own beside the
//! target, flush it to the disk, rename it over the target, then flush the folder, so neither a
//! crash mid-write nor a power loss after the rename leaves a torn or empty checkpoint, policy,
//! config or CSV, and two writers in one folder never share a temporary file.
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Calls `write` on a temporary path next to `path`, then moves the result into place durably.
/// On failure the temporary file is removed and the old file, if any, is untouched.
pub fn replace_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let tmp = temporary_beside(path);
    let done = write(&tmp).with_context(|| format!("cannot write {}", path.display())).and_then(|()| {
        // fsync reaches the file's pages whichever descriptor wrote them.
        std::fs::File::open(&tmp).and_then(|f| f.sync_all()).with_context(|| format!("cannot flush {} to disk", tmp.display()))?;
        std::fs::rename(&tmp, path).with_context(|| format!("cannot move {} into place", path.display()))
    });
    if done.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    done?;
    sync_folder(path)
}

/// Flushes the folder holding `path`, so a rename into it survives a power loss.
fn sync_folder(path: &Path) -> Result<()> {
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    std::fs::File::open(folder).and_then(|f| f.sync_all()).with_context(|| format!("cannot flush folder {} to disk", folder.display()))
}

/// Serializable rows as a CSV file (header from the first row's fields), whole or absent.
pub fn write_csv_rows<T: serde::Serialize>(path: &Path, rows: &[T]) -> Result<()> {
    replace_atomically(path, |tmp| {
        let mut w = csv::Writer::from_path(tmp)?;
        for r in rows {
            w.serialize(r)?;
        }
        w.flush()?;
        Ok(())
    })
}

/// `<name>.<pid>.<n>.tmp`: unique to this process and this write.
fn temporary_beside(path: &Path) -> PathBuf {
    static WRITES: AtomicU64 = AtomicU64::new(0);
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(format!(".{}.{}.tmp", std::process::id(), WRITES.fetch_add(1, Ordering::Relaxed)));
    path.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_leaves_the_old_file() {
        let dir = std::env::temp_dir().join(format!("safethrow-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("run.json");
        replace_atomically(&path, |tmp| Ok(std::fs::write(tmp, "old")?)).unwrap();
        let err = replace_atomically(&path, |tmp| {
            std::fs::write(tmp, "half")?;
            anyhow::bail!("disk full")
        });
        assert!(err.is_err());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
        replace_atomically(&path, |tmp| Ok(std::fs::write(tmp, "new")?)).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(left, vec![std::ffi::OsString::from("run.json")], "no temporary file is left, failed or not");
        std::fs::remove_dir_all(&dir).ok();
    }

    /// Writers in one folder (threads here; processes alike: the name holds the pid) each
    /// write their own temporary file: the target is always one writer's whole file.
    #[test]
    fn concurrent_writers_never_share_a_temporary_file() {
        let dir = std::env::temp_dir().join(format!("safethrow-atomic-many-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("cell.csv");
        std::thread::scope(|s| {
            for w in 0..4u8 {
                let path = &path;
                s.spawn(move || {
                    for _ in 0..50 {
                        let body = vec![b'a' + w; 64 * 1024];
                        replace_atomically(path, |tmp| Ok(std::fs::write(tmp, &body)?)).unwrap();
                        let now = std::fs::read(path).unwrap();
                        assert!(now.len() == 64 * 1024 && now.iter().all(|&b| b == now[0]), "a torn file");
                    }
                });
            }
        });
        std::fs::remove_dir_all(&dir).ok();
    }
}
