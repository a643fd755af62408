//! Section 1, IPC round trip: sensor sample → motion → drive command through the real motion daemon
//! (the bench plays the plant), beside a bare iceoryx2 ping-pong of the same payload types
//! on the same service definitions (peer: `ipc-echo cell`, no servo logic) and a
//! Unix-domain-socket ping-pong of the same byte sizes (`ipc-echo uds`). Every peer is a
//! process of its own, woken by a blocking wait; the measuring thread and the peer run
//! SCHED_FIFO (plant 70, motion 80) where available.

use std::os::unix::net::{UnixListener, UnixStream};
use std::time::{Duration, Instant};

use cell_lab::Plant;
use cell_runtime::{process, realtime};
use cell_shared::messages::{AxisState, DriveCommand, MotionStatus, Reason, SensorSample, DRIVE_ENABLED};
use cell_shared::services;
use cell_tests::pingpong::{self, Endpoint, Error};
use cell_tests::Cell;
use iceoryx2::prelude::ZeroCopySend;
use motion::timing::Percentiles;

use crate::report::{percentiles, quartet, ratios, Report};
use crate::Options;

/// Runs `f` on a thread of its own and returns its result: iceoryx2 ports are `!Send`
/// (created there), and the thread's SCHED_FIFO must not be inherited by the processes the
/// bench spawns later.
pub fn on_own_thread<R: Send>(f: impl FnOnce() -> Result<R, Error> + Send) -> R {
    std::thread::scope(|s| s.spawn(|| f().map_err(|e| e.to_string())).join())
        .expect("measuring thread panicked")
        .unwrap_or_else(|e| panic!("measurement failed: {e}"))
}

/// SCHED_FIFO for the calling thread (priority 0: left as it is).
pub fn real_time(priority: u32) {
    if priority > 0 {
        let rt = realtime::apply(priority, -1);
        assert!(rt.fifo, "SCHED_FIFO unavailable: {:?}", rt.missing);
    }
}

/// Times `count` round trips (after a tenth as many unrecorded ones to warm up), each done
/// by `one(sequence)`; with `period_ns`, each starts on the next absolute deadline of that
/// period (a paced exchange, like the servo's), else back to back.
fn time_round_trips(
    count: usize,
    period_ns: Option<u64>,
    mut one: impl FnMut(u64) -> Result<(), Error>,
) -> Result<Vec<u64>, Error> {
    let warmup = (count / 10).max(100);
    let mut samples = Vec::with_capacity(count);
    let mut next = process::monotonic_ns();
    for i in 0..(warmup + count) as u64 {
        if let Some(p) = period_ns {
            next += p;
            process::sleep_until_ns(next);
        }
        let t0 = process::monotonic_ns();
        one(i + 1)?;
        let dt = process::monotonic_ns() - t0;
        if i >= warmup as u64 {
            samples.push(dt);
        }
    }
    Ok(samples)
}

/// Round trips over an iceoryx2 [`Endpoint`]: publish + notify, blocking wait for the
/// answer to the same sequence. First pings until the peer answers (it may be starting).
pub fn iceoryx2_round_trips<Out, In>(
    endpoint: &Endpoint<Out, In>,
    count: usize,
    period_ns: Option<u64>,
    make: impl Fn(u64) -> Out,
    sequence_of: impl Fn(&In) -> u64,
) -> Result<Vec<u64>, Error>
where
    Out: std::fmt::Debug + ZeroCopySend + Copy + 'static,
    In: std::fmt::Debug + ZeroCopySend + Copy + 'static,
{
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut handshake = 0;
    loop {
        handshake += 1;
        endpoint.send(make(handshake))?;
        if endpoint.receive(Duration::from_millis(20), |r| sequence_of(r) == handshake)?.is_some() {
            break;
        }
        if Instant::now() > deadline {
            return Err("the peer never answered (did it start?)".into());
        }
    }
    time_round_trips(count, period_ns, |seq| {
        let seq = handshake + seq;
        endpoint.send(make(seq))?;
        match endpoint.receive(Duration::from_secs(1), |r| sequence_of(r) == seq)? {
            Some(_) => Ok(()),
            None => Err(format!("no answer to sequence {seq} within 1 s").into()),
        }
    })
}

