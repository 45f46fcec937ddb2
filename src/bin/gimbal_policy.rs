//! The `gimbal_policy` command: see [`gimbal_tools::cli::policy`].

fn main() -> std::process::ExitCode {
    gimbal_tools::cli::policy::main()
}
