//! Section 5, scaling: the round trip against payload size (bare iceoryx2 and UDS, `[u8; N]` both
//! ways, back to back and paced at 1 kHz as the servo is), and the real-motion round trip
//! and motion's servo timing against the number of subscribers on the sensor service.

use std::time::Instant;

use cell_tests::pingpong::PAYLOAD_SIZES;
use motion::timing::Percentiles;

use crate::ipc::{bytes_round_trips, motion_round_trips, uds_round_trips};
use crate::report::{quartet, Report};
use crate::servo::cell_run;
use crate::Options;

const PACE_NS: u64 = 1_000_000;

/// iceoryx2 round trips of `size` bytes (a const generic: one arm per swept size).
fn iceoryx2_bytes(opts: &Options, size: usize, count: usize, period_ns: Option<u64>) -> Percentiles {
    match size {
        64 => bytes_round_trips::<64>(opts, count, period_ns),
        256 => bytes_round_trips::<256>(opts, count, period_ns),
        1024 => bytes_round_trips::<1024>(opts, count, period_ns),
        4096 => bytes_round_trips::<4096>(opts, count, period_ns),
        _ => unreachable!("PAYLOAD_SIZES and this match disagree"),
    }
}

fn payload(opts: &Options, report: &mut Report) {
    let count = opts.pick(50_000, 5_000);
    let paced = opts.pick(3_000, 300);
    report.section(
        "5a. Scaling with payload size",
        &format!(
            "Bare ping-pong, the same size both ways (`ipc-echo bytes` / `ipc-echo uds`), {count} round trips \
             back to back, and {paced} paced at 1 kHz (each ping on the next absolute 1 ms deadline, as the \
             servo is woken: cold caches, a sleeping peer). The cell's own sample is {} B. Times in µs, \
             p50 / p99 / p99.9 / max.",
            size_of::<cell_shared::messages::SensorSample>()
        ),
    );
    let mut rows = Vec::new();
    for size in PAYLOAD_SIZES {
        let ice = iceoryx2_bytes(opts, size, count, None);
        let uds = uds_round_trips(opts, (size, size), count, None, false);
        let ice_paced = iceoryx2_bytes(opts, size, paced, Some(PACE_NS));
        let uds_paced = uds_round_trips(opts, (size, size), paced, Some(PACE_NS), false);
        rows.push(vec![
            format!("{size} B"),
            quartet(&ice),
            quartet(&uds),
            format!("{:.2}", uds.p50_ns as f64 / ice.p50_ns.max(1) as f64),
            quartet(&ice_paced),
            quartet(&uds_paced),
        ]);
    }
    report.table(
        &["payload", "iceoryx2", "UDS", "UDS ÷ iceoryx2 (p50)", "iceoryx2 paced 1 kHz", "UDS paced 1 kHz"],
        &rows,
    );
}

fn subscribers(opts: &Options, report: &mut Report) {
    let count = opts.pick(50_000, 5_000);
    let seconds = opts.pick(4.0, 0.7);
    report.section(
        "5b. Scaling with sensor subscribers",
        &format!(
            "N subscribers on the cell's sensor service: motion plus N−1 that drain and drop samples every \
             2 ms as the planner does (threads of one `ipc-echo sink` process; the planner itself is left \
             out so the count is exact; the service allows 8). Round trip: {count} through the real motion \
             as in section 1. Servo timing: plant-sim (real-time clock, 1 kHz) and motion for {seconds} s, \
             motion's own histograms{}. Times in µs, p50 / p99 / p99.9 / max.",
            if opts.fifo { ", SCHED_FIFO" } else { "" }
        ),
    );
    let mut rows = Vec::new();
    for n in [1usize, 2, 4, 8] {
        let (rtt, _) = motion_round_trips(opts, count, n - 1);
        let servo = cell_run(1000, opts.fifo, false, Some(n - 1), seconds);
        rows.push(vec![
            n.to_string(),
            quartet(&rtt),
            quartet(&servo.wake),
            quartet(&servo.latency),
            servo.missed(),
        ]);
    }
    report.table(
        &[
            "sensor subscribers",
            "round trip via motion",
            "wake-up lateness (1 kHz)",
            "sample→command latency (1 kHz)",
            "missed periods",
        ],
        &rows,
    );
}

pub fn run(opts: &Options, report: &mut Report) {
    let t = Instant::now();
    payload(opts, report);
    subscribers(opts, report);
    report.say(&format!("({:.0} s)\n", t.elapsed().as_secs_f64()));
}
