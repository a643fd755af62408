//! The supervisor's command line: exit codes and messages for bad input and wrong states.

use cell_tests::{describe, json_lines, Cell};

#[test]
fn config_default_is_complete_and_valid() {
    let cell = Cell::new("");
    let out = cell.supervisor(&["config", "default"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).unwrap();
    for section in ["[cell]", "[axes]", "[part]", "[plant]", "[motion]", "[planner]"] {
        assert!(text.contains(section), "{section} missing");
    }
    let path = std::env::temp_dir().join(format!("default-{}.toml", cell.prefix));
    std::fs::write(&path, &text).unwrap();
    let check = cell.supervisor(&["config", "check", path.to_str().unwrap()]);
    let _ = std::fs::remove_file(&path);
    assert_eq!(check.status.code(), Some(0), "{}", describe(&check));
}

#[test]
fn bad_values_exit_2_naming_the_key() {
    let cell = Cell::new("");
    for (set, key) in [
        ("part.mass_kg=-1", "part.mass_kg"),
        ("planner.constant_velocity_m_per_s=1.0", "planner.constant_velocity_m_per_s"),
        ("planner.no_such_key=1", "no_such_key"),
        ("plant.friction_static=0.01", "plant.friction_static"),
    ] {
        let out = cell.supervisor(&["run", "--fast", "--set", set]);
        assert_eq!(out.status.code(), Some(2), "{set}: {}", describe(&out));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(key), "{set}: {err}");
    }
    let out = cell.supervisor(&["run", "--velocity-mm-per-min", "9000"]);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    let out = cell.supervisor(&["frobnicate"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn commands_need_a_running_cell() {
    let cell = Cell::new("");
    for args in [&["start"][..], &["abort"], &["down"]] {
        let out = cell.supervisor(args);
        assert_eq!(out.status.code(), Some(3), "{args:?}: {}", describe(&out));
        assert!(String::from_utf8_lossy(&out.stderr).contains("not running"));
    }
}

#[test]
fn second_up_and_second_start_are_refused_as_busy() {
    let cell = Cell::new("");
    // Real time: a lockstep cycle on the fly is over in a tenth of a second, before the
    // second start could find it running.
    let up = cell.supervisor(&["up", "--detach"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    let again = cell.supervisor(&["up", "--detach"]);
    assert_eq!(again.status.code(), Some(4), "{}", describe(&again));
    assert!(String::from_utf8_lossy(&again.stderr).contains("already up"));
    let first = cell.supervisor(&["start", "--detach", "--json"]);
    assert_eq!(first.status.code(), Some(0), "{}", describe(&first));
    assert_eq!(json_lines(&first)[0]["event"], "cycle_started");
    let second = cell.supervisor(&["start", "--detach", "--json"]);
    assert_eq!(second.status.code(), Some(4), "{}", describe(&second));
    assert!(String::from_utf8_lossy(&second.stderr).contains("already running"));
    let status = cell.supervisor(&["status", "--json"]);
    let v = &json_lines(&status)[0];
    assert_ne!(v["planner"]["phase"], "idle", "{v}");
    let abort = cell.supervisor(&["abort"]);
    assert_eq!(abort.status.code(), Some(0), "{}", describe(&abort));
}

/// Two cells on different prefixes run side by side without seeing each other.
#[test]
fn two_cells_side_by_side() {
    let (mut a, mut b) = Cell::pair("");
    let first = a.spawn_supervisor(&["run", "--fast", "--json"]);
    let second = b.spawn_supervisor(&["run", "--fast", "--json"]);
    for (cell, index) in [(&mut a, first), (&mut b, second)] {
        let out = cell.wait_supervisor(index, std::time::Duration::from_secs(120));
        assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
        let lines = json_lines(&out);
        let done = lines.iter().find(|v| v["event"] == "cycle_done").unwrap();
        assert_eq!(done["converged"], true);
        assert!(done["true_offset_um"].as_f64().unwrap() < 2.5);
    }
}

/// Configuration files that are wrong in each way refuse to start, naming the key.
#[test]
fn bad_config_files_exit_2_naming_the_key() {
    let cell = Cell::new("");
    for (text, key) in [
        ("[part]\nmass_kg = \"heavy\"\n", "mass_kg"),
        ("[part]\nmass_kg = -0.8\n", "part.mass_kg"),
        ("[planner]\ncolour = 1\n", "colour"),
        ("[plant]\nfriction_kinetic = nan\n", "plant.friction_kinetic"),
        ("[planner]\nconstant_velocity_m_per_s = 0.2\n", "planner.constant_velocity_m_per_s"),
        ("[planner]\ntolerance_m = 1e-8\n", "planner.tolerance_m"),
        ("[cell]\nprefix = \"a b\"\n", "cell.prefix"),
        ("[cell]\nservo_rate_hz = 50\n", "cell.servo_rate_hz"),
        ("not toml at all [", "invalid configuration"),
    ] {
        let path = cell.dir().join("bad.toml");
        std::fs::write(&path, text).unwrap();
        let out = cell.supervisor(&["config", "check", path.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{text}: {}", describe(&out));
        assert!(String::from_utf8_lossy(&out.stderr).contains(key), "{text}: {}", describe(&out));
        let up = cell.supervisor_with_config(&path, &["up", "--detach"]);
        assert_eq!(up.status.code(), Some(2), "{text}: up must refuse too: {}", describe(&up));
        assert!(String::from_utf8_lossy(&up.stderr).contains(key), "{text}: {}", describe(&up));
    }
    let status = cell.supervisor(&["status"]);
    assert_eq!(status.status.code(), Some(3), "nothing was started");
}

/// Geometry the cell cannot work with is refused before anything moves, by every command
/// that would start or use daemons, naming the values and what would fit: a part the tip
/// cannot reach, a true part the tip would miss, a start the probe cannot measure.
#[test]
fn unworkable_geometry_exits_2_naming_what_would_fit() {
    let cell = Cell::new("");
    for (text, needed) in [
        (
            "[part]\nradius_m = 0.010\n",
            &[
                "'part.radius_m' = 0.01",
                "x = -28.500 mm (axes.slide_travel_max_m)",
                "part.radius_m >= 0.029506",
            ][..],
        ),
        ("[plant]\npart_radius_m = 0.0285\n", &["'plant.part_radius_m' = 0.0285", "[0.029000, 0.030500] m"]),
        (
            "[axes]\nprobe_range_min_m = -0.002\nprobe_range_max_m = 0.002\n",
            &["'plant.initial_offset_m' = 0.02", "[-2.000, +2.000] mm", "plant.initial_offset_m <= 0.0050"],
        ),
    ] {
        let path = cell.dir().join("geometry.toml");
        std::fs::write(&path, text).unwrap();
        let check = cell.supervisor(&["config", "check", path.to_str().unwrap()]);
        let runs: [&[&str]; 3] = [
            &["up", "--detach", "--fast"],
            // `start` checks before it looks for the cell (none is up here: that would be 3).
            &["start", "--detach"],
            &["run", "--fast"],
        ];
        let outs = runs.map(|args| (args, cell.supervisor_with_config(&path, args)));
        for (args, out) in [(&["config", "check"][..], check)].into_iter().chain(outs) {
            assert_eq!(out.status.code(), Some(2), "{text} {args:?}: {}", describe(&out));
            let err = String::from_utf8_lossy(&out.stderr);
            for n in needed {
                assert!(err.contains(n), "{text} {args:?}: {n} missing in {err}");
            }
        }
    }
    let status = cell.supervisor(&["status"]);
    assert_eq!(status.status.code(), Some(3), "nothing was started");
}

/// On a terminal a followed cycle redraws a progress line (strike k of at most N, current
/// offset) in place; piped, the output is plain lines with no control characters. The
/// terminal is a real pseudo-terminal from util-linux `script`.
#[test]
fn progress_line_on_a_terminal_only() {
    let cell = Cell::new("");
    let piped = cell.supervisor(&["run", "--fast"]);
    assert_eq!(piped.status.code(), Some(0), "{}", describe(&piped));
    let all = [piped.stdout.as_slice(), piped.stderr.as_slice()].concat();
    assert!(!all.contains(&b'\r') && !all.contains(&0x1b), "control characters when piped");
    assert!(String::from_utf8_lossy(&piped.stdout).contains("strike  1/30"));

    let command = format!(
        "{} --config {} run --fast",
        cell_tests::bin_dir().join("supervisor").display(),
        cell.config_path.display()
    );
    let tty = std::process::Command::new("script")
        .args(["-qec", &command, "/dev/null"])
        .env("CELL_BIN_DIR", cell_tests::bin_dir())
        .current_dir(cell.dir())
        .stdin(std::process::Stdio::null())
        .output()
        .expect("util-linux `script` runs the supervisor on a pseudo-terminal");
    assert_eq!(tty.status.code(), Some(0), "{}", describe(&tty));
    let text = String::from_utf8_lossy(&tty.stdout);
    let redraws: Vec<&str> = text.split('\r').filter(|s| s.starts_with("\x1b[2K[")).collect();
    assert!(redraws.len() >= 3, "progress redrawn in place: {text}");
    // Any k: a lockstep strike follows the last in ~20 ms of wall time, and a redraw shows
    // only the newest (the piped run above checks strike 1 exactly).
    assert!(
        redraws
            .iter()
            .any(|r| r.split_once("] strike ").is_some_and(|(_, rest)| rest.contains("/30  offset "))),
        "progress names strike k of at most N and the offset: {redraws:?}"
    );
    assert!(text.contains("centred"), "{text}");
}

/// `abort` from a second CLI while a first one follows the cycle: the follower reports the
/// abort and exits 1; the slide is at rest and the cell takes the next cycle.
#[test]
fn abort_during_a_followed_start() {
    let mut cell = Cell::new("");
    let up = cell.supervisor(&["up", "--detach"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    let follower = cell.spawn_supervisor(&["start", "--json"]);
    // Real-time clock: the cycle takes ~30 s, so it is surely running a second from now.
    std::thread::sleep(std::time::Duration::from_secs(1));
    let abort = cell.supervisor(&["abort", "--json"]);
    assert_eq!(abort.status.code(), Some(0), "{}", describe(&abort));
    let out = cell.wait_supervisor(follower, std::time::Duration::from_secs(30));
    assert_eq!(out.status.code(), Some(1), "{}", describe(&out));
    let lines = json_lines(&out);
    let done = lines.iter().find(|v| v["event"] == "cycle_done").expect("the follower reports the end");
    assert_eq!(done["end"], "aborted", "{done}");
    assert_eq!(done["converged"], false);
    let status = json_lines(&cell.supervisor(&["status", "--json"])).remove(0);
    assert_eq!(status["planner"]["phase"], "idle", "{status}");
}

/// Every float option refuses NaN, infinities and out-of-range values with exit 2, naming
/// the option, the value and what is allowed; negative numbers are read as values (then
/// refused by the range, not as unknown flags); `experiment paper` writes no run folder
/// for a refused offset.
#[test]
fn float_options_are_checked_and_negative_values_parsed() {
    let cell = Cell::new("");
    let out_dir = cell.dir().join("experiments");
    let out_arg = out_dir.to_str().unwrap();
    for (args, flag, value, allowed) in [
        (&["watch", "--for-seconds", "inf"][..], "--for-seconds", "inf", "finite number in [0, 31536000]"),
        (&["watch", "--for-seconds", "1e300"], "--for-seconds", "1e300", "finite number in [0, 31536000]"),
        (&["watch", "--for-seconds", "nan"], "--for-seconds", "nan", "finite number"),
        (&["watch", "--for-seconds", "-1"], "--for-seconds", "-1", "finite number in [0, 31536000]"),
        (
            &["experiment", "paper", "--offset-mm", "nan", "--out", out_arg],
            "--offset-mm",
            "nan",
            "finite number",
        ),
        (
            &["experiment", "paper", "--offset-mm", "-2", "--out", out_arg],
            "--offset-mm -2",
            "",
            "in [0, 0.065]",
        ),
        (
            &["experiment", "montecarlo", "--friction-bias", "-2", "--out", out_arg],
            "--friction-bias",
            "-2",
            "[-0.9, 5]",
        ),
        (&["run", "--tolerance-um", "-1"], "--tolerance-um -1", "", "planner.tolerance_um"),
        (&["run", "--tolerance-um", "inf"], "--tolerance-um", "inf", "finite number"),
        (&["run", "--velocity-mm-per-min", "-600"], "--velocity-mm-per-min -600", "", "[0.002, 0.08333"),
        (&["run", "--max-strikes", "0"], "--max-strikes 0", "", "an integer in [1, 1000]"),
        (&["place", "--offset-mm", "-3"], "--offset-mm -3", "", "in [0, 70]"),
        (&["place", "--offset-mm", "1", "--angle-deg", "inf"], "--angle-deg", "inf", "[-360, 360]"),
    ] {
        let out = cell.supervisor(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", describe(&out));
        for part in [flag, value, allowed] {
            assert!(err.contains(part), "{args:?}: the message must contain {part:?}: {err}");
        }
        assert!(!err.contains("unexpected argument") && !err.contains("panicked"), "{args:?}: {err}");
    }
    assert!(!out_dir.exists(), "a refused experiment wrote a run folder");
    // Accepted values reach the next check: here, that no cell is up (exit 3).
    for args in [&["place", "--offset-mm", "1", "--angle-deg", "-30"][..], &["watch", "--for-seconds", "0.2"]]
    {
        let out = cell.supervisor(args);
        assert_eq!(out.status.code(), Some(3), "{args:?}: {}", describe(&out));
    }
}

/// Plays motion for plant-sim (a node named "motion"): holds the slide at `target_m` with a
/// PD law on the ground truth, answering every sample, until `stop` is set.
fn hold_slide(prefix: &str, target_m: f64, mass_kg: f64, stop: &std::sync::atomic::AtomicBool) {
    use cell_shared::messages::{DriveCommand, DRIVE_ENABLED};
    use cell_shared::services;
    let node = services::create_node(prefix, "motion").unwrap();
    let truth = services::GROUND_TRUTH.subscriber(&node, prefix).unwrap();
    let drive = services::DRIVE.publisher(&node, prefix).unwrap();
    let omega = 2.0 * std::f64::consts::PI * 8.0;
    let mut answered = u64::MAX;
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        let mut newest = None;
        while let Some(t) = truth.receive().unwrap() {
            newest = Some(*t);
        }
        if let Some(t) = newest.filter(|t| t.sequence != answered) {
            answered = t.sequence;
            let force = mass_kg
                * (omega * omega * (target_m - t.slide_position_m) - 2.0 * omega * t.slide_velocity_m_per_s);
            drive
                .send_copy(DriveCommand {
                    answers_sequence: t.sequence,
                    slide_force_n: force.clamp(-500.0, 500.0),
                    flags: DRIVE_ENABLED,
                    ..Default::default()
                })
                .unwrap();
        }
        std::thread::sleep(std::time::Duration::from_micros(100));
    }
}

/// `place` with the slide standing forward (as an error-stop leaves it; here held there by
/// the test playing motion for the real plant-sim and planner): a part overlapping the tip,
/// or one the turning table would carry into it, is refused at once with exit 2 and the
/// reason; one clear of it is placed. A part beyond the plant's reach (the CLI's own
/// configuration wider than the plant's) is refused by the plant the same way.
#[test]
fn place_is_checked_against_the_tip_and_the_reach() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::time::{Duration, Instant};
    let mut cell = Cell::new("");
    let config = cell.config();
    let tip_m = -0.05;
    cell.spawn_daemon("plant-sim");
    cell.spawn_daemon("planner");
    let stop = AtomicBool::new(false);
    let prefix = cell.prefix.clone();
    std::thread::scope(|scope| {
        let holder = scope.spawn(|| hold_slide(&prefix, tip_m, config.axes.slide_mass_kg, &stop));
        // A failed assertion below must stop the holder too: the scope would wait for it for
        // good (seen once in CI: the test hung instead of failing).
        let _stop_on_unwind = StopOnDrop(&stop);
        let mut truth = cell.ground_truth();
        let held = truth.wait_for(Duration::from_secs(20), |t| {
            (t.slide_position_m - tip_m).abs() < 2e-4 && t.slide_velocity_m_per_s.abs() < 1e-3
        });
        assert!(held.is_some(), "the slide never settled at {tip_m} m: {:?}", truth.poll());
        let table_deg = truth.poll().unwrap().table_angle_rad.to_degrees();
        // Table-frame angles whose world direction points at the tip (-x) or away from it.
        let toward = format!("{}", (180.0 - table_deg).rem_euclid(360.0));
        let away = format!("{}", (-table_deg).rem_euclid(360.0));
        let radius_mm = config.part.radius_m * 1e3;
        for (offset_mm, angle, reason) in [
            (format!("{}", -tip_m * 1e3), toward.as_str(), "overlap the slide's tip"),
            (
                format!("{}", -tip_m * 1e3 - radius_mm + 5.0),
                away.as_str(),
                "carry the part into the slide's tip",
            ),
        ] {
            let asked = Instant::now();
            let out = cell.supervisor(&["place", "--offset-mm", &offset_mm, "--angle-deg", angle]);
            assert_eq!(out.status.code(), Some(2), "{offset_mm} mm at {angle}°: {}", describe(&out));
            assert!(
                asked.elapsed() < Duration::from_secs(3),
                "the refusal must come at once, not at the timeout"
            );
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(
                err.contains("refused") && err.contains(reason) && err.contains("supervisor reset"),
                "{err}"
            );
        }
        let wide = ["--set", "axes.slide_home_m=-0.12"]; // the CLI believes in a longer reach
        let out = cell.supervisor(&[&wide[..], &["place", "--offset-mm", "80"]].concat());
        assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("beyond the slide's reach"),
            "{}",
            describe(&out)
        );
        let clear_mm = -tip_m * 1e3 - radius_mm - 2.0;
        let out = cell.supervisor(&["place", "--offset-mm", &clear_mm.to_string(), "--angle-deg", &toward]);
        assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
        let placed = truth.wait_for(Duration::from_secs(2), |t| (t.offset_m() * 1e3 - clear_mm).abs() < 1e-3);
        assert!(
            placed.is_some(),
            "truth does not show the part {clear_mm} mm off-centre: {:?}",
            truth.poll()
        );
        // Another part: refused by the CLI when its body is out of range, placed otherwise.
        let out = cell.supervisor(&["place", "--offset-mm", "1", "--mass-kg", "-1"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
        assert!(err.contains("--mass-kg -1") && err.contains("plant.part_mass_kg"), "{err}");
        let out = cell.supervisor(&["place", "--offset-mm", "2", "--mass-kg", "0.2", "--radius-mm", "25"]);
        assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("mass 0.2 kg, radius 25 mm"),
            "{}",
            describe(&out)
        );
        stop.store(true, Ordering::Relaxed);
        holder.join().unwrap();
    });
}

/// Sets its flag when dropped, on a panic's unwinding as at the end.
struct StopOnDrop<'a>(&'a std::sync::atomic::AtomicBool);

impl Drop for StopOnDrop<'_> {
    fn drop(&mut self) {
        self.0.store(true, std::sync::atomic::Ordering::Relaxed);
    }
}

fn signal(pid: i64, sig: libc::c_int) {
    // SAFETY: signalling a process this test started.
    unsafe { libc::kill(pid as i32, sig) };
}

/// `start` while motion is latched in error-stop (here after a plant stall of 1.5 s in real
/// time, past motion's sensor timeout) is refused with exit 7 naming `supervisor reset`,
/// followed or detached; after `reset` the next start is taken.
#[test]
fn start_is_refused_in_error_stop_until_reset() {
    use std::time::{Duration, Instant};
    let cell = Cell::new("");
    let up = cell.supervisor(&["up", "--detach"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    let status = json_lines(&cell.supervisor(&["status", "--json"])).remove(0);
    let plant = status["plant_sim"]["pid"].as_i64().expect("plant-sim pid");
    signal(plant, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(1500));
    signal(plant, libc::SIGCONT);
    let deadline = Instant::now() + Duration::from_secs(10);
    while json_lines(&cell.supervisor(&["status", "--json"]))[0]["motion"]["state"] != "error-stop" {
        assert!(Instant::now() < deadline, "motion never latched error-stop");
        std::thread::sleep(Duration::from_millis(100));
    }
    for args in [&["start"][..], &["start", "--detach"]] {
        let out = cell.supervisor(args);
        assert_eq!(out.status.code(), Some(7), "{args:?}: {}", describe(&out));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("error-stop") && err.contains("`supervisor reset`"), "{err}");
        assert!(err.contains("sensor samples stopped"), "names motion's fault: {err}");
    }
    let runs = json_lines(&cell.supervisor(&["--json", "runs", "list"]));
    assert!(runs.iter().all(|l| l["event"] != "run"), "a refused start leaves no run record: {runs:?}");
    let reset = cell.supervisor(&["reset"]);
    assert_eq!(reset.status.code(), Some(0), "{}", describe(&reset));
    let deadline = Instant::now() + Duration::from_secs(20);
    while json_lines(&cell.supervisor(&["status", "--json"]))[0]["motion"]["state"] != "standstill" {
        assert!(Instant::now() < deadline, "no standstill after reset");
        std::thread::sleep(Duration::from_millis(100));
    }
    let started = cell.supervisor(&["start", "--detach"]);
    assert_eq!(started.status.code(), Some(0), "{}", describe(&started));
    assert_eq!(cell.supervisor(&["abort"]).status.code(), Some(0));
}

/// A reader that goes (`run --fast --json | head -1`, `runs list | head -1`) closes the pipe:
/// the command neither panics nor abandons its cycle. It finishes the cycle, writes the
/// whole run record (no `.incomplete` folder) and exits with the code it would have had.
/// (The pipe is closed before the command writes anything, so every write meets it closed.)
#[test]
fn a_closed_standard_output_is_not_a_failed_cycle() {
    let cell = Cell::new("");
    let unread = |args: &[&str]| {
        let mut child = cell
            .command(args)
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("spawn supervisor");
        drop(child.stdout.take());
        child.wait_with_output().unwrap()
    };
    let out = unread(&["run", "--fast", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    let runs: Vec<String> = std::fs::read_dir(cell.dir().join("runs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(runs.len(), 1, "{runs:?}");
    assert!(!runs[0].ends_with(".incomplete"), "{runs:?}");
    let summary =
        std::fs::read_to_string(cell.dir().join("runs").join(&runs[0]).join("summary.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&summary).unwrap();
    assert_eq!(summary["result"]["converged"], true, "{summary}");
    let out = unread(&["runs", "list"]);
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    let out = unread(&["--json", "runs", "show", "no-such-run"]);
    assert_eq!(out.status.code(), Some(2), "an error's own code: {}", describe(&out));
}

/// `watch` opens with the cell's current state (both daemons reporting), stamps every line,
/// and exits 3 within a second of `down` instead of repeating its last line.
#[test]
fn watch_stamps_every_line_and_exits_3_when_the_cell_goes_away() {
    let mut cell = Cell::new("");
    let up = cell.supervisor(&["up", "--detach", "--fast"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    let watch = cell.spawn_supervisor(&["watch", "--json"]);
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let down = cell.supervisor(&["down"]);
    assert_eq!(down.status.code(), Some(0), "{}", describe(&down));
    let after_down = std::time::Instant::now();
    let out = cell.wait_supervisor(watch, std::time::Duration::from_secs(10));
    let took = after_down.elapsed();
    assert_eq!(out.status.code(), Some(3), "{}", describe(&out));
    assert!(took < std::time::Duration::from_secs(1), "watch took {took:?} to notice the cell gone");
    let lines = json_lines(&out);
    let first = &lines[0];
    assert_eq!(first["event"], "state", "{first}");
    assert_eq!(first["motion"], "standstill", "{first}");
    assert_eq!(first["planner"], "idle", "{first}");
    let watched = &lines[..lines.len() - 1]; // the last is the command's error line
    assert!(watched.iter().all(|l| l["time_unix_s"].as_f64().is_some_and(|t| t > 1.7e9)), "{lines:?}");
    let gone = &lines[lines.len() - 2];
    assert_eq!(gone["event"], "cell_gone", "{lines:?}");
    assert_eq!(lines.last().unwrap()["exit_code"], 3, "{lines:?}");
}

/// Runs `command` (a supervisor) and gives it `timeout`: a command that blocks (a FIFO
/// opened for reading waits for a writer) is killed and reported, not waited on for good.
fn supervisor_within(
    mut command: std::process::Command,
    timeout: std::time::Duration,
) -> std::process::Output {
    let mut child = command
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + timeout;
    while child.try_wait().unwrap().is_none() {
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!("{command:?} still blocked after {timeout:?}: {}", describe(&out));
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// A configuration file that is not a regular file (a FIFO, a directory, a device) or is
/// larger than 1 MiB is refused at once with exit 2, naming the path and what is allowed —
/// `--config` and `config check` alike (a FIFO used to block the CLI for good).
#[test]
fn config_files_must_be_regular_files_of_at_most_1_mib() {
    let cell = Cell::new("");
    let fifo = cell.dir().join("config.fifo");
    let c_path = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a NUL-terminated path in this test's own folder.
    assert_eq!(unsafe { libc::mkfifo(c_path.as_ptr(), 0o600) }, 0, "mkfifo");
    let large = cell.dir().join("large.toml");
    std::fs::write(&large, "# padding\n".repeat(110_000)).unwrap();
    let folder = cell.dir().join("a-folder");
    std::fs::create_dir_all(&folder).unwrap();
    let device = std::path::PathBuf::from("/dev/zero");
    for path in [&fifo, &large, &folder, &device] {
        let shown = path.to_str().unwrap();
        let mut with_config = std::process::Command::new(cell_tests::bin_dir().join("supervisor"));
        with_config.args(["--config", shown, "status"]).current_dir(cell.dir());
        for (args, command) in
            [("config check", cell.command(&["config", "check", shown])), ("--config", with_config)]
        {
            let out = supervisor_within(command, std::time::Duration::from_secs(5));
            assert_eq!(out.status.code(), Some(2), "{args:?}: {}", describe(&out));
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(err.contains(shown), "{args:?}: the path is named: {err}");
            assert!(
                err.contains("regular file") && err.contains("1 MiB"),
                "{args:?}: what is allowed: {err}"
            );
        }
    }
}

/// A run id is a record's folder name (a cycle id, `<cycle id>.incomplete`, an experiment's
/// `KIND-<unix seconds>`): anything else — a path out of the runs folder, a separator, an
/// empty id — is refused with exit 2 by every command that takes one, naming the value.
#[test]
fn run_ids_are_record_names_only() {
    let cell = Cell::new("");
    let evil = cell.dir().join("evil");
    std::fs::create_dir_all(&evil).unwrap();
    std::fs::write(evil.join("summary.json"), "{\"secret\": 1}").unwrap();
    std::fs::create_dir_all(cell.dir().join("runs")).unwrap();
    for id in ["../evil", "..", "/etc", "", "12/34", "12.incomplete/..", " 12", "+12"] {
        for command in [&["runs", "show"][..], &["replay"][..]] {
            let args: Vec<&str> = command.iter().copied().chain([id]).collect();
            let out = cell.supervisor(&args);
            assert_eq!(out.status.code(), Some(2), "{args:?}: {}", describe(&out));
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(err.contains(&format!("'{id}'")) && err.contains("cycle id"), "{args:?}: {err}");
            assert!(!String::from_utf8_lossy(&out.stdout).contains("secret"), "{args:?}: read outside");
        }
    }
    let out = cell.supervisor(&["runs", "show", "1797000000000000001"]);
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no run record"), "{}", describe(&out));
}

/// A refused number is echoed as it was meant, not as 300 digits (`{}` of an f64 never uses
/// an exponent).
#[test]
fn refused_numbers_are_printed_compactly() {
    let cell = Cell::new("");
    for (args, shown) in [
        (&["place", "--offset-mm", "1e308"][..], "--offset-mm 1e308"),
        (&["place", "--offset-mm", "3", "--mass-kg", "1e300"][..], "--mass-kg 1e300"),
        (&["place", "--offset-mm=-1e-30"][..], "--offset-mm -1e-30"),
    ] {
        let out = cell.supervisor(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", describe(&out));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(shown), "{args:?}: {err}");
        assert!(err.len() < 300, "{args:?}: {} bytes: {err}", err.len());
    }
}
