//! Long-running behaviour. `soak_100_cycles` is opt-in (about 3 minutes):
//!
//! ```sh
//! cargo test --release -p cell-tests --test integration soak:: -- --ignored --nocapture
//! ```
//!
//! 100 consecutive lockstep cycles on one set of daemons, each from a new part placed at a
//! seeded offset and angle, with the plant's scatter: zero failures, and every daemon's
//! resident memory flat (no growth over the second half of the run).

use cell_tests::{cycle_done, describe, json_lines, Cell};
use serde_json::Value;

fn rss_kib(pid: u64) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).expect("daemon alive");
    let line = status.lines().find(|l| l.starts_with("VmRSS:")).expect("VmRSS");
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

fn daemon_pids(cell: &Cell) -> Vec<(String, u64)> {
    let status = json_lines(&cell.supervisor(&["status", "--json"])).remove(0);
    ["plant_sim", "motion", "planner"]
        .iter()
        .map(|k| {
            (k.to_string(), status[k]["pid"].as_u64().unwrap_or_else(|| panic!("{k} not running: {status}")))
        })
        .collect()
}

/// Places a part and runs a followed cycle from it.
fn cycle_from(cell: &Cell, offset_mm: f64, angle_deg: f64) -> Value {
    let place = cell.supervisor(&[
        "place",
        "--offset-mm",
        &offset_mm.to_string(),
        "--angle-deg",
        &angle_deg.to_string(),
    ]);
    assert_eq!(place.status.code(), Some(0), "{}", describe(&place));
    let out = cell.supervisor(&["start", "--json"]);
    assert_eq!(out.status.code(), Some(0), "from {offset_mm} mm at {angle_deg}°: {}", describe(&out));
    let lines = json_lines(&out);
    let first = lines.iter().find(|v| v["event"] == "strike").expect("a strike");
    // On the fly the first estimate may come from a quarter turn: 0.2 µm + 3·10⁻⁴ of the
    // offset within three standard errors (1 µm + 5·10⁻⁴ here).
    let allowed_um = 1.0 + 5e-4 * offset_mm * 1e3;
    assert!(
        (first["offset_before_um"].as_f64().unwrap() - offset_mm * 1e3).abs() < allowed_um,
        "the cycle started from the placed part: {first}"
    );
    cycle_done(&lines).clone()
}

#[test]
fn placing_a_part_starts_the_next_cycle_from_there() {
    let cell = Cell::new("");
    let up = cell.supervisor(&["up", "--detach", "--fast"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    for (offset_mm, angle_deg) in [(12.0, 33.0), (0.5, -120.0)] {
        let done = cycle_from(&cell, offset_mm, angle_deg);
        assert_eq!(done["converged"], true, "{done}");
        assert!(done["true_offset_um"].as_f64().unwrap() < 2.5);
    }
    let refused = cell.supervisor(&["place", "--offset-mm", "71"]);
    assert_eq!(refused.status.code(), Some(2), "{}", describe(&refused));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--offset-mm 71"));
}

#[test]
#[ignore = "soak: ~3 minutes; run with --ignored"]
fn soak_100_cycles() {
    let cell = Cell::new("");
    let up = cell.supervisor(&["up", "--detach", "--fast"]);
    assert_eq!(up.status.code(), Some(0), "{}", describe(&up));
    let pids = daemon_pids(&cell);
    let mut x: u64 = 0x5eed;
    let mut next = || {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut strikes = Vec::new();
    let mut rss_at_10 = Vec::new();
    let mut rss_at_50 = Vec::new();
    for cycle in 1..=100 {
        let (offset_mm, angle_deg) = (0.5 + 24.5 * next(), 360.0 * next() - 180.0);
        let done = cycle_from(&cell, offset_mm, angle_deg);
        assert_eq!(done["converged"], true, "cycle {cycle}: {done}");
        assert!(done["true_offset_um"].as_f64().unwrap() < 2.5, "cycle {cycle}: {done}");
        strikes.push(done["strikes"].as_u64().unwrap());
        if cycle % 10 == 0 {
            let now: Vec<u64> = pids.iter().map(|(_, pid)| rss_kib(*pid)).collect();
            eprintln!("after {cycle} cycles: resident KiB {now:?}");
            match cycle {
                10 => rss_at_10 = now,
                50 => rss_at_50 = now,
                _ => {}
            }
        }
    }
    assert_eq!(daemon_pids(&cell), pids, "a daemon was restarted during the soak");
    strikes.sort_unstable();
    eprintln!("100 cycles converged; strikes median {} max {}", strikes[50], strikes[99]);
    for (((name, pid), at_10), at_50) in pids.iter().zip(rss_at_10).zip(rss_at_50) {
        let end = rss_kib(*pid);
        eprintln!("{name}: resident {at_10} KiB after 10 cycles, {at_50} after 50, {end} after 100");
        // Flat: the heap and iceoryx2's connection tables settle within the first cycles
        // (measured: motion +576 KiB in steps up to cycle 40, then nothing); a leak per
        // cycle would keep growing through the second half.
        assert!(end <= at_50 + 128, "{name} grew from {at_50} KiB to {end} KiB over cycles 50..100");
        assert!(end <= at_10 + 1024, "{name} grew from {at_10} KiB to {end} KiB over cycles 10..100");
    }
}
