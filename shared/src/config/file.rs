//! Reading a file the user named (`--config`, a run record's summary or recording): only a
//! regular file, and only up to a size cap. Opening a FIFO for reading waits for a writer
//! (the CLI hung for good), a device can be endless (`/dev/zero`), a directory is not a
//! file: each is refused at once, naming the path and what is allowed.

use std::fs::{File, Metadata};
use std::io::Read;
use std::os::unix::fs::FileTypeExt;
use std::path::Path;

/// The most a configuration file may hold (the whole documented default is about 20 KiB).
pub const CONFIG_MAX_BYTES: u64 = 1 << 20;

/// `bytes` as the caps are written: whole KiB, MiB or GiB when it is one.
pub fn cap_text(bytes: u64) -> String {
    match bytes {
        b if b >= 1 << 30 && b % (1 << 30) == 0 => format!("{} GiB", b >> 30),
        b if b >= 1 << 20 && b % (1 << 20) == 0 => format!("{} MiB", b >> 20),
        b if b >= 1 << 10 && b % (1 << 10) == 0 => format!("{} KiB", b >> 10),
        b => format!("{b} bytes"),
    }
}

/// What a non-regular file is, in words.
fn kind_of(metadata: &Metadata) -> &'static str {
    let t = metadata.file_type();
    match () {
        _ if t.is_dir() => "a directory",
        _ if t.is_fifo() => "a FIFO (named pipe)",
        _ if t.is_char_device() => "a character device",
        _ if t.is_block_device() => "a block device",
        _ if t.is_socket() => "a socket",
        _ => "not a regular file",
    }
}

/// Refuses anything but a regular file of at most `max_bytes`.
fn check(metadata: &Metadata, max_bytes: u64, allowed: &str) -> Result<(), String> {
    if !metadata.is_file() {
        return Err(format!("it is {}; {allowed}", kind_of(metadata)));
    }
    if metadata.len() > max_bytes {
        return Err(format!("it holds {} bytes; {allowed}", metadata.len()));
    }
    Ok(())
}

/// The bytes of `path` if it is a regular file of at most `max_bytes`; else why not (the
/// path is the caller's to name; `what` names the file in the message: "a configuration
/// file"). The path is looked at before it is opened, so a FIFO is never opened (which
/// would block); the opened file is looked at again (it may have been replaced in
/// between), and no more than the cap is read (it may grow while read).
pub fn read_regular_file(path: &Path, max_bytes: u64, what: &str) -> Result<Vec<u8>, String> {
    let allowed = format!("{what} must be a regular file of at most {}", cap_text(max_bytes));
    check(&std::fs::metadata(path).map_err(|e| e.to_string())?, max_bytes, &allowed)?;
    let file = File::open(path).map_err(|e| e.to_string())?;
    check(&file.metadata().map_err(|e| e.to_string())?, max_bytes, &allowed)?;
    let mut bytes = Vec::new();
    file.take(max_bytes + 1).read_to_end(&mut bytes).map_err(|e| e.to_string())?;
    if bytes.len() as u64 > max_bytes {
        return Err(format!("it grew past {} while read; {allowed}", cap_text(max_bytes)));
    }
    Ok(bytes)
}

/// [`read_regular_file`] of a text file.
pub fn read_regular_text(path: &Path, max_bytes: u64, what: &str) -> Result<String, String> {
    String::from_utf8(read_regular_file(path, max_bytes, what)?)
        .map_err(|e| format!("it is not UTF-8 text ({e}); {what} must be UTF-8 text"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn folder(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("read-regular-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_regular_file_within_the_cap_is_read() {
        let dir = folder("ok");
        let path = dir.join("a.toml");
        std::fs::write(&path, "x = 1\n").unwrap();
        assert_eq!(read_regular_text(&path, 6, "a file").unwrap(), "x = 1\n");
        let err = read_regular_text(&path, 5, "a file").unwrap_err();
        assert_eq!(err, "it holds 6 bytes; a file must be a regular file of at most 5 bytes");
        std::fs::remove_dir_all(dir).unwrap();
    }

    /// A FIFO with no writer: opening it would block for good; refused at once.
    #[test]
    fn a_fifo_a_directory_and_a_device_are_refused_without_blocking() {
        let dir = folder("special");
        let fifo = dir.join("fifo");
        let status = std::process::Command::new("mkfifo").arg(&fifo).status().unwrap();
        assert!(status.success());
        let cases = [
            (fifo.as_path(), "a FIFO"),
            (dir.as_path(), "a directory"),
            (Path::new("/dev/zero"), "a character device"),
        ];
        for (path, kind) in cases {
            let err = read_regular_file(path, CONFIG_MAX_BYTES, "a configuration file").unwrap_err();
            assert!(err.starts_with(&format!("it is {kind}")), "{}: {err}", path.display());
            assert!(err.ends_with("a configuration file must be a regular file of at most 1 MiB"), "{err}");
        }
        std::fs::remove_dir_all(dir).unwrap();
    }
}
