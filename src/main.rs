//! The `fne` binary: the command line over the `fne` library ([`cli`]).

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
