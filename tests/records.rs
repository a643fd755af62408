//! Run records under hostile conditions: a supervisor killed at any moment of a cycle (and of
//! writing its record), and a disk that fills up. A record is either complete and consistent
//! or clearly marked incomplete; the cycle's result never depends on the record.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use cell_tests::{cycle_done, describe, json_lines, wait_for_record, Cell};
use serde_json::Value;

/// A complete run folder: every file present and parseable, the recording readable to its
/// summary (or its failure stated in summary.json), no temporary file left over.
fn assert_complete(folder: &Path) {
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(folder.join("summary.json")).unwrap())
        .unwrap_or_else(|e| panic!("{}: summary.json torn: {e}", folder.display()));
    if summary["result"]["lost"].is_string() && !folder.join("strikes.csv").exists() {
        // Finished by a later recorder: the summary says the cycle was lost, the recording
        // stays as it was left.
        assert!(summary["recording"]["file"].is_string(), "{summary}");
        return;
    }
    let strikes = summary["strikes"].as_array().unwrap().len();
    let csv = std::fs::read_to_string(folder.join("strikes.csv")).unwrap();
    assert_eq!(csv.lines().count(), strikes + 1, "{}", folder.display());
    for svg in ["offset.svg", "polar.svg"] {
        let text = std::fs::read_to_string(folder.join(svg)).unwrap();
        assert!(text.trim_end().ends_with("</svg>"), "{}/{svg} torn", folder.display());
    }
    match summary["recording"]["error"].as_str() {
        Some(why) => assert!(!why.is_empty()),
        None => {
            let bytes = std::fs::read(folder.join("recording.mcap")).unwrap();
            let index = mcap::Summary::read(&bytes).unwrap().expect("recording has its summary");
            assert_eq!(
                index.stats.unwrap().message_count,
                summary["recording"]["messages"].as_u64().unwrap()
            );
        }
    }
    for entry in std::fs::read_dir(folder).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        assert!(!name.ends_with(".tmp"), "{}: temporary file {name} left", folder.display());
    }
}

/// Every entry of the runs folder: complete (checked) or named `<id>.incomplete`.
fn check_runs(runs: &Path) -> (usize, usize) {
    let (mut complete, mut incomplete) = (0, 0);
    let Ok(entries) = std::fs::read_dir(runs) else { return (0, 0) };
    for entry in entries {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_str().unwrap().to_string();
        if name.ends_with(".incomplete") {
            incomplete += 1;
        } else {
            assert_complete(&path);
            complete += 1;
        }
    }
    (complete, incomplete)
}

/// A small LCG: the kill moments are seeded, so a failure can be replayed.
fn kill_fractions(seed: u64, n: usize) -> Vec<f64> {
    let mut x = seed;
    (0..n)
        .map(|_| {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            0.3 + 0.85 * ((x >> 11) as f64 / (1u64 << 53) as f64)
        })
        .collect()
}

/// A terminal killed at any moment of a cycle (and of its end) costs no record: the
/// recorder lives with the cell, so each cycle that started has a complete record — one the
/// `down` that followed cut short is the record of a lost cycle — and none is left
/// `.incomplete`.
#[test]
fn a_killed_supervisor_costs_no_record() {
    let mut cell = Cell::new("");
    // How long a whole lockstep run takes here; kills land between 30 % and 115 % of it,
    // many of them in the last moments, as the cycle ends.
    let started = Instant::now();
    let first = cell.supervisor(&["run", "--fast", "--json"]);
    assert_eq!(first.status.code(), Some(0), "{}", describe(&first));
    let whole = started.elapsed();
    let runs = cell.dir().join("runs");
    let mut lost = 0;
    for (round, fraction) in kill_fractions(7, 6).into_iter().enumerate() {
        let index = cell.spawn_supervisor(&["run", "--fast", "--json"]);
        std::thread::sleep(whole.mul_f64(fraction));
        // SAFETY: our own child.
        unsafe { libc::kill(cell.child_pid(index), libc::SIGKILL) };
        let _ = cell.wait_supervisor(index, Duration::from_secs(30));
        // The orphaned daemons are stopped the documented way.
        let _ = cell.supervisor(&["down"]);
        let (complete, incomplete) = check_runs(&runs);
        assert!(complete >= 1, "round {round}: the first run's record is gone");
        assert_eq!(incomplete, 0, "round {round}: a record left incomplete");
        let listed: Vec<Value> = json_lines(&cell.supervisor(&["runs", "list", "--json"]))
            .into_iter()
            .filter(|l| l["event"] == "run")
            .collect();
        assert_eq!(listed.len(), complete, "round {round}: {listed:?}");
        lost = listed.iter().filter(|v| v["result"]["lost"].is_string()).count();
    }
    eprintln!("{lost} of 6 kills landed mid-cycle (recorded as lost by the `down` after them)");
    // Nothing left behind stops the next cycle.
    let after = cell.supervisor(&["run", "--fast", "--json"]);
    assert_eq!(after.status.code(), Some(0), "{}", describe(&after));
    assert_eq!(cycle_done(&json_lines(&after))["converged"], true);
    check_runs(&runs);
}

