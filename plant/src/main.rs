//! `crane-plant`: the tower crane HIL plant: offline simulation, parameters, motor
//! identification and the iceoryx2 server.

mod cli;

use clap::Parser;

fn main() -> std::process::ExitCode {
    crane_plant::rt::default_sigpipe();
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("crane-plant: error: {}", error_chain(&e));
            std::process::ExitCode::from(cli::exit_status(&e))
        }
    }
}

/// The error and its causes on one line, skipping causes the message already quotes.
fn error_chain(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        let text = text.trim();
        if !out.contains(text) {
            if !out.is_empty() {
                out.push_str(": ");
            }
            out.push_str(text);
        }
    }
    out.replace('\n', " ")
}
