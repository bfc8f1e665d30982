//! `photonfarm`: one binary for every role (render locally, coordinator, worker, client).

mod render_cmd;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "photonfarm",
    version,
    about = "Distributed photon-mapping renderer"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene file on this machine to EXR (and optionally PNG).
    Render(Box<render_cmd::RenderArgs>),
    /// Compare two EXR images: RMSE, relative MSE and mean bias per channel.
    Compare {
        image: std::path::PathBuf,
        reference: std::path::PathBuf,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render_cmd::run(*args),
        Command::Compare { image, reference } => render_cmd::compare(&image, &reference),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
