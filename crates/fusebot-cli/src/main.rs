//! The `fusebot` command: parses arguments, calls the library, and decides the exit code in one
//! place: 0 success, 2 bad input (a file, field or argument at fault, or an output that cannot
//! be written), 1 any other failure.

mod cmd;
mod exit;

use clap::Parser;

fn main() {
    let cli = cmd::Cli::parse();
    let code = match cmd::run(cli) {
        Ok(()) => 0,
        Err(err) => {
            eprintln!("fusebot: error: {err:#}");
            exit::code_for(&err)
        }
    };
    std::process::exit(code);
}
