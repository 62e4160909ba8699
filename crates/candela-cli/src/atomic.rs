//! Writing files so that a crash never leaves half a file where a good one was
//! (DESIGN.md: write beside the target, then rename).

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// A temporary path beside `target` that keeps its extension (some encoders pick the
/// format from it).
pub fn temp_path_for(target: &Path) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let ext = target
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    target.with_file_name(format!(".{name}.{}.tmp{ext}", std::process::id()))
}

/// Move a finished temporary file onto `target`, removing it on failure.
pub fn commit(temp: &Path, target: &Path) -> Result<()> {
    fs::rename(temp, target)
        .inspect_err(|_| {
            let _ = fs::remove_file(temp);
        })
        .with_context(|| format!("cannot move {} to {}", temp.display(), target.display()))
}

/// Write `bytes` to `target` atomically.
pub fn write(target: &Path, bytes: &[u8]) -> Result<()> {
    let temp = temp_path_for(target);
    let result = (|| -> std::io::Result<()> {
        let mut f = fs::File::create(&temp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&temp);
        return Err(e).with_context(|| format!("cannot write {}", target.display()));
    }
    commit(&temp, target)
}
