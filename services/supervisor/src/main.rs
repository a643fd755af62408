//! `supervisor`: the operator's command line. See `supervisor --help`.

use cell_shared::messages::ControlKind;
use supervisor::cli::{Cli, Command, ConfigAction, RunsAction};
use supervisor::commands;

fn main() {
    let cli: Cli = supervisor::start_cli();
    let cell = &cli.cell;
    let result = match &cli.command {
        Command::Run { fast, cycle } => commands::run(cell, *fast, cycle),
        Command::Up { detach, fast } => commands::up(cell, *detach, *fast),
        Command::Start { detach, cycle } => commands::start(cell, *detach, cycle),
        Command::Abort => commands::control(cell, ControlKind::Abort),
        Command::Reset => commands::control(cell, ControlKind::Reset),
        Command::Place { offset_mm, angle_deg, mass_kg, radius_mm } => {
            commands::place(cell, *offset_mm, *angle_deg, *mass_kg, *radius_mm)
        }
        Command::Status => commands::status(cell),
        Command::Watch { for_seconds } => commands::watch(cell, *for_seconds),
        Command::Down => commands::down(cell),
        Command::Experiment { args } => commands::experiment(cell, args),
        Command::Runs { action: RunsAction::List } => commands::runs_list(cell),
        Command::Runs { action: RunsAction::Show { id } } => commands::runs_show(cell, id),
        Command::Replay { id } => commands::replay(cell, id),
        Command::Config { action: ConfigAction::Default } => commands::config_default(),
        Command::Config { action: ConfigAction::Check { file } } => commands::config_check(cell, file),
    };
    supervisor::exit_with(result, cell.json);
}
