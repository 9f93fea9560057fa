//! `crane-plant`: the tower crane HIL plant: offline simulation, parameters, motor
//! identification and the iceoryx2 server.

mod cli;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("crane-plant: error: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}
