//! `experiment`: the paper's comparisons and Monte Carlo runs on the in-process cell. The
//! operator runs it as `supervisor experiment`; see `supervisor experiment --help`.

fn main() {
    let cli: cell_experiments::cli::Cli = cell_client::start_cli();
    cell_client::exit_with(cell_experiments::run(&cli), cli.cell.json);
}
