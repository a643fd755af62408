//! The client of a running cell: what the supervisor's CLI, the recorder, the experiments
//! (and any later view of the cell) share to talk to the cell and to read what it left.
//!
//! - [`client`]: the iceoryx2 ports a program uses to talk to a running cell;
//! - [`follow`]: what a client decides while it follows a cycle;
//! - [`output`]: how strikes, cycles and status are printed (human or JSON lines), through
//!   [`stdout`];
//! - [`presence`]: whether a daemon reports, is silent (since when) or is not running;
//! - [`records`]: the runs folder read back, [`retention`] how many records stay, [`run_id`]
//!   the names in it;
//! - [`plot`]: the SVG charts of run records and experiments;
//! - [`request_id`]: the ids that pair a request with its answer.

pub mod client;
pub mod follow;
pub mod output;
pub mod plot;
pub mod presence;
pub mod records;
pub mod request_id;
pub mod retention;
pub mod run_id;
pub mod stdout;

/// A failed command: what to tell the operator, which exit code to return, and the typed
/// error it came from, if one did (iceoryx2's, an I/O error), for a caller that keeps it.
#[derive(Debug)]
pub struct CliError {
    pub code: i32,
    pub message: String,
    pub source: Option<Box<dyn std::error::Error + Send + Sync>>,
}

impl CliError {
    pub fn new(code: i32, message: impl Into<String>) -> Self {
        Self { code, message: message.into(), source: None }
    }
}

impl<E: std::error::Error + Send + Sync + 'static> From<E> for CliError {
    fn from(e: E) -> Self {
        Self { code: cell_shared::exit::INTERNAL, message: e.to_string(), source: Some(Box::new(e)) }
    }
}

pub type CliResult<T = i32> = Result<T, CliError>;

/// Starts a command-line process: parses its arguments (help and version exit 0, bad usage
/// exits 2 with clap's message), then keeps its files owner-only, sets up logging and the
/// termination flag.
pub fn start_cli<P: clap::Parser>() -> P {
    let parsed = P::try_parse().unwrap_or_else(|e| {
        let code = if e.use_stderr() { cell_shared::exit::USAGE } else { cell_shared::exit::OK };
        let _ = e.print();
        std::process::exit(code);
    });
    cell_runtime::process::restrict_to_owner();
    cell_runtime::process::init_logging();
    cell_runtime::process::install_termination_handler();
    parsed
}

/// Ends a command-line process: exit with the command's code, or print its error (as a JSON
/// line too under `--json`) and exit with the error's code.
pub fn exit_with(result: CliResult, json: bool) -> ! {
    match result {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            if json {
                let error = serde_json::json!({"event": "error", "exit_code": e.code, "message": e.message});
                stdout::line(&error.to_string());
            }
            eprintln!("supervisor: {}", e.message);
            std::process::exit(e.code);
        }
    }
}
