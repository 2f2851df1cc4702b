//! Writing files so that a reader never sees half of one: a temporary
//! name, flushed, then renamed ([`write_atomic`]), and the clean-up of
//! what a killed process left behind.

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically: a temporary file in the same
/// directory, flushed to disk, then renamed over `path` (and the
/// directory flushed): a reader, or a run killed at any instant, sees the
/// old file or the new one, never part of one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp.{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        let (first, rest) = bytes.split_at(bytes.len() / 2);
        f.write_all(first)?;
        crate::fault::stall_if_writing(&name);
        f.write_all(rest)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)?;
        // The rename itself reaches the disk with the directory.
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Removes the temporary files [`write_atomic`] left in `dir` when its
/// process was killed before the rename (`.NAME.tmp.PID` where no process
/// PID runs any more), so a killed run leaves nothing half-written behind
/// once the next run starts there. Errors are ignored: a file that cannot
/// be removed is harmless, never read.
pub fn remove_stale_temporaries(dir: &Path) {
    remove_files_of_dead_processes(dir, |name| {
        name.strip_prefix('.')
            .and_then(|n| n.rsplit_once(".tmp."))
            .and_then(|(_, pid)| pid.parse().ok())
    });
}

/// Removes the files in `dir` whose owner, the process id `owner` reads
/// from a file's name (`None`: not such a file), no longer runs on this
/// host. Does nothing where that cannot be told (no `/proc`); errors are
/// ignored.
pub fn remove_files_of_dead_processes(dir: &Path, owner: impl Fn(&str) -> Option<u32>) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let pid = owner(&entry.file_name().to_string_lossy());
        if pid.is_some_and(|p| !Path::new("/proc").join(p.to_string()).exists()) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}
