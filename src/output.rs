//! Writing result files so that an interrupted run never leaves one that looks complete.

use std::io::Write;
use std::path::{Path, PathBuf};

/// `.<name>.<tag>-<pid>` beside `path`: where a file or directory is written before it is
/// renamed into place (hidden, and matched by `*.tmp-*` in `.gitignore` for tag `tmp`).
pub fn temp_path(path: &Path, tag: &str) -> std::io::Result<PathBuf> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| std::io::Error::other(format!("not a file path: {}", path.display())))?;
    Ok(dir.join(format!(
        ".{}.{tag}-{}-{}",
        name.to_string_lossy(),
        host(),
        std::process::id()
    )))
}

/// This machine's name (for temporary names that stay unique on a filesystem that several
/// hosts share, as cluster nodes do), or `host` where it cannot be read.
fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|h| {
            h.trim()
                .chars()
                .filter(|c| c.is_ascii_alphanumeric() || *c == '-')
                .collect::<String>()
        })
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "host".into())
}

/// The name of the lock file of a report directory.
pub const LOCK: &str = ".laservs.lock";

/// A report directory held by one process: an exclusive lock on its [`LOCK`] file, released
/// when this is dropped (or the process dies).
pub struct DirectoryLock {
    _file: std::fs::File,
}

/// Takes `dir`'s lock (creating `dir`), or says that another run holds it. Only a run that
/// holds the lock writes temporaries there, so once it is taken any left are stale
/// ([`remove_temporaries`]).
pub fn lock_directory(dir: &Path, flag: &str) -> anyhow::Result<DirectoryLock> {
    std::fs::create_dir_all(dir)
        .map_err(|e| anyhow::anyhow!("cannot create {} ({flag}): {e}", dir.display()))?;
    let path = dir.join(LOCK);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| anyhow::anyhow!("cannot write {} ({flag}): {e}", path.display()))?;
    match file.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => anyhow::bail!(
            "{} ({flag}) is in use by another laservs run; wait for it, or choose another directory",
            dir.display()
        ),
        Err(std::fs::TryLockError::Error(e)) => {
            anyhow::bail!("cannot lock {} ({flag}): {e}", path.display())
        }
    }
    Ok(DirectoryLock { _file: file })
}

/// Removes the temporary files and directories that killed runs left in `dir`
/// (`.<name>.tmp-*`, `.<name>.old-*`); call it holding `dir`'s lock.
pub fn remove_temporaries(dir: &Path, flag: &str) -> anyhow::Result<()> {
    for entry in std::fs::read_dir(dir)
        .map_err(|e| anyhow::anyhow!("cannot read {} ({flag}): {e}", dir.display()))?
        .flatten()
    {
        let name = entry.file_name().to_string_lossy().into_owned();
        let stale = name.starts_with('.') && (name.contains(".tmp-") || name.contains(".old-"));
        if stale {
            let p = entry.path();
            let removed = if p.is_dir() {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
            removed.map_err(|e| at_path("remove the stale temporary", &p, e))?;
        }
    }
    Ok(())
}

/// The environment variable of the fault hook ([`fault`]).
pub const FAULT: &str = "LASERVS_FAULT";

/// A deterministic kill for tests of interruption: where `LASERVS_FAULT` names `stage`
/// (`part:K` after the K-th part of the table, `table` once it is assembled, `spill` after a
/// statistics sort writes a spill file, `statistics`,
/// `recording`, `plots`), the process aborts there, as `kill -9` would stop it: no destructor
/// runs and nothing more is written.
pub fn fault(stage: &str) {
    if std::env::var_os(FAULT).is_some_and(|v| v == stage) {
        std::process::abort();
    }
}

/// `e` with the path it happened at (and what was being done) in its message: an OS error
/// alone ("File exists (os error 17)") does not say which file.
pub fn at_path(what: &str, path: &Path, e: std::io::Error) -> std::io::Error {
    std::io::Error::new(e.kind(), format!("cannot {what} {}: {e}", path.display()))
}

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename. An
/// error names the path.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = temp_path(path, "tmp")?;
    if let Some(dir) = tmp.parent() {
        std::fs::create_dir_all(dir).map_err(|e| at_path("create the directory", dir, e))?;
    }
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(|e| at_path("write", path, e))
}

/// Refuses a directory to write into that cannot be one: `dir` or a parent of it is an
/// existing file. Checked before any work, so nothing is computed for a report that cannot be
/// written; `flag` says where the path came from (`--out`, say).
pub fn check_directory(dir: &Path, flag: &str) -> std::io::Result<()> {
    for d in dir.ancestors().filter(|d| !d.as_os_str().is_empty()) {
        if let Ok(meta) = std::fs::metadata(d) {
            if meta.is_dir() {
                return Ok(());
            }
            let what = if d == dir {
                "is a file, not a directory".to_string()
            } else {
                format!("is below {}, a file", d.display())
            };
            return Err(std::io::Error::new(
                std::io::ErrorKind::NotADirectory,
                format!("{} ({flag}) {what}", dir.display()),
            ));
        }
    }
    Ok(())
}

/// A plain-text table: the first column left-aligned, the others right-aligned, two spaces
/// between columns, one line per row after the header.
pub fn text_table(header: &[&str], rows: &[Vec<String>]) -> String {
    let widths: Vec<usize> = (0..header.len())
        .map(|c| {
            rows.iter()
                .map(|r| r[c].chars().count())
                .chain([header[c].chars().count()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let line = |cells: Vec<&str>| {
        let padded: Vec<String> = cells
            .iter()
            .zip(&widths)
            .enumerate()
            .map(|(i, (s, w))| {
                if i == 0 {
                    format!("{s:<w$}")
                } else {
                    format!("{s:>w$}")
                }
            })
            .collect();
        padded.join("  ").trim_end().to_string() + "\n"
    };
    let mut out = line(header.to_vec());
    for r in rows {
        out += &line(r.iter().map(String::as_str).collect());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_align_their_columns() {
        let t = text_table(
            &["law", "n"],
            &[
                vec!["epipolar".into(), "7".into()],
                vec!["x".into(), "1234".into()],
            ],
        );
        assert_eq!(t, "law          n\nepipolar     7\nx         1234\n");
    }

    #[test]
    fn writes_and_replaces_without_leftovers() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/out.json");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(dir.path().join("sub")).unwrap().collect();
        assert_eq!(names.len(), 1);
    }

    #[test]
    fn a_failed_write_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        // The target is a directory: the rename fails, and the temporary file is removed.
        let path = dir.path().join("taken");
        std::fs::create_dir(&path).unwrap();
        std::fs::write(path.join("x"), b"x").unwrap();
        assert!(write_atomic(&path, b"data").is_err());
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1);
    }
}