/// A tmpfs of `size` mounted on the cell's runs folder, unmounted on drop.
struct SmallDisk(PathBuf);

impl SmallDisk {
    fn mount(at: PathBuf, size: &str) -> Result<Self, String> {
        std::fs::create_dir_all(&at).unwrap();
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(&at)
            .output()
            .map_err(|e| e.to_string())?;
        if !out.status.success() {
            return Err(String::from_utf8_lossy(&out.stderr).into_owned());
        }
        Ok(Self(at))
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&self.0).status();
    }
}

/// A disk that fills up during the recording: reported, the cycle's result unaffected, the
/// record either complete (the failure stated in it) or marked incomplete.
#[test]
fn a_full_disk_is_reported_and_the_cycle_stands() {
    for size in ["512k", "16k"] {
        let cell = Cell::new("");
        let disk = match SmallDisk::mount(cell.dir().join("runs"), size) {
            Ok(d) => d,
            Err(why) => {
                // Mounting needs root (CAP_SYS_ADMIN); CI and this machine have it.
                eprintln!(
                    "SKIPPED a_full_disk_is_reported_and_the_cycle_stands: cannot mount a tmpfs: {why}"
                );
                return;
            }
        };
        let out = cell.supervisor(&["run", "--fast", "--json"]);
        assert_eq!(out.status.code(), Some(0), "{size}: {}", describe(&out));
        let lines = json_lines(&out);
        let done = cycle_done(&lines);
        assert_eq!(done["converged"], true, "{size}: {done}");
        assert!(done["true_offset_um"].as_f64().unwrap() < 2.5);
        let runs = cell.dir().join("runs");
        match lines.iter().find(|v| v["event"] == "run_record" || v["event"] == "run_record_failed") {
            Some(v) if v["event"] == "run_record" => {
                // Written without its recording (dropped for space), and says so.
                let folder = cell.dir().join(v["folder"].as_str().unwrap());
                assert_complete(&folder);
                let summary: Value =
                    serde_json::from_str(&std::fs::read_to_string(folder.join("summary.json")).unwrap())
                        .unwrap();
                let why = summary["recording"]["error"].as_str().expect("the recording failure is stated");
                assert!(why.contains("space"), "{size}: {why}");
                // The recorder's status says so too, not "written".
                let result = v["result"].as_str().unwrap_or_default();
                assert!(result.contains("without its recording"), "{size}: {v}");
            }
            Some(v) => {
                let why = v["message"].as_str().unwrap();
                assert!(why.contains("space"), "{size}: {why}");
                assert_eq!(check_runs(&runs).0, 0, "{size}: nothing claims to be complete");
            }
            None => panic!("{size}: the record's fate was not reported: {lines:?}"),
        }
        drop(disk);
    }
}

