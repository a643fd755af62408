//! Faults in the sensor stream, injected by the real plant-sim (`plant.stream_fault`) and
//! met by the real motion and planner: each is detected and reported, never acted on as if
//! valid. Harmless ones (a repeat, an old sample arriving late, a short burst of bad time
//! stamps) are refused and counted while the cycle still converges; a persistent or
//! dangerous one latches motion's error-stop (or ends the cycle) with a reason that names it.

use cell_tests::{cycle_done, describe, json_lines, Cell};
use serde_json::Value;

struct Outcome {
    start_exit: Option<i32>,
    done: Value,
    motion: Value,
}

/// A lockstep cell with `fault` injected from `after_s` of plant time for `duration_s`; one
/// followed cycle, then motion's status.
fn cycle_with(fault: &str, after_s: f64, duration_s: f64) -> Outcome {
    let cell = Cell::new(&format!(
        "[plant]\nstream_fault = \"{fault}\"\nstream_fault_after_s = {after_s}\nstream_fault_duration_s = {duration_s}\n"
    ));
    let up = cell.supervisor(&["up", "--detach", "--fast"]);
    assert_eq!(up.status.code(), Some(0), "{fault}: {}", describe(&up));
    let start = cell.supervisor(&["start", "--json"]);
    // A lockstep plant may reach the fault before the start arrives: motion has latched
    // already and the start is refused (exit 7, naming reset); there is no cycle then.
    let lines = json_lines(&start);
    let done = if start.status.code() == Some(7) { Value::Null } else { cycle_done(&lines).clone() };
    let status = json_lines(&cell.supervisor(&["status", "--json"])).remove(0);
    Outcome { start_exit: start.status.code(), done, motion: status["motion"].clone() }
}

fn rejected(o: &Outcome) -> u64 {
    o.motion["rejected_samples"].as_u64().expect("motion reports rejected samples")
}

#[test]
fn repeated_and_late_samples_are_refused_and_the_cycle_converges() {
    // Two seconds of every sample twice / of the previous sample sent again behind each new one.
    for fault in ["duplicate", "out-of-order"] {
        let o = cycle_with(fault, 0.5, 2.0);
        assert_eq!(o.start_exit, Some(0), "{fault}: {}", o.done);
        assert_eq!(o.done["converged"], true, "{fault}: {}", o.done);
        assert!(o.done["true_offset_um"].as_f64().unwrap() < 2.5, "{fault}: {}", o.done);
        assert!(rejected(&o) >= 1000, "{fault}: only {} refused of ~2000", rejected(&o));
        assert_eq!(o.motion["state"], "standstill", "{fault}: {}", o.motion);
    }
}

#[test]
fn a_short_burst_of_bad_time_stamps_is_refused_and_tolerated() {
    // 10 periods, under the 25-period limit: refused, counted, no fault.
    for fault in ["future", "past"] {
        let o = cycle_with(fault, 0.5, 0.010);
        assert_eq!(o.start_exit, Some(0), "{fault}: {}", o.done);
        assert_eq!(o.done["converged"], true, "{fault}: {}", o.done);
        assert!((10..=11).contains(&rejected(&o)), "{fault}: {} refused", rejected(&o));
    }
}

#[test]
fn persistent_bad_time_stamps_latch_error_stop() {
    for fault in ["future", "past"] {
        let o = cycle_with(fault, 0.5, 1.0);
        assert!(matches!(o.start_exit, Some(1) | Some(7)), "{fault}: {}", o.done);
        assert_ne!(o.done["converged"], true);
        assert_eq!(o.motion["state"], "error-stop", "{fault}: {}", o.motion);
        let why = o.motion["last_fault"].as_str().unwrap();
        assert!(why.contains("time stamps inconsistent"), "{fault}: {why}");
        assert!(rejected(&o) >= 25);
        if o.start_exit == Some(1) {
            assert!(
                o.done["motion_reason"].as_str().unwrap_or("").contains("time stamps"),
                "{fault}: {}",
                o.done
            );
        }
    }
}

#[test]
fn an_encoder_dropout_latches_error_stop_at_once() {
    let o = cycle_with("encoder-dropout", 1.0, 0.05);
    assert!(matches!(o.start_exit, Some(1) | Some(7)), "{}", o.done);
    assert_eq!(o.motion["state"], "error-stop", "{}", o.motion);
    assert!(o.motion["last_fault"].as_str().unwrap().contains("encoder"), "{}", o.motion);
    // The cycle's result names motion's fault, though no strike was running to report it.
    if o.start_exit == Some(1) {
        assert!(o.done["motion_reason"].as_str().unwrap_or("").contains("encoder"), "{}", o.done);
    }
}

#[test]
fn a_frozen_probe_ends_the_cycle_instead_of_reading_centred() {
    // Frozen from the first measurement on: a frozen probe reads "no runout" — centred.
    let o = cycle_with("frozen-probe", 0.3, 1000.0);
    assert_eq!(o.start_exit, Some(1), "{}", o.done);
    assert_eq!(o.done["converged"], false, "{}", o.done);
    assert!(o.done["end"].as_str().unwrap().contains("probe reading froze"), "{}", o.done);
}
