//! `basins`: the command-line shell over the library. Each command parses
//! its flags, calls the library, and prints (`commands/`).

mod args;
mod commands;
mod progress;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "basins",
    version,
    about = "Basins of attraction of mechanically stable packings of frictionless disks",
    long_about = "Frictionless disks in the unit box are compressed from packing fraction 0 \
with damped Newtonian relaxations until they jam (docs/model.md's packing finder). Which \
mechanically stable (MS) packing they reach depends on where they start: the set of starts \
that reach a packing is its basin of attraction. `basins map` paints a 2-D slice of the \
basins (all disks fixed but one, Fig. 2 of Ashwin et al.), `basins census` samples uniform \
random starts (Method 2) and counts distinct packings and microstates."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Paint a microstate basin map: one pixel per start of the free disk.
    Map(commands::map::MapArgs),
    /// Measure a slice's basin boundaries: boundary fraction, basin entropy S_b and
    /// boundary basin entropy S_bb, the uncertainty exponent alpha; one damping or a sweep.
    Measure(commands::measure::MeasureArgs),
    /// Compare two maps of one slice without labels: which pixels changed, split into
    /// protocol dependence (both determined) and round-off (either undetermined).
    Diff(commands::diff::DiffArgs),
    /// Count distinct packings and microstates reached from uniform random starts (Method 2),
    /// with probabilities, basin profiles S_n(l), f_n(l) and Gamma fits.
    Census(commands::census::CensusArgs),
    /// Merge the records files of census shards (or resumed parts) into one report.
    Merge(commands::census::MergeArgs),
    /// Packing catalogues: `basins catalogue merge A.json B.json --out joined.json`
    /// joins catalogues of one system, numbers kept.
    Catalogue(commands::catalogue::CatalogueArgs),
    /// Method 1: f_n(l) on hyperspherical shells around a packing of a catalogue,
    /// its core size l_c and core volume V_c.
    Profile(commands::profile::ProfileArgs),
    /// The neighbour search: Method 1 shells just beyond each packing's core,
    /// which land in the basins next to it, repeated from every new packing
    /// until a round finds none.
    Neighbours(commands::neighbours::NeighboursArgs),
    /// How many packings exist: every richness estimator on a census, each checked on
    /// synthetic populations shaped like measured censuses, and the accumulation curve.
    Richness(commands::richness::RichnessArgs),
    /// Draw the paper's figures from census and Method 1 results (PNG).
    Figure(commands::figures::FigureArgs),
    /// Draw the distinct packings of a census, most probable first (PNG).
    Gallery(commands::figures::GalleryArgs),
    /// Run one census per damping b_tilde (the paper's Fig. 5 series).
    Sweep(commands::census::SweepArgs),
    /// Protocol dependence: a scene's map (or a census) at every value of one protocol
    /// field under one catalogue, with basin fractions, tipping matrices and a movie.
    #[command(name = "continue")]
    Continue(commands::continuation::ContinueArgs),
    /// Open the interactive explorer: the basin slice refining live in a window
    /// (drag partners, change damping and protocol, inspect and replay pixels).
    Explore(commands::explore::ExploreArgs),
    /// Measure the CPU engine's throughput (trajectories/s, MD steps/s) on a scene's slice.
    Bench(commands::bench::BenchArgs),
    /// The protocol's fields (range, defaults, effect) and the presets, and the
    /// protocol that a preset and field flags make: what the other commands run.
    Protocol(commands::protocol::ProtocolCmdArgs),
    /// What accuracy costs in time: the reference and a grid of cheaper settings on
    /// the same starts (a scene's slice or census starts), as a table and a Pareto plot.
    Accuracy(commands::accuracy::AccuracyArgs),
}

/// The Vulkan loader prints an alarming (and harmless) "XDG_RUNTIME_DIR is
/// invalid" on headless machines; give it a private folder when none is set.
fn quiet_vulkan_loader() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return;
    }
    let dir = std::env::temp_dir().join("basins-runtime");
    if std::fs::create_dir_all(&dir).is_ok() {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        // SAFETY: called first thing in main, before any thread exists.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
    }
}

fn main() {
    quiet_vulkan_loader();
    let cli = Cli::parse();
    use commands::*;
    let result = match cli.command {
        Command::Map(a) => map::run_map(a),
        Command::Measure(a) => measure::run_measure(a),
        Command::Diff(a) => diff::run_diff(a),
        Command::Census(a) => census::run_census(a),
        Command::Merge(a) => census::run_merge(a),
        Command::Catalogue(a) => catalogue::run_catalogue(a),
        Command::Profile(a) => profile::run_profile(a),
        Command::Neighbours(a) => neighbours::run_neighbours(a),
        Command::Richness(a) => richness::run_richness(a),
        Command::Figure(a) => figures::run_figure(a),
        Command::Gallery(a) => figures::run_gallery(a),
        Command::Sweep(a) => census::run_sweep(a),
        Command::Continue(a) => continuation::run_continue(a),
        Command::Bench(a) => bench::run_bench(a),
        Command::Explore(a) => explore::run_explore(a),
        Command::Accuracy(a) => accuracy::run_accuracy(a),
        Command::Protocol(a) => protocol::run_protocol(a),
    };
    if let Err(e) = result {
        if matches!(
            e.downcast_ref::<basins::BasinsError>(),
            Some(basins::BasinsError::Interrupted)
        ) {
            std::process::exit(progress::interrupted_status());
        }
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}