/// Experiments go to `supervisor.runs_dir` with the run records, where `runs list` names them
/// experiments, not incomplete runs; `runs show` of a lost cycle's `.incomplete` folder says
/// what it is and where its recording is.
#[test]
fn experiments_and_lost_cycles_are_named_for_what_they_are() {
    let cell = Cell::new("[supervisor]\nruns_dir = \"records\"\n");
    let out = cell.supervisor(&["experiment", "montecarlo", "--runs", "2"]);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let records = cell.dir().join("records");
    let names: Vec<String> = std::fs::read_dir(&records)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(names.iter().any(|n| n.starts_with("montecarlo-")), "{names:?}");
    assert!(!cell.dir().join("runs").exists(), "the experiment ignored supervisor.runs_dir");
    let lost = records.join("1797000000000000001.incomplete");
    std::fs::create_dir_all(&lost).unwrap();
    std::fs::write(lost.join("recording.mcap"), b"").unwrap();
    let listed: Vec<Value> = json_lines(&cell.supervisor(&["--json", "runs", "list"]))
        .into_iter()
        .filter(|l| l["event"] == "run")
        .collect();
    let of =
        |prefix: &str| listed.iter().find(|l| l["id"].as_str().unwrap().starts_with(prefix)).unwrap().clone();
    assert_eq!(of("montecarlo-")["experiment"], "montecarlo", "{listed:?}");
    assert_eq!(of("montecarlo-")["incomplete"], Value::Null, "{listed:?}");
    assert_eq!(of("1797000000000000001")["incomplete"], true, "{listed:?}");
    let shown = cell.supervisor(&["runs", "show", "1797000000000000001.incomplete"]);
    assert_eq!(shown.status.code(), Some(1), "{}", describe(&shown));
    let err = String::from_utf8_lossy(&shown.stderr);
    assert!(err.contains("incomplete") && err.contains("recording.mcap"), "{err}");
    let experiment = of("montecarlo-")["id"].as_str().unwrap().to_string();
    let shown = cell.supervisor(&["runs", "show", &experiment]);
    assert_eq!(shown.status.code(), Some(0), "{}", describe(&shown));
}

