//! Output files of the Damaging Beam Model, two things only:
//!
//! * [`write_atomic`]: a file written whole or not at all (a temporary file
//!   in the same directory, synced, then renamed onto the name), so that a
//!   killed run leaves either the old file or the whole new one;
//! * [`vtu`]: VTK XML unstructured grids (`.vtu`: vertices, lines, polygons,
//!   polyhedra with point and cell data, base64 binary) and their time
//!   collections (`.pvd`), as ParaView, VTK and meshio read them.
//!
//! Every writer of the workspace (specimen files, CSV, JSON, checkpoints,
//! plots, VTK) goes through [`write_atomic`].
//!
//! ```
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("a.txt");
//! dem_io::write_atomic(&path, |w| w.write_all(b"whole")).unwrap();
//! assert_eq!(std::fs::read(&path).unwrap(), b"whole");
//! ```
#![deny(missing_docs)]

use std::io::{self, Write};
use std::path::Path;

pub mod vtu;

/// Writes `path` atomically: `write` fills a temporary file in the same
/// directory (buffered), which is flushed, given ordinary permissions
/// (0644 on Unix; temporary files are private), synced and renamed onto
/// `path`. On any error the temporary file is removed and `path` is left
/// as it was. The error is the failed operation's; the caller names the
/// file.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let tmp = tempfile::NamedTempFile::new_in(dir)?;
    {
        let mut w = io::BufWriter::new(tmp.as_file());
        write(&mut w)?;
        w.flush()?;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        (tmp.as_file()).set_permissions(std::fs::Permissions::from_mode(0o644))?;
    }
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_write_replaces_the_first_whole() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.json");
        write_atomic(&path, |w| w.write_all(b"one")).unwrap();
        write_atomic(&path, |w| w.write_all(b"two")).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.csv");
        write_atomic(&path, |w| w.write_all(b"old")).unwrap();
        let e = write_atomic(&path, |w| {
            w.write_all(b"half of the new")?;
            Err(io::Error::other("disk full"))
        })
        .unwrap_err();
        assert_eq!(e.to_string(), "disk full");
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[cfg(unix)]
    #[test]
    fn outputs_are_ordinary_files() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("b");
        write_atomic(&path, |w| w.write_all(b"x")).unwrap();
        let mode = std::fs::metadata(&path).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o644);
    }
}
