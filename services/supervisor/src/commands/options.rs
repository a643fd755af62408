//! The configuration a command runs with: `--config`, `--set` and the subcommand's own
//! options, passed on as overrides.

use cell_shared::config::{CellConfig, ConfigError};
use cell_shared::exit;

use crate::cli::{CellArgs, CycleArgs};
use crate::{CliError, CliResult};

pub(super) fn usage(e: ConfigError) -> CliError {
    CliError::new(exit::USAGE, e.to_string())
}

/// A command-line option passed on as a configuration override. A value the configuration
/// refuses is reported under the option's name, with the key's allowed range.
pub struct OptionOverride {
    flag: &'static str,
    shown: String,
    key: &'static str,
    set: String,
}

impl OptionOverride {
    /// `flag shown` on the command line becomes `key=value`.
    pub fn new(flag: &'static str, shown: impl ToString, key: &'static str, value: impl ToString) -> Self {
        Self { flag, shown: shown.to_string(), key, set: format!("{key}={}", value.to_string()) }
    }
}

/// The configuration from `--config`, `--set` and any subcommand options (as overrides).
pub fn load_config(cell: &CellArgs, options: &[OptionOverride]) -> CliResult<CellConfig> {
    let mut overrides = cell.overrides.clone();
    overrides.extend(options.iter().map(|o| o.set.clone()));
    CellConfig::load(cell.config.as_deref(), &overrides).map_err(|e| option_error(e, options))
}

fn option_error(e: ConfigError, options: &[OptionOverride]) -> CliError {
    if let ConfigError::OutOfRange { key, value, allowed } = &e {
        if let Some(o) = options.iter().find(|o| o.key == *key) {
            return CliError::new(
                exit::USAGE,
                format!("{} {} is not allowed: as {key} = {value} it must be {allowed}", o.flag, o.shown),
            );
        }
    }
    usage(e)
}

pub(super) fn lockstep_if(fast: bool) -> Vec<OptionOverride> {
    if fast {
        vec![OptionOverride::new("--fast", "", "cell.clock", "lockstep")]
    } else {
        vec![]
    }
}

pub(super) fn cycle_overrides(c: &CycleArgs) -> Vec<OptionOverride> {
    let mut v = Vec::new();
    if let Some(s) = c.strategy {
        let name = s.describe();
        v.push(OptionOverride::new("--strategy", name, "planner.strategy", name));
    }
    if let Some(t) = c.tolerance_um {
        v.push(OptionOverride::new("--tolerance-um", t, "planner.tolerance_um", format!("{t:e}")));
    }
    if let Some(n) = c.max_strikes {
        v.push(OptionOverride::new("--max-strikes", n, "planner.max_strikes", n));
    }
    if let Some(mm) = c.velocity_mm_per_min {
        let m_per_s = format!("{:e}", mm / 60_000.0);
        v.push(OptionOverride::new(
            "--velocity-mm-per-min",
            mm,
            "planner.constant_velocity_m_per_s",
            m_per_s,
        ));
    }
    v
}
