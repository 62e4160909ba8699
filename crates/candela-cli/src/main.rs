//! `candela`: real-number lighting simulation and HDR imaging from the command line.
//!
//! A thin layer over the library crates: each subcommand parses its flags, calls the
//! library, and prints or writes the result.

mod atomic;
mod chart;
mod color;
mod demo;

use clap::{Parser, Subcommand};

/// Candela: lighting simulation and high-dynamic-range imaging in physical units.
#[derive(Debug, Parser)]
#[command(name = "candela", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the main job on embedded data and write its outputs into `out/`.
    Demo(demo::DemoArgs),
    /// Colour science: convert colours, evaluate spectra, colour differences.
    #[command(subcommand)]
    Color(color::ColorCommand),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Demo(args) => demo::run(args),
        Command::Color(cmd) => color::run(cmd),
    };
    if let Err(err) = result {
        eprintln!("candela: error: {err}");
        for cause in err.chain().skip(1) {
            eprintln!("  caused by: {cause}");
        }
        std::process::exit(1);
    }
}
