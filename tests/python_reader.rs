//! The independent reader of the recordings: Python's `mcap` package (and `jsonschema`),
//! the outside view of what Foxglove and a user's scripts read. The tests install it
//! themselves, once, into `target/python-reader/` (pinned versions, from PyPI), so the
//! README's test command needs nothing installed by hand. A machine where it cannot be
//! installed fails the test that needs it, saying why; it never passes silently.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

/// The packages and the versions the reader is checked against.
const PACKAGES: [&str; 2] = ["mcap==1.6.0", "jsonschema==4.26.0"];

/// One installer at a time within a test binary; across binaries the install goes to a
/// temporary folder renamed into place, so a reader never sees half an install.
static INSTALLING: Mutex<()> = Mutex::new(());

/// `python3` with the reader's packages importable, for a script of `tests/`.
pub fn python3() -> Command {
    let packages = installed();
    let mut command = Command::new("python3");
    command.env("PYTHONPATH", &packages).env("PYTHONDONTWRITEBYTECODE", "1");
    command
}

/// `target/python-reader/<versions>`, installed if it is not there yet.
fn installed() -> PathBuf {
    let _one = INSTALLING.lock().unwrap_or_else(|e| e.into_inner());
    let target = crate::bin_dir().parent().expect("target/").to_path_buf();
    let folder = target.join("python-reader").join(PACKAGES.join("+").replace("==", "-"));
    if folder.join("mcap").is_dir() && folder.join("jsonschema").is_dir() {
        return folder;
    }
    std::fs::create_dir_all(folder.parent().expect("a parent")).expect("target/python-reader");
    let partial = folder.with_extension(format!("partial-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&partial);
    let out = Command::new("python3")
        .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", "--no-cache-dir"])
        .arg("--target")
        .arg(&partial)
        .args(PACKAGES)
        .output()
        .unwrap_or_else(|e| panic!("the recording reader needs python3 with pip ({e}); install Python 3"));
    assert!(
        out.status.success(),
        "cannot install the recording reader ({}) into {}: pip said:\n{}",
        PACKAGES.join(", "),
        partial.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    match std::fs::rename(&partial, &folder) {
        Ok(()) => {}
        // Another test binary installed it meanwhile: theirs is as good.
        Err(_) if folder.join("mcap").is_dir() => {
            let _ = std::fs::remove_dir_all(&partial);
        }
        Err(e) => panic!("cannot move the reader into {}: {e}", folder.display()),
    }
    folder
}

/// A script of `tests/` by name.
pub fn script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(name)
}
