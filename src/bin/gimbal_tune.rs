//! The `gimbal_tune` command: see [`gimbal_tools::cli::tune`].

fn main() -> std::process::ExitCode {
    gimbal_tools::cli::tune::main()
}
