//! Servo timing: motion's wake-up lateness and sample→command latency at 1 kHz and 4 kHz,
//! with and without SCHED_FIFO, idle and with a process burning a core, beside a bare
//! `clock_nanosleep` loop measured in the same run (the floor this machine allows).
//!
//! Run: `cargo bench -p cell-tests --bench servo_timing` (about a minute; `--quick` halves it).

use std::time::Duration;

use cell_shared::{process, realtime};
use cell_tests::{json_lines, Cell};
use motion::timing::{Histogram, Percentiles};

struct Row {
    what: String,
    rate_hz: u32,
    fifo: bool,
    load: bool,
    wake: Percentiles,
    latency: Option<Percentiles>,
    missed: Option<(u64, u64)>,
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1e3
}

/// A bare absolute-deadline loop on this thread: the lateness floor of the machine.
fn bare_loop(rate_hz: u32, fifo: bool, seconds: f64) -> Percentiles {
    let period_ns = 1_000_000_000 / rate_hz as u64;
    let handle = std::thread::spawn(move || {
        let rt = realtime::apply(if fifo { 80 } else { 0 }, -1);
        assert_eq!(rt.fifo, fifo, "SCHED_FIFO unavailable: {:?}", rt.missing);
        let mut h = Histogram::default();
        let mut next = process::monotonic_ns() + period_ns;
        for _ in 0..(seconds * rate_hz as f64) as u64 {
            process::sleep_until_ns(next);
            h.record(process::monotonic_ns().saturating_sub(next));
            next += period_ns;
        }
        h.summary()
    });
    handle.join().unwrap()
}

fn percentiles(v: &serde_json::Value) -> Percentiles {
    let ns = |k: &str| (v[k].as_f64().unwrap() * 1e3) as u64;
    Percentiles { p50_ns: ns("p50"), p99_ns: ns("p99"), p999_ns: ns("p99_9"), max_ns: ns("max") }
}

/// The real cell (plant-sim, motion, planner idle) for `seconds`; motion's own histograms.
fn cell_run(rate_hz: u32, fifo: bool, load: bool, seconds: f64) -> Row {
    let priority =
        if fifo { "" } else { "[motion]\nrealtime_priority = 0\n[plant]\nrealtime_priority = 0\n" };
    let mut cell = Cell::new(&format!("servo_rate_hz = {rate_hz}\n{priority}"));
    let up = cell.supervisor(&["up", "--detach"]);
    assert_eq!(up.status.code(), Some(0), "{}", cell_tests::describe(&up));
    let hog = load.then(|| cell.spawn_daemon("burn-core"));
    std::thread::sleep(Duration::from_secs_f64(seconds));
    let status = json_lines(&cell.supervisor(&["status", "--json"])).remove(0);
    if let Some(pid) = hog {
        // SAFETY: our own child.
        unsafe { libc::kill(pid as i32, libc::SIGKILL) };
    }
    let m = &status["motion"];
    assert_eq!(m["realtime"].as_bool().unwrap(), fifo, "{status}");
    Row {
        what: "motion (real cell)".into(),
        rate_hz,
        fifo,
        load,
        wake: percentiles(&m["wake_lateness_us"]),
        latency: Some(percentiles(&m["latency_us"])),
        missed: Some((m["missed_periods"].as_u64().unwrap(), m["periods"].as_u64().unwrap())),
    }
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let seconds = if quick { 2.0 } else { 4.0 };
    let mut rows = Vec::new();
    for rate_hz in [1000, 4000] {
        for fifo in [false, true] {
            for load in [false, true] {
                let mut hog = None;
                if load {
                    hog = Some(
                        std::process::Command::new(cell_tests::bin_dir().join("burn-core")).spawn().unwrap(),
                    );
                }
                let wake = bare_loop(rate_hz, fifo, seconds / 2.0);
                if let Some(mut h) = hog {
                    let _ = h.kill();
                    let _ = h.wait();
                }
                rows.push(Row {
                    what: "bare clock_nanosleep".into(),
                    rate_hz,
                    fifo,
                    load,
                    wake,
                    latency: None,
                    missed: None,
                });
                rows.push(cell_run(rate_hz, fifo, load, seconds));
            }
        }
    }
    println!("| loop | rate | SCHED_FIFO | core burnt | wake-up lateness p50 / p99 / p99.9 / max (µs) | sample→command latency p50 / p99 / p99.9 / max (µs) | missed periods |");
    println!("|---|---|---|---|---|---|---|");
    for r in rows {
        let fmt = |p: &Percentiles| {
            format!("{:.0} / {:.0} / {:.0} / {:.0}", us(p.p50_ns), us(p.p99_ns), us(p.p999_ns), us(p.max_ns))
        };
        println!(
            "| {} | {} Hz | {} | {} | {} | {} | {} |",
            r.what,
            r.rate_hz,
            if r.fifo { "yes" } else { "no" },
            if r.load { "yes" } else { "no" },
            fmt(&r.wake),
            r.latency.as_ref().map_or("–".into(), fmt),
            r.missed
                .map_or("–".into(), |(m, p)| format!("{m} of {p} ({:.2} %)", 100.0 * m as f64 / p as f64)),
        );
    }
}