/// A default lockstep cycle's recording, read by an independent reader (the Python `mcap`
/// package, `tests/read_recording.py`): small, compressed, every message valid against its
/// channel's typed JSON Schema, on the plant's time line, with a metadata record. Its cycle
/// id survives a reader that holds JSON numbers as doubles (jq, JavaScript).
#[test]
fn a_recording_is_small_typed_and_on_plant_time() {
    let cell = Cell::new("");
    let out = cell.supervisor(&["run", "--fast", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let lines = json_lines(&out);
    let done = cycle_done(&lines);
    let id_as_double = done["cycle_id"].as_f64().expect("cycle_id is a number");
    let id = done["cycle_id"].as_u64().unwrap();
    assert_eq!(id_as_double as u64, id, "cycle_id {id} is not exact as a double (above 2^53)");
    let folder = cell.dir().join("runs").join(format!("{}", id_as_double as u64));
    let recording = folder.join("recording.mcap");
    let bytes =
        std::fs::metadata(&recording).unwrap_or_else(|e| panic!("{}: {e}", recording.display())).len();
    let plant_time_s = done["plant_time_s"].as_f64().unwrap();
    println!("recording: {bytes} bytes for {plant_time_s:.2} s of plant time");
    assert!(bytes <= 5_000_000, "the recording is {bytes} bytes, above 5 MB");
    let shown = cell.supervisor(&["runs", "show", &format!("{}", id_as_double as u64)]);
    assert_eq!(shown.status.code(), Some(0), "{}", describe(&shown));

    let read = cell_tests::python_reader::python3()
        .arg(cell_tests::python_reader::script("read_recording.py"))
        .arg(&recording)
        .output()
        .expect("python3 runs");
    assert!(read.status.success(), "{}", describe(&read));
    let report: Value = serde_json::from_slice(&read.stdout).unwrap();
    println!("{report}");
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(folder.join("summary.json")).unwrap()).unwrap();
    assert_eq!(report["messages"], summary["recording"]["messages"], "{report}");
    assert_eq!(report["compressions"], serde_json::json!(["lz4"]));
    assert_eq!(report["metadata"]["cycle_id"], id.to_string());
    assert_eq!(
        (report["metadata"]["clock"].as_str(), report["config_clock"].as_str()),
        (Some("lockstep"), Some("lockstep"))
    );
    for topic in ["/sensor", "/ground-truth", "/cycle-events", "/status/motion", "/drive"] {
        let count = report["channels"].as_object().unwrap().iter().find(|(k, _)| k.ends_with(topic));
        assert!(count.is_some_and(|(_, n)| n.as_u64() > Some(0)), "no {topic} messages: {report}");
    }
    // The time line is the plant's: as long as the cycle's plant time (the recording starts
    // a little before the cycle and ends as the slide is home), not the lockstep's wall time.
    let span_s = report["log_time_span_s"].as_f64().unwrap();
    assert!(
        span_s >= plant_time_s && span_s < plant_time_s + 3.0,
        "log_time spans {span_s} s, the cycle {plant_time_s} s"
    );
}

/// The recorder lives with the cell: a cycle started with `start --detach` (the terminal
/// gone at once) has a complete record, holding the configuration the daemons run (set at
/// `up`, not at `start`); a refused start leaves nothing; a `start --set` of a key the
/// running daemons cannot take is refused, naming it.
#[test]
fn every_cycle_is_recorded_whoever_started_it_with_what_the_daemons_run() {
    let cell = Cell::new("");
    let up = cell.supervisor(&["--set", "motion.approach_velocity_m_per_s=0.04", "up", "--detach", "--fast"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));

    let refused =
        cell.supervisor(&["--set", "plant.friction_kinetic=0.5", "--set", "planner.max_strikes=9", "start"]);
    assert_eq!(refused.status.code(), Some(2), "{}", describe(&refused));
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(err.contains("`plant.friction_kinetic`") && !err.contains("`planner.max_strikes`"), "{err}");
    assert!(err.contains("supervisor down") && err.contains("up"), "says how: {err}");

    let started = cell.supervisor(&["--json", "--set", "planner.max_strikes=12", "start", "--detach"]);
    assert_eq!(started.status.code(), Some(0), "{}", describe(&started));
    let line =
        json_lines(&started).into_iter().find(|l| l["event"] == "cycle_started").expect("cycle_started");
    let id = line["cycle_id"].as_u64().unwrap().to_string();
    // A second start while it runs is refused (busy): no record, no `.incomplete`.
    let busy = cell.supervisor(&["start"]);
    let runs = cell.dir().join("runs");
    let summary = wait_for_record(&runs, &id, Duration::from_secs(60));
    assert_complete(&runs.join(&id));
    assert_eq!(summary["result"]["converged"], true, "{}", summary["result"]);
    assert_eq!(summary["ran_on"], "new cell");
    let config = &summary["config"];
    assert_eq!(config["cell"]["clock"], "lockstep", "the clock the daemons run, not the CLI's default");
    assert_eq!(config["motion"]["approach_velocity_m_per_s"], 0.04, "set at `up`");
    assert_eq!(config["planner"]["max_strikes"], 12, "carried by the start request");
    for role in ["motion", "planner", "plant-sim"] {
        assert!(
            summary["config_stated_by"][role]["process_id"].as_u64().is_some(),
            "{}",
            summary["config_stated_by"]
        );
    }
    if busy.status.code() == Some(4) {
        std::thread::sleep(Duration::from_millis(500));
        let names: Vec<String> = std::fs::read_dir(&runs)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, vec![id.clone()], "a refused start left a folder");
    } else {
        eprintln!(
            "the second start was not refused as busy ({:?}): the first cycle ended first",
            busy.status.code()
        );
    }
}