pub fn wait_for_sensor_subscribers(prefix: &str, want: usize) -> Result<(), Error> {
    let node = services::create_node(prefix, "bench-observer")?;
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let n = pingpong::sensor_subscribers(&node, prefix)?;
        if n == want {
            return Ok(());
        }
        if Instant::now() > deadline {
            return Err(format!("sensor service has {n} subscribers, expected {want}").into());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// This thread as the plant of `cell`: plausible samples (the plant's own first sample —
/// slide at home, at rest — with consecutive sequence numbers and plant time), answered by
/// whatever holds the cell's motion side. Waits for `subscribers` on the sensor service.
/// Also returns the newest motion status published during the run, if any.
fn plant_round_trips(
    opts: &Options,
    cell: &Cell,
    subscribers: usize,
    count: usize,
    spin: bool,
) -> (Percentiles, Option<MotionStatus>) {
    let config = cell.config();
    let template = Plant::new(&config).sample();
    let period_ns = (config.servo_period_s() * 1e9).round() as u64;
    let prefix = cell.prefix.as_str();
    let (mut samples, status) = on_own_thread(|| {
        wait_for_sensor_subscribers(prefix, subscribers)?;
        let node = services::create_node(prefix, "bench-plant")?;
        let endpoint = Endpoint::plant(&node, prefix)?.spinning(spin);
        let status = services::MOTION_STATUS.subscriber(&node, prefix)?;
        real_time(if spin { 0 } else { opts.priority(70) });
        // Sequence numbers (and plant time) count on from the plant's first sample; the
        // drive reports itself enabled, as a real one does once motion enables it (motion
        // latches error-stop if the drive stays off while it holds the axis).
        let base = template.sequence;
        let make = |n: u64| SensorSample {
            sequence: base + n,
            time_ns: template.time_ns + n * period_ns,
            published_ns: process::monotonic_ns(),
            drive_flags: DRIVE_ENABLED,
            ..template
        };
        let samples = iceoryx2_round_trips(&endpoint, count, None, make, |c: &DriveCommand| {
            c.answers_sequence.wrapping_sub(base)
        })?;
        let mut newest = None;
        while let Some(s) = status.receive()? {
            newest = Some(*s);
        }
        Ok((samples, newest))
    });
    (percentiles(&mut samples), status)
}

/// Round trips through the real motion daemon, with `extra_subscribers` more subscribers
/// (one `ipc-echo sink` process) draining the sensor service. Also says what state motion
/// was left in (its own status).
pub fn motion_round_trips(opts: &Options, count: usize, extra_subscribers: usize) -> (Percentiles, String) {
    // The bench pauses between phases; a long sensor timeout keeps motion out of error-stop.
    let mut cell = Cell::new("[motion]\nsensor_timeout_periods = 1000\n");
    cell.spawn_daemon("motion");
    if extra_subscribers > 0 {
        let prefix = cell.prefix.clone();
        cell.spawn_binary("ipc-echo", &["sink", &prefix, &extra_subscribers.to_string()]);
    }
    let (p, status) = plant_round_trips(opts, &cell, 1 + extra_subscribers, count, false);
    let state = match status {
        Some(m) => format!(
            "motion's last status: {}, last fault: {}, SCHED_FIFO: {}, {} periods, {} missed",
            AxisState::from_code(m.state).map_or("?", AxisState::describe),
            Reason::from_code(m.last_reason).map_or("?", Reason::describe),
            if m.realtime != 0 { "yes" } else { "no" },
            m.periods,
            m.missed_periods,
        ),
        None => "motion published no status".into(),
    };
    (p, state)
}

/// The same exchange with `ipc-echo cell` in motion's place; `spin`: both sides busy-poll
/// under normal scheduling (two spinning FIFO threads would starve this 2-core machine).
fn bare_cell_round_trips(opts: &Options, count: usize, spin: bool) -> Percentiles {
    let mut cell = Cell::new("");
    let prefix = cell.prefix.clone();
    let priority = if spin { 0 } else { opts.priority(80) }.to_string();
    cell.spawn_binary("ipc-echo", &["cell", &prefix, &priority, if spin { "spin" } else { "wait" }]);
    plant_round_trips(opts, &cell, 1, count, spin).0
}

/// A bare iceoryx2 ping-pong of `N` bytes each way (`ipc-echo bytes`).
pub fn bytes_round_trips<const N: usize>(
    opts: &Options,
    count: usize,
    period_ns: Option<u64>,
) -> Percentiles {
    let mut cell = Cell::new("");
    let prefix = cell.prefix.clone();
    cell.spawn_binary("ipc-echo", &["bytes", &prefix, &N.to_string(), &opts.priority(80).to_string()]);
    let mut samples = on_own_thread(|| {
        let node = services::create_node(&prefix, "bench-ping")?;
        let endpoint = Endpoint::<[u8; N], [u8; N]>::bytes(&node, &prefix, true)?;
        real_time(opts.priority(70));
        iceoryx2_round_trips(&endpoint, count, period_ns, pingpong::bytes_ping::<N>, |b| {
            pingpong::bytes_sequence(b)
        })
    });
    percentiles(&mut samples)
}

/// A Unix-domain-socket ping-pong (`ipc-echo uds`): `request` bytes out, `response` back,
/// blocking write and read (`spin`: non-blocking, busy-polled, normal scheduling).
pub fn uds_round_trips(
    opts: &Options,
    (request, response): (usize, usize),
    count: usize,
    period_ns: Option<u64>,
    spin: bool,
) -> Percentiles {
    let mut cell = Cell::new("");
    let path = cell.dir().join("echo.sock");
    let listener = UnixListener::bind(&path).expect("bind the bench's socket");
    listener.set_nonblocking(true).unwrap();
    let path = path.to_string_lossy().into_owned();
    let priority = if spin { 0 } else { opts.priority(80) };
    let args = [request.to_string(), response.to_string(), priority.to_string()];
    let mode = if spin { "spin" } else { "wait" };
    cell.spawn_binary("ipc-echo", &["uds", &path, &args[0], &args[1], &args[2], mode]);
    let deadline = Instant::now() + Duration::from_secs(10);
    let stream = loop {
        match listener.accept() {
            Ok((s, _)) => break s,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock && Instant::now() < deadline => {
                std::thread::sleep(Duration::from_millis(2))
            }
            Err(e) => panic!("ipc-echo did not connect: {e}"),
        }
    };
    stream.set_nonblocking(spin).unwrap();
    let mut samples = on_own_thread(move || {
        let mut stream: UnixStream = stream;
        real_time(if spin { 0 } else { opts.priority(70) });
        let mut out = vec![0u8; request];
        let mut inbox = vec![0u8; response];
        time_round_trips(count, period_ns, |seq| {
            out[..8].copy_from_slice(&seq.to_le_bytes());
            pingpong::write_full(&mut stream, &out)?;
            pingpong::read_full(&mut stream, &mut inbox)?;
            if pingpong::bytes_sequence(&inbox) != seq {
                return Err(format!("answer to {} instead of {seq}", pingpong::bytes_sequence(&inbox)).into());
            }
            Ok(())
        })
    });
    percentiles(&mut samples)
}

pub fn run(opts: &Options, report: &mut Report) {
    let count = opts.pick(100_000, 10_000);
    let (request, response) = (size_of::<SensorSample>(), size_of::<DriveCommand>());
    report.section(
        "1. IPC round trip",
        &format!(
            "Sensor sample ({request} B) out, drive command ({response} B) back; {count} round trips each \
             (after {} for warm-up), back to back, timed from before the send to after the matching answer \
             is received. **ours**: the real `motion` daemon answers; this bench plays the plant with the \
             cell's service definitions (`services::SENSOR` + `SENSOR_WAKEUP` out, `DRIVE_WAKEUP` + \
             `DRIVE` back) and plausible samples (the plant's first sample — slide at home, at rest — with \
             consecutive sequence and plant time). **bare iceoryx2**: the same services, payload types and \
             blocking event wait, answered by `ipc-echo cell` without any servo logic. **UDS**: a \
             `UnixStream` of the same byte sizes, blocking write/read, `ipc-echo uds`. Peers run in a \
             process of their own at SCHED_FIFO 80 and the bench's thread at 70 where FIFO is available. \
             Times in µs.",
            (count / 10).max(100)
        ),
    );
    let (ours, state) = motion_round_trips(opts, count, 0);
    let bare = bare_cell_round_trips(opts, count, false);
    let uds = uds_round_trips(opts, (request, response), count, None, false);
    let bare_spin = bare_cell_round_trips(opts, count, true);
    let uds_spin = uds_round_trips(opts, (request, response), count, None, true);
    let rows: Vec<Vec<String>> = [
        ("ours (real motion)", &ours, &bare),
        ("bare iceoryx2", &bare, &bare),
        ("Unix-domain socket", &uds, &bare),
        ("bare iceoryx2, busy-polling both sides", &bare_spin, &bare_spin),
        ("Unix-domain socket, busy-polling both sides", &uds_spin, &bare_spin),
    ]
    .iter()
    .map(|(name, p, base)| vec![name.to_string(), quartet(p), ratios(p, base)])
    .collect();
    report.table(
        &[
            "path",
            "p50 / p99 / p99.9 / max (µs)",
            "÷ bare iceoryx2 of the same kind (p50 / p99 / p99.9 / max)",
        ],
        &rows,
    );
    let p50 = |a: &Percentiles, b: &Percentiles| a.p50_ns as f64 / b.p50_ns.max(1) as f64;
    report.say(&format!(
        "At p50: ours ÷ bare iceoryx2 {:.2}; UDS ÷ ours {:.2}; busy-polling UDS ÷ iceoryx2 {:.2}. \
         The blocking rows are dominated by the two scheduler wake-ups of each round trip, which every \
         transport pays (iceoryx2's `ipc` event signals its listener over a Unix datagram socket); the \
         busy-polling rows (normal scheduling, no notification, no wake-up) show the transports' own \
         cost. {state}.\n",
        p50(&ours, &bare),
        p50(&uds, &ours),
        p50(&uds_spin, &bare_spin),
    ));
}
