//! Isolation: the cell's iceoryx2 resources are owner-only, and another user can neither read
//! the cell's state nor command it. Real daemons; the other user is `nobody` (uid 65534),
//! switched to with util-linux `setpriv` (the test runs as root here and in CI).

use std::collections::BTreeMap;
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use cell_tests::{describe, json_lines, Cell};

/// Every file and folder below `root` with its mode.
fn modes(root: &Path) -> BTreeMap<PathBuf, (u32, bool)> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for entry in entries.flatten() {
            let Ok(meta) = std::fs::symlink_metadata(entry.path()) else { continue };
            if meta.is_dir() {
                stack.push(entry.path());
            }
            out.insert(entry.path(), (meta.permissions().mode() & 0o777, meta.is_dir()));
        }
    }
    out
}

fn iceoryx2_resources() -> BTreeMap<PathBuf, (u32, bool)> {
    let mut all = modes(Path::new("/tmp/iceoryx2"));
    all.extend(
        modes(Path::new("/dev/shm"))
            .into_iter()
            .filter(|(p, _)| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("iox2_"))),
    );
    all
}

#[test]
fn resources_are_owner_only_and_another_user_cannot_use_the_cell() {
    let cell = Cell::new("");
    let before = iceoryx2_resources();
    let up = cell.supervisor(&["up", "--detach", "--fast"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    let created: Vec<(PathBuf, (u32, bool))> =
        iceoryx2_resources().into_iter().filter(|(p, _)| !before.contains_key(p)).collect();
    let files = created.iter().filter(|(_, (_, dir))| !dir).count();
    assert!(files >= 20, "the cell's shared memory and node files: only {files} found");
    for (path, (mode, dir)) in &created {
        if *dir {
            // iceoryx2 gives its folders 0750: no one but the owner (and the owner's group, to
            // list names only) may enter; nothing for others.
            assert_eq!(mode & 0o007, 0, "{} is {mode:o}", path.display());
        } else {
            assert_eq!(mode & 0o077, 0, "{} is {mode:o}: readable or writable by others", path.display());
        }
    }

    let config = cell.config_path.to_str().unwrap();
    let as_nobody = |args: &[&str]| {
        let mut c = Command::new("setpriv");
        c.args(["--reuid=65534", "--regid=65534", "--clear-groups"])
            .arg(cell_tests::bin_dir().join("supervisor"))
            .args(["--config", config])
            .args(args)
            .env("CELL_BIN_DIR", cell_tests::bin_dir())
            .current_dir("/tmp")
            .stdin(Stdio::null());
        c.output().expect("util-linux setpriv")
    };
    let status = as_nobody(&["status", "--json"]);
    assert_ne!(status.status.code(), Some(0), "another user read the cell's status: {}", describe(&status));
    let start = as_nobody(&["start", "--detach"]);
    assert_ne!(start.status.code(), Some(0), "another user started a cycle: {}", describe(&start));
    assert_eq!(start.status.code(), Some(3), "{}", describe(&start));
    let err = String::from_utf8_lossy(&start.stderr);
    assert!(
        err.contains("not visible to you") && err.contains("sudo -u cell"),
        "says why and what to do: {err}"
    );

    // The owner's cell is untouched: idle, no cycle, no fault.
    let mine = json_lines(&cell.supervisor(&["status", "--json"])).remove(0);
    assert_eq!(mine["planner"]["phase"], "idle", "{mine}");
    assert_eq!(mine["motion"]["state"], "standstill", "{mine}");
    // And the files are still the owner's.
    let uid = std::fs::metadata(cell.dir()).unwrap().uid();
    for (path, _) in created.iter().filter(|(p, _)| p.exists()) {
        assert_eq!(std::fs::metadata(path).unwrap().uid(), uid, "{}", path.display());
    }
}
