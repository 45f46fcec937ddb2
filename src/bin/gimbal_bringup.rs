//! The `gimbal_bringup` command: see [`gimbal_tools::bringup_client::USAGE`].

use std::process::ExitCode;

fn main() -> ExitCode {
    match gimbal_tools::bringup_client::run(std::env::args().skip(1).collect()) {
        Ok(report) => {
            eprint!("{}", report.summary());
            print!("{}", report.params_yaml());
            if report.resolved { ExitCode::SUCCESS } else { ExitCode::from(3) }
        }
        Err(e) => {
            eprintln!("gimbal_bringup: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
