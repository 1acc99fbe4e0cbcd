//! The `lidarstereo` command-line tool: a thin shell over the library (flags, printing,
//! progress); everything it runs lives in the `lidarstereo` crate.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
