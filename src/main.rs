//! The `myograsp` binary: parses the command line and hands over to the library.

use clap::Parser;

fn main() {
    let cli = myograsp::cli::Cli::parse();
    if let Err(e) = myograsp::cli::run(cli) {
        eprintln!("error: {e}");
        std::process::exit(e.exit_code());
    }
}
