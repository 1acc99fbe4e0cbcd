//! The `lidarstereo` command-line tool; everything lives in [`lidarstereo::cli`].

fn main() -> std::process::ExitCode {
    lidarstereo::cli::main()
}
