//! `piston`: command-line front end of the piston skirt tribodynamics model.

use clap::{Parser, Subcommand};
use piston_lubrication::cli;

#[derive(Debug, Parser)]
#[command(name = "piston", version, about = "Piston skirt tribodynamics model")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Solve one skirt film state and print its forces as JSON.
    Film(cli::film::FilmArgs),
    /// Run an engine to a periodic cycle; write cycle.csv, summary.json and plots.
    Simulate(cli::simulate::SimulateArgs),
    /// Design study over a parameter grid, in parallel; writes sweep.csv and plots.
    Sweep(cli::sweep::SweepArgs),
    /// Write the gas-force trace (synthetic or from a CSV) as a table.
    Gas(cli::gas::GasTraceArgs),
    /// Write the FMI Cross-Check artifacts of the packaged FMU (reference from the library).
    CrossCheck(cli::cross_check::CrossCheckArgs),
    /// Compute the skirt's radial compliance matrix with CalculiX (writes .mtx + node CSV).
    Compliance(cli::compliance::ComplianceArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Film(args) => cli::film::run(args),
        Command::Simulate(args) => cli::simulate::run(args),
        Command::Sweep(args) => cli::sweep::run(args),
        Command::Gas(args) => cli::gas::run(args),
        Command::CrossCheck(args) => cli::cross_check::run(args),
        Command::Compliance(args) => cli::compliance::run(args),
    };
    if let Err(message) = result {
        eprintln!("error: {message}");
        std::process::exit(2);
    }
}
