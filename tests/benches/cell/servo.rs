//! Section 2, servo timing: motion's own wake-up lateness and sample→command latency histograms
//! (read from `supervisor status --json`) in a real cell at 1 and 4 kHz, idle and with a
//! core burnt, beside a bare absolute-deadline `clock_nanosleep` loop measured in the same
//! run (the floor this machine allows). Also used by the subscriber sweep ([`crate::scaling`]).

use std::process::{Child, Command};
use std::time::{Duration, Instant};

use cell_runtime::process;
use cell_tests::{bin_dir, json_lines, Cell};
use motion::timing::{Histogram, Percentiles};

use crate::ipc::wait_for_sensor_subscribers;
use crate::report::{quartet, Report};
use crate::Options;

/// `burn-core`, the fault tests' CPU hog, standing in for a planner that burns a core (it
/// runs, as the planner does, under normal scheduling). Killed and reaped on drop.
pub struct Hog(Child);

impl Hog {
    pub fn start() -> Self {
        Hog(Command::new(bin_dir().join("burn-core")).spawn().expect("start burn-core"))
    }
}

impl Drop for Hog {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A bare absolute-deadline loop on a thread of its own: the lateness floor of the machine.
fn bare_loop(rate_hz: u32, fifo: bool, seconds: f64) -> Percentiles {
    let period_ns = 1_000_000_000 / rate_hz as u64;
    std::thread::spawn(move || {
        crate::ipc::real_time(if fifo { 80 } else { 0 });
        let mut h = Histogram::default();
        let mut next = process::monotonic_ns() + period_ns;
        for _ in 0..(seconds * rate_hz as f64) as u64 {
            process::sleep_until_ns(next);
            h.record(process::monotonic_ns().saturating_sub(next));
            next += period_ns;
        }
        h.summary()
    })
    .join()
    .expect("bare loop thread")
}

fn from_status(v: &serde_json::Value) -> Percentiles {
    let ns = |k: &str| (v[k].as_f64().unwrap_or(f64::NAN) * 1e3) as u64;
    Percentiles { p50_ns: ns("p50"), p99_ns: ns("p99"), p999_ns: ns("p99_9"), max_ns: ns("max") }
}

pub struct Servo {
    pub wake: Percentiles,
    pub latency: Percentiles,
    pub missed: u64,
    pub periods: u64,
}

impl Servo {
    pub fn missed(&self) -> String {
        format!(
            "{} of {} ({:.2} %)",
            self.missed,
            self.periods,
            100.0 * self.missed as f64 / self.periods.max(1) as f64
        )
    }
}

/// A real cell for `seconds`, then motion's own histograms (cumulative since its start).
/// `sinks: None`: the whole cell (`supervisor up --detach`: plant-sim, motion, planner idle).
/// `sinks: Some(n)`: plant-sim and motion only, plus `n` subscribers that drain the sensor
/// service, so motion and the sinks are all its subscribers.
pub fn cell_run(rate_hz: u32, fifo: bool, load: bool, sinks: Option<usize>, seconds: f64) -> Servo {
    let priority =
        if fifo { "" } else { "[motion]\nrealtime_priority = 0\n[plant]\nrealtime_priority = 0\n" };
    let mut cell = Cell::new(&format!("servo_rate_hz = {rate_hz}\n{priority}"));
    match sinks {
        None => {
            let up = cell.supervisor(&["up", "--detach"]);
            assert_eq!(up.status.code(), Some(0), "{}", cell_tests::describe(&up));
        }
        Some(n) => {
            cell.spawn_daemon("plant-sim");
            cell.spawn_daemon("motion");
            if n > 0 {
                let prefix = cell.prefix.clone();
                cell.spawn_binary("ipc-echo", &["sink", &prefix, &n.to_string()]);
            }
            wait_for_sensor_subscribers(&cell.prefix, 1 + n).expect("subscribers attach");
        }
    }
    let hog = load.then(Hog::start);
    std::thread::sleep(Duration::from_secs_f64(seconds));
    let status = json_lines(&cell.supervisor(&["status", "--json"])).remove(0);
    drop(hog);
    let m = &status["motion"];
    assert_eq!(m["realtime"].as_bool(), Some(fifo), "motion's SCHED_FIFO is not as asked: {status}");
    Servo {
        wake: from_status(&m["wake_lateness_us"]),
        latency: from_status(&m["latency_us"]),
        missed: m["missed_periods"].as_u64().unwrap_or(0),
        periods: m["periods"].as_u64().unwrap_or(0),
    }
}

pub fn run(opts: &Options, report: &mut Report) {
    let seconds = opts.pick(4.0, 1.0);
    let fifo_modes: &[bool] = match (opts.fifo, opts.quick) {
        (true, false) => &[true, false],
        (true, true) => &[true],
        (false, _) => &[false],
    };
    report.section(
        "2. Servo timing",
        &format!(
            "The real cell (`supervisor up --detach`: plant-sim's real-time clock publishing one sample per \
             period, motion answering, planner idle) for {seconds} s per row; motion's own histograms \
             (cumulative since its start, 1 µs buckets) from `supervisor status --json`. Wake-up lateness: \
             sample published → motion awake; latency: sample published → drive command sent. \
             *Core burnt*: `burn-core` (a CPU-hungry stand-in for the planner, under normal scheduling \
             like the planner) spins for the whole row. The bare loop is an absolute-deadline \
             `clock_nanosleep` loop on a thread of this bench for {} s, same policy. Times in µs.",
            seconds / 2.0
        ),
    );
    let started = Instant::now();
    let mut rows = Vec::new();
    for rate_hz in [1000, 4000] {
        for &fifo in fifo_modes {
            for load in [false, true] {
                let hog = load.then(Hog::start);
                let bare = bare_loop(rate_hz, fifo, seconds / 2.0);
                drop(hog);
                let cell = cell_run(rate_hz, fifo, load, None, seconds);
                let yn = |b: bool| if b { "yes" } else { "no" }.to_string();
                let head = vec![format!("{rate_hz} Hz"), yn(fifo), yn(load)];
                rows.push(
                    [
                        head.clone(),
                        vec!["bare clock_nanosleep".into(), quartet(&bare), "–".into(), "–".into()],
                    ]
                    .concat(),
                );
                rows.push(
                    [
                        head,
                        vec![
                            "motion (real cell)".into(),
                            quartet(&cell.wake),
                            quartet(&cell.latency),
                            cell.missed(),
                        ],
                    ]
                    .concat(),
                );
            }
        }
    }
    report.table(
        &[
            "rate",
            "SCHED_FIFO",
            "core burnt",
            "loop",
            "wake-up lateness p50 / p99 / p99.9 / max",
            "sample→command latency p50 / p99 / p99.9 / max",
            "missed periods",
        ],
        &rows,
    );
    report.say(&format!("({:.0} s)\n", started.elapsed().as_secs_f64()));
}
