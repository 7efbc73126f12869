//! Output files: checked before any work starts, written whole or not at all.
//!
//! A typo in an output path must not cost a finished run, and a crash or a
//! kill must not leave a torn PNG, CSV or JSON behind. So every command checks
//! its output paths with [`check_writable`] before the first trajectory, and
//! every file is written by [`write_atomic`]: to a temporary name in the same
//! folder, synced, then renamed over the target (a rename within a folder is
//! atomic on POSIX file systems).

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::BasinsError;

/// The folder a file `path` goes into (`.` for a bare file name).
fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Refuse `path` as an output unless its folder exists, is a folder, and
/// takes a new file (tried by creating and removing one), and `path` itself
/// is not a folder. `what` names the flag in the error (`-o`, `--data`).
pub fn check_writable(path: &Path, what: &str) -> Result<(), BasinsError> {
    let refuse = |why: String| {
        BasinsError::invalid(format!(
            "{what} {}: {why} (checked before any work starts)",
            path.display()
        ))
    };
    if path.as_os_str().is_empty() {
        return Err(refuse("an empty path".into()));
    }
    if path.is_dir() {
        return Err(refuse("is a folder, not a file".into()));
    }
    let folder = folder_of(path);
    if !folder.exists() {
        return Err(refuse(format!(
            "the folder {} does not exist",
            folder.display()
        )));
    }
    if !folder.is_dir() {
        return Err(refuse(format!("{} is not a folder", folder.display())));
    }
    let probe = temp_name(path, "probe");
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(refuse(format!(
            "the folder {} is not writable: {e}",
            folder.display()
        ))),
    }
}

/// [`check_writable`] for each `(path, flag)` that is set.
pub fn check_all<'a>(
    outputs: impl IntoIterator<Item = (Option<&'a Path>, &'a str)>,
) -> Result<(), BasinsError> {
    outputs
        .into_iter()
        .filter_map(|(p, what)| p.map(|p| (p, what)))
        .try_for_each(|(p, what)| check_writable(p, what))
}

/// A hidden sibling of `path` for writing (same folder, so the rename is atomic).
fn temp_name(path: &Path, tag: &str) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    folder_of(path).join(format!(".{name}.{tag}-{}", std::process::id()))
}

/// Write `path` whole or not at all: `fill` writes to a temporary file in the
/// same folder, which is synced and renamed over `path`. On any error the
/// temporary file is removed and `path` is untouched.
pub fn write_atomic(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), BasinsError> {
    let tmp = temp_name(path, "partial");
    let result = (|| {
        let file = std::fs::File::create(&tmp)?;
        let mut out = std::io::BufWriter::new(file);
        fill(&mut out)?;
        let file = out.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        BasinsError::io(path, e)
    })
}

/// [`write_atomic`] of bytes.
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), BasinsError> {
    write_atomic(path, |out| out.write_all(bytes))
}

/// An RGBA image as PNG, atomically.
pub fn save_png_atomic(image: &image::RgbaImage, path: &Path) -> Result<(), BasinsError> {
    let png =
        png_bytes(image).map_err(|e| BasinsError::Format(format!("{}: {e}", path.display())))?;
    write_bytes_atomic(path, &png)
}

/// The PNG file of `image`, in memory (what [`save_png_atomic`] writes; a
/// browser offers it as a download).
pub fn png_bytes(image: &image::RgbaImage) -> Result<Vec<u8>, image::ImageError> {
    let mut png = Vec::new();
    image.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
    Ok(png)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_folder_is_refused_with_its_name() {
        let e = check_writable(Path::new("/nonexistent-basins-dir/x.png"), "-o").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("-o") && msg.contains("/nonexistent-basins-dir"),
            "{msg}"
        );
    }

    #[test]
    fn a_folder_is_not_a_file() {
        let dir = std::env::temp_dir();
        assert!(check_writable(&dir, "--data").is_err());
        assert!(check_writable(&dir.join("basins-ok.csv"), "--data").is_ok());
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let dir = std::env::temp_dir().join(format!("basins-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("table.csv");
        std::fs::write(&path, "old").unwrap();
        let err = write_atomic(&path, |out| {
            out.write_all(b"half")?;
            Err(std::io::Error::other("disk full"))
        });
        assert!(err.is_err());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
        write_bytes_atomic(&path, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(left.len(), 1, "a temporary file was left behind");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
