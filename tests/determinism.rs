//! The lockstep barrier (issue 14): the same seed and configuration give the same cycle bit
//! for bit through the four daemons, whatever the scheduler did; another seed gives another
//! cycle; and the in-process lab tells the same story as the daemons. Judged from the run
//! records' recordings (every field of every cycle event, impulse, report, sample, drive
//! command and ground truth), read back with `supervisor::replay`.

use cell_lab::{start_request, Lab};
use cell_shared::config::CellConfig;
use cell_tests::{cycle_done, describe, json_lines, Cell};
use supervisor::replay::{compare, read_recording, Recording};

/// `run --fast` with `seed` on `cell`: the run record's folder and the cycle's end line.
fn lockstep_run(cell: &Cell, seed: u64) -> (std::path::PathBuf, serde_json::Value) {
    let out = cell.supervisor(&["--json", "--set", &format!("plant.seed={seed}"), "run", "--fast"]);
    assert!(matches!(out.status.code(), Some(0 | 1)), "seed {seed}: {}", describe(&out));
    let lines = json_lines(&out);
    let record = lines
        .iter()
        .find(|l| l["event"] == "run_record")
        .and_then(|l| l["folder"].as_str())
        .unwrap_or_else(|| panic!("seed {seed}: no run record: {}", describe(&out)));
    (cell.dir().join(record), cycle_done(&lines).clone())
}

fn recording(folder: &std::path::Path) -> Recording {
    read_recording(&folder.join("recording.mcap")).unwrap()
}

#[test]
fn the_same_seed_twice_gives_the_same_cycle_bit_for_bit_and_another_seed_another() {
    let cell = Cell::new("");
    let (first, done_first) = lockstep_run(&cell, 11);
    let (second, done_second) = lockstep_run(&cell, 11);
    let (other, _) = lockstep_run(&cell, 12);
    let same = compare(&recording(&first), &recording(&second), 1e-3);
    eprintln!("seed 11 twice: {:?}", same.compared);
    assert_eq!(same.first_difference, None, "the same seed twice");
    let count = |topic: &str| same.compared.iter().find(|(t, _)| *t == topic).map_or(0, |(_, n)| *n);
    assert!(
        count("cycle-events") >= 5 && count("impulse") >= 2,
        "a whole cycle compared: {:?}",
        same.compared
    );
    assert!(count("sensor") > 3_000 && count("drive") > 3_000, "the periods compared: {:?}", same.compared);
    for key in ["strikes", "final_offset_um", "true_offset_um", "plant_time_s", "end"] {
        assert_eq!(done_first[key], done_second[key], "{key}");
    }
    let differs = compare(&recording(&first), &recording(&other), 1e-3);
    let d = differs.first_difference.expect("another seed, another cycle");
    eprintln!("seed 11 against 12: first difference {d:?}");
}

/// The events of one cycle on the in-process lab, as the daemons' recorder would write them.
fn lab_events(config: &CellConfig) -> Recording {
    let mut events = Recording::default();
    let mut lab = Lab::new(config);
    lab.run_cycle(&start_request(config), 2_000_000, |event, _| {
        events.push("cycle-events", recorder::recording::typed::to_json(event));
    });
    events
}

#[test]
fn the_lab_and_the_daemons_tell_the_same_cycle_for_20_seeds() {
    let cell = Cell::new("");
    let mut config = cell.config();
    for seed in 1..=20 {
        config.plant.seed = seed;
        let (folder, done) = lockstep_run(&cell, seed);
        let mut daemons = recording(&folder);
        daemons.keep_only(&["cycle-events"]);
        let lab = lab_events(&config);
        let c = compare(&lab, &daemons, config.servo_period_s());
        // A failing seed's record outlives the cell's folder, for `supervisor replay` or Python.
        let kept = std::env::temp_dir().join(format!("determinism-{}-seed{seed}", std::process::id()));
        if c.first_difference.is_some() || c.total() < 5 {
            let copied = std::process::Command::new("cp").arg("-r").arg(&folder).arg(&kept).status();
            assert!(copied.is_ok_and(|s| s.success()), "could not keep {}", folder.display());
        }
        // What parted them comes first: a short count alone does not say which side is short.
        assert_eq!(
            c.first_difference,
            None,
            "seed {seed}: lab against daemons ({:?} compared); the daemons' cycle: {done}; their \
             record kept in {}",
            c.compared,
            kept.display()
        );
        assert!(
            c.total() >= 5,
            "seed {seed}: a whole cycle: {:?}; the daemons' cycle: {done}; their record kept in {}",
            c.compared,
            kept.display()
        );
        let _ = std::fs::remove_dir_all(&folder);
    }
}

#[test]
fn replay_reproduces_a_recorded_run_and_names_where_a_changed_one_parts() {
    let cell = Cell::new("");
    let (folder, _) = lockstep_run(&cell, 4);
    let id = folder.file_name().unwrap().to_str().unwrap().to_string();

    let same = cell.supervisor(&["--json", "replay", &id]);
    assert_eq!(same.status.code(), Some(0), "{}", describe(&same));
    let line = json_lines(&same).into_iter().find(|l| l["event"] == "replay").expect("a replay line");
    assert_eq!(line["identical"], true, "{line}");
    assert!(line["compared"]["sensor"].as_u64().unwrap() > 3_000, "{line}");
    assert!(line["compared"]["cycle-events"].as_u64().unwrap() >= 5, "{line}");
    let replayed = line["replayed"].as_str().unwrap();
    assert_ne!(replayed, id, "the replay leaves a record of its own");

    let changed = cell.supervisor(&["--set", "planner.friction_kinetic=0.1", "replay", &id]);
    assert_eq!(changed.status.code(), Some(1), "{}", describe(&changed));
    let text = String::from_utf8_lossy(&changed.stdout);
    assert!(text.contains(&format!("replay of {id} differs\n  first at ")), "{text}");
    assert!(text.lines().all(|l| l.chars().count() <= 80), "fits 80 columns: {text}");
    let changed = cell.supervisor(&["--json", "--set", "planner.friction_kinetic=0.1", "replay", &id]);
    let line = json_lines(&changed).into_iter().find(|l| l["event"] == "replay").expect("a replay line");
    let d = &line["first_difference"];
    eprintln!("friction prior changed: {d}");
    assert_eq!(line["identical"], false);
    assert!(
        ["cycle-events", "impulse"].contains(&d["topic"].as_str().unwrap()),
        "a decision parts first: {d}"
    );
    assert_ne!(d["recorded"], d["replayed"], "{d}");

    let unknown = cell.supervisor(&["replay", "no-such-run"]);
    assert_eq!(unknown.status.code(), Some(2), "{}", describe(&unknown));
    assert!(
        String::from_utf8_lossy(&unknown.stderr).contains("supervisor runs list"),
        "{}",
        describe(&unknown)
    );
}
