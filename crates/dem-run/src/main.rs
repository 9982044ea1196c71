//! `dem-run`: JSON cases of the Damaging Beam Model in, results out.
//! See `dem-run --help` and `docs/cases.md`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use dem_run::app;

/// Damaging Beam Model: discrete elements for quasi-brittle fracture.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a case: prepare (or load) the specimen, step the loading path, write the results.
    Run {
        /// The case file (JSON).
        case: PathBuf,
        /// Output directory (created).
        #[arg(long)]
        out: PathBuf,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
    },
    /// Validate a case without running it (exit 0, or 2 with every error).
    Check {
        /// The case file (JSON).
        case: PathBuf,
    },
    /// Prepare the specimen of a case and write its files.
    Prepare {
        /// The case file (JSON).
        case: PathBuf,
        /// Output directory (created).
        #[arg(long)]
        out: PathBuf,
    },
    /// Print the JSON Schema of the case format.
    Schema,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(n) = cli.threads
        && let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
    {
        eprintln!("error: --threads {n}: {e}");
        return ExitCode::from(app::EXIT_INVALID);
    }
    let code = match cli.command {
        Command::Run { case, out, quiet } => app::run(&app::RunOptions { case, out, quiet }),
        Command::Check { case } => app::check(&case),
        Command::Prepare { case, out } => app::prepare(&case, &out),
        Command::Schema => app::schema(),
    };
    ExitCode::from(code)
}
