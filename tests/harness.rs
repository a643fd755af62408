//! Test harness: a cell of real processes on a prefix of its own.
//!
//! Each [`Cell`] writes its own configuration file (so every process, and the clean-up,
//! sees the same prefix), runs the real `supervisor` binary against it, and on drop stops
//! whatever is still running on that prefix and reaps every child.

use std::collections::HashMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use cell_shared::messages::GroundTruth;
use cell_shared::services;
use cell_shared::services::Subscriber;
use iceoryx2::prelude::*;
use serde_json::Value;

pub mod pingpong;
pub mod processes;
pub mod python_reader;
pub mod slots;

static NEXT_CELL: AtomicU32 = AtomicU32::new(0);

/// The cell's binaries the tests run.
const BINARIES: [&str; 6] = ["supervisor", "plant-sim", "motion", "planner", "recorder", "experiment"];

/// Folder holding the built binaries (the test executable lives in `<that>/deps`); panics
/// naming the first one missing.
pub fn bin_dir() -> PathBuf {
    built_bin_dir().unwrap_or_else(|missing| {
        panic!("{missing} not built; run `cargo build --release --workspace` before the tests (see README)")
    })
}

/// [`bin_dir`], or the path of the first binary missing from it.
fn built_bin_dir() -> Result<PathBuf, String> {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe.parent().and_then(Path::parent).expect("target/<profile>").to_path_buf();
    match BINARIES.iter().map(|name| dir.join(name)).find(|path| !path.is_file()) {
        Some(missing) => Err(missing.display().to_string()),
        None => Ok(dir),
    }
}

pub struct Cell {
    pub prefix: String,
    pub config_path: PathBuf,
    dir: PathBuf,
    children: Vec<Child>,
    /// What each background supervisor has printed so far, by its index in `children`.
    printed: HashMap<usize, Printed>,
    _slot: Option<slots::Slot>,
}

/// A background supervisor's stdout, read as it comes so a test can wait for one line.
struct Printed {
    bytes: Arc<Mutex<Vec<u8>>>,
    reader: JoinHandle<()>,
}

impl Printed {
    fn read_from(mut stdout: std::process::ChildStdout) -> Self {
        let bytes = Arc::new(Mutex::new(Vec::new()));
        let sink = Arc::clone(&bytes);
        let reader = std::thread::spawn(move || {
            let mut chunk = [0u8; 4096];
            while let Ok(n) = stdout.read(&mut chunk) {
                if n == 0 {
                    break;
                }
                sink.lock().unwrap().extend_from_slice(&chunk[..n]);
            }
        });
        Printed { bytes, reader }
    }

    /// The JSON lines complete so far.
    fn lines(&self) -> Vec<Value> {
        let bytes = self.bytes.lock().unwrap();
        let text = String::from_utf8_lossy(&bytes);
        let complete = text.rfind('\n').map_or("", |end| &text[..end]);
        complete.lines().filter_map(|line| serde_json::from_str(line).ok()).collect()
    }
}

impl Cell {
    /// A cell whose config file holds `toml_body` plus its own prefix, sharing the machine
    /// with the binary's other tests ([`slots`]).
    pub fn new(toml_body: &str) -> Self {
        Self::with_slot(toml_body, Some(slots::shared()))
    }

    /// A cell with the machine to itself: for a test that measures the servo's timing.
    pub fn alone(toml_body: &str) -> Self {
        Self::with_slot(toml_body, Some(slots::alone()))
    }

    /// Two cells on different prefixes, side by side, with the machine to themselves.
    pub fn pair(toml_body: &str) -> (Self, Self) {
        (Self::with_slot(toml_body, Some(slots::alone())), Self::with_slot(toml_body, None))
    }

    fn with_slot(toml_body: &str, slot: Option<slots::Slot>) -> Self {
        iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
        let prefix = format!("t{}x{}", std::process::id(), NEXT_CELL.fetch_add(1, Ordering::Relaxed));
        let dir = std::env::temp_dir().join(format!("cell-test-{prefix}"));
        std::fs::create_dir_all(&dir).unwrap();
        let config_path = dir.join("cell.toml");
        let body = format!("[cell]\nprefix = \"{prefix}\"\n{toml_body}");
        std::fs::write(&config_path, body).unwrap();
        Cell { prefix, config_path, dir, children: Vec::new(), printed: HashMap::new(), _slot: slot }
    }

    /// The supervisor on this cell's configuration, in its folder (stdio as the caller sets it).
    pub fn command(&self, args: &[&str]) -> Command {
        let mut c = Command::new(bin_dir().join("supervisor"));
        // Run records (`supervisor.runs_dir`, relative) land in this cell's own folder.
        c.arg("--config")
            .arg(&self.config_path)
            .args(args)
            .env("CELL_BIN_DIR", bin_dir())
            .current_dir(&self.dir);
        c
    }

