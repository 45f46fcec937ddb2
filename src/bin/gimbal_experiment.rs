//! The `gimbal_experiment` command: see [`gimbal_tools::cli::experiment`].

fn main() -> std::process::ExitCode {
    gimbal_tools::cli::experiment::main()
}
