//! `experiment`: the paper's comparisons and Monte Carlo runs on the in-process cell. The
//! operator runs it as `supervisor experiment`; see `supervisor experiment --help`.

use cell_runtime::process;
use cell_shared::exit;
use clap::Parser;

fn main() {
    let cli = match cell_experiments::cli::Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { exit::USAGE } else { exit::OK };
            let _ = e.print();
            std::process::exit(code);
        }
    };
    process::restrict_to_owner();
    process::init_logging();
    process::install_termination_handler();
    supervisor::exit_with(cell_experiments::run(&cli), cli.cell.json);
}