/// A recorder killed mid-cycle leaves `<id>.incomplete/`; the next recorder finishes it as
/// the record of a lost cycle. The retention rule keeps `supervisor.keep_runs` converged
/// records, and `runs list` says the rule.
#[test]
fn a_killed_recorders_cycle_is_finished_as_lost_and_old_records_are_removed() {
    let cell = Cell::new("[supervisor]\nkeep_runs = 2\n");
    let runs = cell.dir().join("runs");
    for _ in 0..3 {
        let out = cell.supervisor(&["run", "--fast", "--json"]);
        assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    }
    let listed = json_lines(&cell.supervisor(&["--json", "runs", "list"]));
    let cycles = listed.iter().filter(|l| l["event"] == "run").count();
    assert_eq!(cycles, 2, "keep_runs = 2: {listed:?}");
    let rule = cell.supervisor(&["runs", "list"]);
    let text = String::from_utf8_lossy(&rule.stdout);
    assert!(text.contains("newest 2 converged"), "runs list says the rule: {text}");

    let up = cell.supervisor(&["up", "--detach"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    let started = cell.supervisor(&["--json", "start", "--detach"]);
    assert_eq!(started.status.code(), Some(0), "{}", describe(&started));
    let id = json_lines(&started).into_iter().find(|l| l["event"] == "cycle_started").unwrap()["cycle_id"]
        .as_u64()
        .unwrap()
        .to_string();
    let partial = runs.join(format!("{id}.incomplete"));
    assert!(partial.join("recording.mcap").exists(), "the recorder records the real-time cycle");
    std::thread::sleep(Duration::from_millis(500));
    let pid = std::fs::read_to_string(cell_runtime::daemon::running_config_path(
        &cell_runtime::daemon::state_dir(&cell.config().cell.prefix),
        "recorder",
    ))
    .map(|t| serde_json::from_str::<Value>(&t).unwrap()["process_id"].as_i64().unwrap())
    .expect("the recorder states its pid");
    // SAFETY: the recorder this test's cell started.
    unsafe { libc::kill(pid as i32, libc::SIGKILL) };
    let down = cell.supervisor(&["down"]);
    assert_eq!(down.status.code(), Some(0), "{}", describe(&down));
    assert!(partial.exists(), "a killed recorder leaves its folder marked incomplete");

    let out = cell.supervisor(&["run", "--fast", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    assert!(!partial.exists(), "the next recorder finished it");
    let lost: Value =
        serde_json::from_str(&std::fs::read_to_string(runs.join(&id).join("summary.json")).unwrap()).unwrap();
    assert!(lost["result"]["lost"].as_str().unwrap().contains("killed"), "{lost}");
    // Killed before the cycle's end: whether it centred is not known, and not said false.
    assert_eq!(lost["result"]["converged"], Value::Null, "{lost}");
    assert_eq!(lost["result"]["converged_known"], false, "{lost}");
    let shown = cell.supervisor(&["runs", "show", &id]);
    assert_eq!(shown.status.code(), Some(0), "{}", describe(&shown));
}

/// The recorder's pid, as it states it in the cell's state folder.
fn recorder_pid(cell: &Cell) -> i32 {
    let path = cell_runtime::daemon::running_config_path(
        &cell_runtime::daemon::state_dir(&cell.config().cell.prefix),
        "recorder",
    );
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Ok(text) = std::fs::read_to_string(&path) {
            return serde_json::from_str::<Value>(&text).unwrap()["process_id"].as_i64().unwrap() as i32;
        }
        assert!(Instant::now() < deadline, "the recorder did not state its pid in {}", path.display());
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A `supervisor watch --json` whose lines arrive on a channel; killed and reaped on drop.
struct Watch {
    child: std::process::Child,
    lines: std::sync::mpsc::Receiver<Value>,
}

impl Watch {
    fn spawn(cell: &Cell) -> Self {
        use std::io::BufRead;
        let mut child = cell
            .command(&["--json", "watch"])
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let (send, lines) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(stdout).lines().map_while(Result::ok) {
                if let Ok(v) = serde_json::from_str(&line) {
                    if send.send(v).is_err() {
                        break;
                    }
                }
            }
        });
        Self { child, lines }
    }

    /// The first line of `event`, within `timeout`.
    fn next(&self, event: &str, timeout: Duration) -> Value {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(v) if v["event"] == event => return v,
                Ok(_) => {}
                Err(e) => panic!("no {event} line from watch within {timeout:?}: {e}"),
            }
        }
    }
}

impl Drop for Watch {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Issue 24 item 4: a recorder SIGKILLed after the cycle's end but before its record was
/// written (the slide on its way home, real time) leaves `<id>.incomplete/`; the next
/// recorder finishes it as lost, with the end it recorded — what `start` said, nearly always
/// the part centred — not "converged": false.
#[test]
fn a_recorder_killed_after_the_cycles_end_keeps_its_result() {
    let mut cell = Cell::new("");
    let runs = cell.dir().join("runs");
    let up = cell.supervisor(&["up", "--detach"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    let recorder = recorder_pid(&cell);
    let watch = Watch::spawn(&cell);
    watch.next("state", Duration::from_secs(10));
    let start = cell.spawn_supervisor(&["--json", "start"]);
    let end = watch.next("cycle_end", Duration::from_secs(120));
    // The recorder polls every 5 ms: it has seen the end by now; the slide is not home yet.
    std::thread::sleep(Duration::from_millis(50));
    let id = end["cycle_id"].as_u64().unwrap().to_string();
    let partial = runs.join(format!("{id}.incomplete"));
    assert!(partial.exists(), "the record was written within 50 ms of the end: no moment to kill in");
    // SAFETY: the recorder this test's cell started.
    unsafe { libc::kill(recorder, libc::SIGKILL) };
    drop(watch);
    let started = cell.wait_supervisor(start, Duration::from_secs(60));
    // Whichever way the real-time cycle ended is what the record must keep: here it is
    // nearly always centred, but a real-time cycle can end otherwise.
    assert!(matches!(started.status.code(), Some(0 | 1)), "{}", describe(&started));
    let said = cycle_done(&json_lines(&started)).clone();
    let down = cell.supervisor(&["down"]);
    assert_eq!(down.status.code(), Some(0), "{}", describe(&down));
    assert!(partial.exists(), "a killed recorder leaves its folder marked incomplete");

    let up = cell.supervisor(&["up", "--detach"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    let summary = wait_for_record(&runs, &id, Duration::from_secs(30));
    let down = cell.supervisor(&["down"]);
    assert_eq!(down.status.code(), Some(0), "{}", describe(&down));
    let result = &summary["result"];
    assert!(result["lost"].as_str().is_some_and(|w| w.contains("killed")), "{result}");
    assert_eq!(
        result["converged"], said["converged"],
        "the recorded end says what start said ({said}): {result}"
    );
    assert_eq!(result["converged_known"], true, "{result}");
    assert_eq!(result["end"], said["end"], "{result}");
}

/// A recorder stalled for 3 s mid-cycle (SIGSTOP) loses no sensor sample and no ground
/// truth (8 s buffered, issue 24: before, ~1 s of truth was lost and the summary said
/// nothing), and what it did lose is stated per channel in the summary: the statuses, 4
/// deep at ~10 Hz, lose most of the stall; channels without a sequence number say null.
#[test]
fn a_stalled_recorder_states_what_it_lost_per_channel() {
    let cell = Cell::new("");
    let up = cell.supervisor(&["up", "--detach", "--json"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    cell_tests::processes::wait_all_up(&cell);
    let recorder = recorder_pid(&cell);
    let mut client = cell_client::client::CellClient::open(&cell.config()).unwrap();
    let stalled_periods = |client: &mut cell_client::client::CellClient| loop {
        if let Some(p) = client.poll_status().unwrap().plant {
            return p.stalled_periods;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let stalled_before = stalled_periods(&mut client);
    let started = cell.supervisor(&["start", "--detach", "--json"]);
    assert_eq!(started.status.code(), Some(0), "{}", describe(&started));
    let id = json_lines(&started)[0]["cycle_id"].as_u64().expect("cycle_started names its id");
    // The stall comes once the recording is open (else there is nothing yet to lose).
    let deadline = Instant::now() + Duration::from_secs(10);
    while client.poll_status().unwrap().recorder.is_none_or(|r| r.recording_cycle_id != id) {
        assert!(Instant::now() < deadline, "the recorder did not begin recording cycle {id}");
        std::thread::sleep(Duration::from_millis(5));
    }
    cell_tests::processes::signal(recorder, libc::SIGSTOP);
    std::thread::sleep(Duration::from_secs(3));
    cell_tests::processes::signal(recorder, libc::SIGCONT);
    let summary = wait_for_record(&cell.dir().join("runs"), &id.to_string(), Duration::from_secs(60));
    let gaps = &summary["recording"]["sequence_gaps"];
    // The plant does not publish the periods it stalled through itself (this VM stalls it
    // now and then): those are the only gaps the sensor and the truth may have.
    let plant_stalled = stalled_periods(&mut client) - stalled_before;
    println!("sequence gaps after a 3 s recorder stall: {gaps}; the plant stalled {plant_stalled} periods");
    for channel in ["sensor", "ground-truth"] {
        let missing = gaps[channel].as_u64().expect("counted");
        assert!(missing <= plant_stalled, "{channel} lost {missing} messages: {gaps}");
    }
    assert_eq!(gaps["cycle-events"], 0, "{gaps}");
    for channel in ["status/motion", "status/planner", "status/plant-sim"] {
        assert!(gaps[channel].as_u64().is_some_and(|n| n >= 10), "{channel}'s loss is counted: {gaps}");
    }
    for channel in ["control", "impulse", "impulse-report"] {
        assert!(gaps[channel].is_null(), "{channel}: {gaps}");
    }
    assert!(gaps["drive"].is_u64(), "{gaps}");
}
