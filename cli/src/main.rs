//! The `ashade` command line: parses arguments, calls the library, prints one line.
//!
//! Exit codes: 0 success; 2 bad usage or bad input (a file, a value); 1 a device or system
//! failure.

#![deny(unsafe_code)]
#![warn(clippy::unwrap_used)]

mod cli;

use std::process::ExitCode;

use clap::Parser as _;
use cli::args::{Cli, Command};

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            // --help and --version: clap's own text, exit 0.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            // Bad usage: one line, exit 2 (clap's hint about --help is left out).
            let text = e.render().to_string();
            let first = text.lines().next().unwrap_or("bad usage").trim_start_matches("error: ");
            eprintln!("ashade: error: {first} (see ashade --help)");
            return ExitCode::from(2);
        }
    };
    // Test builds only: ASHADE_FAULT=vk-call:K makes the K-th fallible Vulkan call fail.
    #[cfg(feature = "fault-injection")]
    ashade::vk::faults::arm_from_env();
    let result = match &cli.command {
        Command::Render(a) => cli::render::render(a).map(|()| 0),
        Command::Devices(a) => cli::render::devices(a).map(|()| 0),
        Command::Compare(a) => cli::compare::compare(a),
        Command::Bench(a) => cli::bench::bench(a).map(|()| 0),
        Command::Conform(a) => cli::conform::conform(a),
        Command::Batch(a) => cli::batch::batch(a),
    };
    #[cfg(feature = "fault-injection")]
    ashade::vk::faults::report_to_env_file();
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("ashade: error: {e:#}");
            let code = match e.downcast_ref::<ashade::Error>() {
                Some(ashade::Error::Interrupted(_)) => 130,
                Some(err) if err.is_input() => 2,
                _ => 1,
            };
            ExitCode::from(code)
        }
    }
}
