//! `photonfarm`: one binary for every role (render locally, coordinator, worker, client).

mod cpu_check;
mod credentials;
mod export_cmd;
mod farm_cmd;
mod output_paths;
mod render_cmd;
mod scene_edits;
mod sweep_cmd;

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
    /// Serve tiles to a coordinator.
    Worker(farm_cmd::WorkerArgs),
    /// Run the job queue and schedule tiles on workers.
    Coordinator(farm_cmd::CoordinatorArgs),
    /// Queue a scene on the coordinator; prints the job id.
    Submit(Box<farm_cmd::SubmitArgs>),
    /// Show one job or all jobs.
    Status(farm_cmd::StatusArgs),
    /// Follow a job's progress until it ends.
    Watch(farm_cmd::JobArgs),
    /// Cancel a queued or running job.
    Cancel(farm_cmd::JobArgs),
    /// Change a job's priority (admin): a queued job moves in the queue.
    Priority(farm_cmd::PriorityArgs),
    /// Download a job's image (a running progressive job's: after its last iteration).
    Fetch(farm_cmd::FetchArgs),
    /// List the coordinator's workers: address, state, cores, tiles done, failures.
    Workers(farm_cmd::WorkersArgs),
    /// Render a grid of settings and measure error against a reference and time per phase.
    Sweep(Box<sweep_cmd::SweepArgs>),
    /// Write the built scene in world space as JSON (triangles, spheres, materials, lights).
    Export(export_cmd::ExportArgs),
    /// Compare two EXR images: RMSE, relative MSE and mean bias per channel.
    Compare {
        image: std::path::PathBuf,
        reference: std::path::PathBuf,
    },
}

fn main() -> ExitCode {
    // Before anything that could run an instruction this CPU lacks.
    if let Some(why) = cpu_check::check() {
        eprintln!("error: {why}");
        return ExitCode::FAILURE;
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render_cmd::run(*args),
        Command::Worker(a) => farm_cmd::worker(a),
        Command::Coordinator(a) => farm_cmd::coordinator(a),
        Command::Submit(a) => farm_cmd::submit(*a),
        Command::Status(a) => farm_cmd::status(a),
        Command::Watch(a) => farm_cmd::watch(a),
        Command::Cancel(a) => farm_cmd::cancel(a),
        Command::Priority(a) => farm_cmd::priority(a),
        Command::Fetch(a) => farm_cmd::fetch(a),
        Command::Workers(a) => farm_cmd::workers(a),
        Command::Sweep(a) => sweep_cmd::run(*a),
        Command::Export(a) => export_cmd::run(a),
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