    /// Runs the supervisor with another configuration file than the cell's own.
    pub fn supervisor_with_config(&self, config: &Path, args: &[&str]) -> Output {
        Command::new(bin_dir().join("supervisor"))
            .arg("--config")
            .arg(config)
            .args(args)
            .env("CELL_BIN_DIR", bin_dir())
            .current_dir(&self.dir)
            .stdin(Stdio::null())
            .output()
            .expect("run supervisor")
    }

    /// Runs the supervisor to completion.
    pub fn supervisor(&self, args: &[&str]) -> Output {
        self.command(args).stdin(Stdio::null()).output().expect("run supervisor")
    }

    /// Starts the supervisor in the background; reaped on drop.
    pub fn spawn_supervisor(&mut self, args: &[&str]) -> usize {
        let mut child = self
            .command(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let printed = Printed::read_from(child.stdout.take().expect("a piped stdout"));
        self.children.push(child);
        self.printed.insert(self.children.len() - 1, printed);
        self.children.len() - 1
    }

    /// Starts a foreground `up` (`args` begin with "up" and hold `--json`) and waits until
    /// it says the cell is up. Not the cell's status: `up` waits for more than status shows
    /// (the plant's settling periods, the recorder), and a daemon that dies before then
    /// fails `up` ("failed to come up") instead of being restarted.
    pub fn spawn_up(&mut self, args: &[&str]) -> usize {
        assert!(
            args.first() == Some(&"up") && args.contains(&"--json"),
            "spawn_up runs `up --json`: {args:?}"
        );
        let up = self.spawn_supervisor(args);
        self.wait_for_line(up, Duration::from_secs(30), |v| v["event"] == "up");
        up
    }

    /// Waits until the background supervisor `index` prints a JSON line `wanted` accepts;
    /// panics with its output if it exits first or `timeout` passes.
    pub fn wait_for_line(
        &mut self,
        index: usize,
        timeout: Duration,
        wanted: impl Fn(&Value) -> bool,
    ) -> Value {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(line) = self.printed[&index].lines().into_iter().find(&wanted) {
                return line;
            }
            let exited = self.children[index].try_wait().unwrap().is_some();
            if exited || Instant::now() > deadline {
                let _ = self.children[index].kill();
                let out = self.wait_supervisor(index, Duration::from_secs(5));
                panic!(
                    "the supervisor never printed the line awaited within {timeout:?}: {}",
                    describe(&out)
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    pub fn child_pid(&self, index: usize) -> i32 {
        self.children[index].id() as i32
    }

    /// Waits for a background supervisor and returns its output.
    pub fn wait_supervisor(&mut self, index: usize, timeout: Duration) -> Output {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(_status) = self.children[index].try_wait().unwrap() {
                let child =
                    std::mem::replace(&mut self.children[index], Command::new("true").spawn().unwrap());
                let mut output = child.wait_with_output().unwrap();
                if let Some(printed) = self.printed.remove(&index) {
                    printed.reader.join().expect("the stdout reader");
                    output.stdout =
                        Arc::try_unwrap(printed.bytes).expect("the reader is done").into_inner().unwrap();
                }
                return output;
            }
            assert!(Instant::now() < deadline, "supervisor did not finish within {timeout:?}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Starts one daemon binary (plant-sim, motion, planner) on this cell's config; reaped on drop.
    pub fn spawn_daemon(&mut self, role: &str) -> u32 {
        self.spawn_daemon_with_env(role, &[])
    }

    pub fn spawn_daemon_with_env(&mut self, role: &str, env: &[(&str, &str)]) -> u32 {
        let mut command = Command::new(bin_dir().join(role));
        command.envs(env.iter().copied()).arg("--config").arg(&self.config_path).stderr(Stdio::null());
        self.adopt(command)
    }

    /// Starts any binary of [`bin_dir`] with `args` (no configuration file; its errors go
    /// to our stderr); reaped on drop.
    pub fn spawn_binary(&mut self, name: &str, args: &[&str]) -> u32 {
        let mut command = Command::new(bin_dir().join(name));
        command.args(args);
        self.adopt(command)
    }

    fn adopt(&mut self, mut command: Command) -> u32 {
        let child = command.stdin(Stdio::null()).stdout(Stdio::null()).spawn().unwrap();
        let pid = child.id();
        self.children.push(child);
        pid
    }

    /// This cell's own folder (config file, run records).
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn config(&self) -> cell_shared::config::CellConfig {
        cell_shared::config::CellConfig::load(Some(&self.config_path), &[]).unwrap()
    }

    /// Opens the simulator's ground truth, as a test-only observer.
    pub fn ground_truth(&self) -> Truth {
        let node = services::create_node(&self.prefix, "test-observer").unwrap();
        let sub = services::GROUND_TRUTH.subscriber(&node, &self.prefix).unwrap();
        Truth { _node: node, sub, latest: None, peak_speed_m_per_s: 0.0, kept: None }
    }
}

impl Drop for Cell {
    fn drop(&mut self) {
        // Without the binaries (the test already failed saying so) there is nothing to bring
        // down, and a second panic while unwinding would abort every other test.
        if built_bin_dir().is_ok() {
            let _ = self.command(&["down"]).stdout(Stdio::null()).stderr(Stdio::null()).status();
        }
        for child in &mut self.children {
            let _ = child.kill();
            let _ = child.wait();
        }
        // Anything still registered on this prefix is dead now: listing removes it.
        let _ = services::remove_dead_nodes(&self.prefix);
        let _ = std::fs::remove_dir_all(&self.dir);
        let _ = std::fs::remove_dir_all(cell_runtime::daemon::state_dir(&self.prefix));
    }
}

/// The newest ground-truth sample.
pub struct Truth {
    _node: Node<ipc::Service>,
    sub: Subscriber<GroundTruth>,
    latest: Option<GroundTruth>,
    /// Fastest slide speed since `restart_peak`, from each sample's recent peak.
    peak_speed_m_per_s: f64,
    /// Every sample read since [`Truth::keep`], for a failing test to show.
    kept: Option<Vec<GroundTruth>>,
}

impl Truth {
    pub fn poll(&mut self) -> Option<GroundTruth> {
        while let Some(s) = self.sub.receive().unwrap() {
            self.take(&s);
        }
        self.latest
    }

    fn take(&mut self, s: &GroundTruth) {
        self.peak_speed_m_per_s = self.peak_speed_m_per_s.max(s.recent_peak_slide_speed_m_per_s);
        self.latest = Some(*s);
        if let Some(kept) = &mut self.kept {
            kept.push(*s);
        }
    }

    /// From now on keeps every sample read (forgetting those kept before), for
    /// [`Truth::kept`].
    pub fn keep(&mut self) {
        self.kept = Some(Vec::new());
    }

    /// The samples read since [`Truth::keep`], oldest first (those the full queue dropped
    /// are missing: see each one's `sequence`).
    pub fn kept(&self) -> &[GroundTruth] {
        self.kept.as_deref().unwrap_or_default()
    }

    /// Starts a new window for [`Truth::peak_speed_m_per_s`] (reading what is queued first).
    pub fn restart_peak(&mut self) {
        self.poll();
        self.peak_speed_m_per_s = 0.0;
    }

    /// The fastest slide speed since `restart_peak` (every sub-step, a stall's gap included;
    /// samples the queue dropped are lost to it: read at least every two seconds).
    pub fn peak_speed_m_per_s(&mut self) -> f64 {
        self.poll();
        self.peak_speed_m_per_s
    }

    /// The newest sample, waiting up to `timeout` for the first one.
    pub fn latest(&mut self, timeout: Duration) -> Option<GroundTruth> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(t) = self.poll() {
                return Some(t);
            }
            if Instant::now() > deadline {
                return None;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Polls until `pred` holds or the timeout passes; returns the sample that satisfied it
    /// (samples are examined oldest first).
    pub fn wait_for(
        &mut self,
        timeout: Duration,
        mut pred: impl FnMut(&GroundTruth) -> bool,
    ) -> Option<GroundTruth> {
        let deadline = Instant::now() + timeout;
        while Instant::now() < deadline {
            while let Some(s) = self.sub.receive().unwrap() {
                self.take(&s);
                if pred(&s) {
                    return Some(*s);
                }
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        None
    }
}

/// Waits until `runs` holds a complete record of cycle `id` (the recorder writes it once the
/// axes are at rest after the cycle's end), and returns its summary.
pub fn wait_for_record(runs: &Path, id: &str, timeout: Duration) -> Value {
    let deadline = Instant::now() + timeout;
    let path = runs.join(id).join("summary.json");
    loop {
        if let Ok(text) = std::fs::read_to_string(&path) {
            return serde_json::from_str(&text).unwrap();
        }
        assert!(Instant::now() < deadline, "no record of cycle {id} in {} after {timeout:?}", runs.display());
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The last message on the channel whose topic ends with `topic_suffix` in a finished MCAP
/// recording, as the JSON it was recorded as.
pub fn last_recorded(recording: &Path, topic_suffix: &str) -> Value {
    let bytes = std::fs::read(recording).unwrap_or_else(|e| panic!("{}: {e}", recording.display()));
    let mut last = None;
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        if message.channel.topic.ends_with(topic_suffix) {
            last = Some(message.data.into_owned());
        }
    }
    let data = last.unwrap_or_else(|| panic!("no {topic_suffix} message in {}", recording.display()));
    serde_json::from_slice(&data).unwrap()
}

/// Parses JSON lines of a supervisor's stdout.
pub fn json_lines(output: &Output) -> Vec<Value> {
    String::from_utf8_lossy(&output.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not JSON ({e}): {l}")))
        .collect()
}

/// The one `cycle_done` object of a run.
pub fn cycle_done(lines: &[Value]) -> &Value {
    let done: Vec<&Value> = lines.iter().filter(|v| v["event"] == "cycle_done").collect();
    assert_eq!(done.len(), 1, "expected one cycle_done in {lines:#?}");
    done[0]
}

pub fn describe(output: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        output.status.code(),
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    )
}
