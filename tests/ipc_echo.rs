//! The `cell` bench's peer process (see `tests/benches/cell/`): answers pings, or only
//! subscribes, so every exchange the bench measures crosses a process boundary.
//!
//! ```text
//! ipc-echo cell  PREFIX PRIORITY [spin]               SensorSample -> DriveCommand on the cell's services
//! ipc-echo bytes PREFIX SIZE PRIORITY                 [u8; SIZE] echoed on services of its own
//! ipc-echo uds   PATH REQUEST RESPONSE PRIORITY [spin] the same over a Unix-domain socket
//! ipc-echo sink  PREFIX COUNT                         COUNT subscribers that drop sensor samples
//! ```
//! PRIORITY > 0 puts the answering thread under SCHED_FIFO (as motion's servo thread);
//! `spin` busy-polls instead of waiting (the bench's side must do the same).

use cell_runtime::realtime;
use cell_shared::messages::{DriveCommand, DRIVE_ENABLED};
use cell_shared::services;
use cell_tests::pingpong::{self, Endpoint, Error};

fn arg<T: std::str::FromStr>(args: &[String], i: usize, what: &str) -> T {
    args.get(i).and_then(|a| a.parse().ok()).unwrap_or_else(|| {
        eprintln!("ipc-echo: argument {i} ({what}) missing or invalid; see tests/ipc_echo.rs");
        std::process::exit(2)
    })
}

fn spin(args: &[String], i: usize) -> bool {
    args.get(i).is_some_and(|a| a == "spin")
}

fn real_time(priority: u32) {
    if priority > 0 {
        let rt = realtime::apply(priority, -1);
        if !rt.fifo {
            eprintln!("ipc-echo: {:?}", rt.missing);
        }
    }
}

fn echo_bytes<const N: usize>(prefix: &str, priority: u32) -> Result<(), Error> {
    let node = services::create_node(prefix, "ipc-echo")?;
    let endpoint = Endpoint::<[u8; N], [u8; N]>::bytes(&node, prefix, false)?;
    real_time(priority);
    endpoint.echo(|ping| *ping)
}

fn main() -> Result<(), Error> {
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    let args: Vec<String> = std::env::args().collect();
    let mode: String = arg(&args, 1, "mode");
    match mode.as_str() {
        "cell" => {
            let prefix: String = arg(&args, 2, "prefix");
            let node = services::create_node(&prefix, "ipc-echo")?;
            let endpoint = Endpoint::motion(&node, &prefix)?.spinning(spin(&args, 4));
            real_time(arg(&args, 3, "priority"));
            endpoint.echo(|sample| DriveCommand {
                answers_sequence: sample.sequence,
                flags: DRIVE_ENABLED,
                ..Default::default()
            })
        }
        "bytes" => {
            let prefix: String = arg(&args, 2, "prefix");
            let size: usize = arg(&args, 3, "size");
            let priority = arg(&args, 4, "priority");
            match size {
                64 => echo_bytes::<64>(&prefix, priority),
                256 => echo_bytes::<256>(&prefix, priority),
                1024 => echo_bytes::<1024>(&prefix, priority),
                4096 => echo_bytes::<4096>(&prefix, priority),
                _ => Err(format!("size {size} is not one of {:?}", pingpong::PAYLOAD_SIZES).into()),
            }
        }
        "uds" => {
            let path: String = arg(&args, 2, "socket path");
            real_time(arg(&args, 5, "priority"));
            let (request, response) = (arg(&args, 3, "request bytes"), arg(&args, 4, "response bytes"));
            pingpong::uds_echo(path.as_ref(), request, response, spin(&args, 6))
        }
        "sink" => pingpong::drain_sensor(&arg::<String>(&args, 2, "prefix"), arg(&args, 3, "count")),
        other => Err(format!("unknown mode '{other}' (cell, bytes, uds, sink)").into()),
    }
}
