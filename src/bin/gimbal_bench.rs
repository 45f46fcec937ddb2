//! `gimbal_bench`: gimbal_fsmc's performance figures in one run, each
//! against its target (docs/performance.md). Usage: `gimbal_bench --help`;
//! the phases are in `gimbal_tools::bench`.

use std::process::ExitCode;

fn main() -> ExitCode {
    gimbal_tools::bench::main(std::env::args_os())
}
