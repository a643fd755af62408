//! Command line of `supervisor`. Exit codes: 0 success (part centred), 1 cycle failed,
//! 2 bad usage or value, 3 cell not running, 4 busy, 5 timeout, 6 internal error,
//! 7 motion in error-stop (run `supervisor reset`).

use std::path::PathBuf;

use cell_shared::messages::Strategy;
use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Args, Parser, Subcommand};

#[derive(Parser)]
#[command(
    version,
    about = "Operate the impulsive-actuation positioning cell",
    after_help = "Exit codes: 0 ok (part centred) · 1 cycle failed · 2 bad usage or value · \
                  3 cell not running · 4 busy (cycle running / cell already up) · 5 timeout (a daemon silent) · \
                  6 internal error · 7 motion in error-stop (run `supervisor reset`)"
)]
pub struct Cli {
    #[command(flatten)]
    pub cell: CellArgs,
    #[command(subcommand)]
    pub command: Command,
}

/// Which cell, with which configuration. Accepted by every subcommand.
#[derive(Args, Clone, Default)]
pub struct CellArgs {
    /// Cell configuration file (TOML); see `supervisor config default`.
    #[arg(long, global = true)]
    pub config: Option<PathBuf>,
    /// Override one key, e.g. --set planner.strategy=constant (repeatable).
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE", global = true)]
    pub overrides: Vec<String>,
    /// One JSON object per line instead of text.
    #[arg(long, global = true)]
    pub json: bool,
}

impl CellArgs {
    /// These options as arguments again, for a binary this one hands over to.
    pub fn to_args(&self) -> Vec<std::ffi::OsString> {
        let mut args = Vec::new();
        if let Some(config) = &self.config {
            args.extend(["--config".into(), config.clone().into_os_string()]);
        }
        for set in &self.overrides {
            args.extend(["--set".into(), set.into()]);
        }
        if self.json {
            args.push("--json".into());
        }
        args
    }
}

#[derive(Subcommand)]
pub enum Command {
    /// Bring a simulated cell up, run one positioning cycle, bring it down.
    Run {
        /// Lockstep clock: deterministic and faster than real time.
        #[arg(long)]
        fast: bool,
        #[command(flatten)]
        cycle: CycleArgs,
    },
    /// Start plant-sim, motion and planner as daemons.
    Up {
        /// Leave the daemons running and return once they are ready.
        #[arg(long)]
        detach: bool,
        /// Lockstep clock.
        #[arg(long)]
        fast: bool,
    },
    /// Start a positioning cycle on a running cell (refused with exit 7 while motion is in
    /// error-stop: `supervisor reset` first).
    Start {
        /// Return once the cycle was accepted instead of following it.
        #[arg(long)]
        detach: bool,
        #[command(flatten)]
        cycle: CycleArgs,
    },
    /// Abort the running cycle: the slide comes to a controlled stop.
    Abort,
    /// Leave motion's error-stop.
    Reset,
    /// Simulator only: put a new part down, off-centre (the cell must be idle).
    Place {
        /// Distance of the part's centre from the table axis, in mm (0 up to the slide's reach).
        #[arg(long, allow_negative_numbers = true, value_parser = finite)]
        offset_mm: f64,
        /// Direction of the offset in the table's frame, in degrees.
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = float_in(-360.0, 360.0))]
        angle_deg: f64,
        /// A part of another mass, in kg (the simulated truth; the cell still believes
        /// `part.mass_kg`). Default: the mass of the part it replaces.
        #[arg(long, allow_negative_numbers = true, value_parser = finite)]
        mass_kg: Option<f64>,
        /// A part of another radius, in mm (the truth, as `--mass-kg`).
        #[arg(long, allow_negative_numbers = true, value_parser = finite)]
        radius_mm: Option<f64>,
    },
    /// Show every daemon: alive, state, fault, timing, current cycle. Exits 3 when a daemon
    /// is not running, 5 when one is alive but silent (stopped, stalled), 0 when all report.
    Status,
    /// Live view of the running cell: state changes, measurements, strikes, loop timing.
    Watch {
        /// Stop after this many seconds, at most a year (default: until Ctrl-C).
        #[arg(long, allow_negative_numbers = true, value_parser = float_in(0.0, MAX_WATCH_SECONDS))]
        for_seconds: Option<f64>,
    },
    /// Stop the daemons (motion first brings the slide to rest).
    Down,
    /// Experiments on the in-process lockstep cell, written to a run folder: `paper`,
    /// `montecarlo`, `envelope` (`supervisor experiment --help`). Run by the `experiment`
    /// binary beside this one, which gets the arguments as given.
    #[command(disable_help_flag = true)]
    Experiment {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true, value_name = "ARGS")]
        args: Vec<std::ffi::OsString>,
    },
    /// The run records of past cycles.
    Runs {
        #[command(subcommand)]
        action: RunsAction,
    },
    /// Run a recorded lockstep cycle (`run --fast`) again from its record (configuration,
    /// seed, placement) on new daemons, and compare the two recordings message by message:
    /// exit 0 when identical, 1 naming the first difference. With --set, a changed
    /// configuration on purpose.
    Replay {
        /// The run record's id (see `supervisor runs list`).
        id: String,
    },
    /// Print or check configuration.
    Config {
        #[command(subcommand)]
        action: ConfigAction,
    },
}

#[derive(Subcommand)]
pub enum RunsAction {
    /// One line per run record, newest first.
    List,
    /// A run record's summary.
    Show { id: String },
}

#[derive(Subcommand)]
pub enum ConfigAction {
    /// Print the complete default configuration.
    Default,
    /// Validate a configuration file (with any --set overrides).
    Check { file: PathBuf },
}

#[derive(Args, Clone, Default)]
pub struct CycleArgs {
    /// Strike strategy (default: planner.strategy).
    #[arg(long, value_parser = strategy_parser())]
    pub strategy: Option<Strategy>,
    /// Tolerance on the final offset in micrometres (default: planner.tolerance_m; range:
    /// planner.tolerance_um's).
    #[arg(long, allow_negative_numbers = true, value_parser = finite)]
    pub tolerance_um: Option<f64>,
    /// Strike limit (default: planner.max_strikes).
    #[arg(long, allow_negative_numbers = true)]
    pub max_strikes: Option<u32>,
    /// Strike velocity of the constant strategy in mm/min (default: planner.constant_velocity_m_per_s;
    /// range: that key's).
    #[arg(long, allow_negative_numbers = true, value_parser = finite)]
    pub velocity_mm_per_min: Option<f64>,
}

/// Longest `watch --for-seconds`: one year (leave the option out to watch until Ctrl-C).
pub const MAX_WATCH_SECONDS: f64 = 365.0 * 86_400.0;

/// Value parser of every float option: a finite number (NaN and infinities are refused).
/// Ranges that depend on the configuration are checked once it is loaded, under the
/// option's name (see `commands::load_config`).
pub fn finite(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err("must be a finite number".into()),
        Err(_) => Err("not a number: must be a finite number".into()),
    }
}

/// Value parser of a float option with a fixed range: a finite number in `[min, max]`.
pub fn float_in(min: f64, max: f64) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |text| match finite(text) {
        Ok(v) if (min..=max).contains(&v) => Ok(v),
        _ => Err(format!("must be a finite number in [{min}, {max}]")),
    }
}

/// Value parser of `--strategy`: the contract's strategy names, listed in `--help`.
fn strategy_parser() -> impl TypedValueParser<Value = Strategy> {
    PossibleValuesParser::new(Strategy::NAMES)
        .map(|name| name.parse::<Strategy>().expect("a possible value names a strategy"))
}
