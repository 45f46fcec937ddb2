//! The `gimbal_policy` command: the DDS Security documents of an SROS2
//! policy, for `launch_scripts/keystore.sh` (see [`crate::policy`]).
//!
//! - `gimbal_policy enclaves --policy FILE`: the enclave paths, one a line;
//! - `gimbal_policy permissions --policy FILE --enclave PATH --domain N
//!   --not-before T --not-after T`: that enclave's unsigned permissions;
//! - `gimbal_policy governance --domain N`: the unsigned governance.
//!
//! Documents go to stdout; an error names the file, line and value and
//! exits 2 with nothing written.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::policy::{Policy, Validity, governance_xml, permissions_xml};

/// The DDS Security documents of an SROS2 policy (what `ros2 security` makes).
#[derive(Parser, Debug)]
#[command(name = "gimbal_policy", version)]
struct Cli {
    #[command(subcommand)]
    what: What,
}

#[derive(Subcommand, Debug)]
enum What {
    /// The policy's enclave paths, one a line.
    Enclaves {
        /// The SROS2 policy XML.
        #[arg(long)]
        policy: PathBuf,
    },
    /// One enclave's permissions document (unsigned XML).
    Permissions {
        /// The SROS2 policy XML.
        #[arg(long)]
        policy: PathBuf,
        /// The enclave, e.g. /gimbal_controller.
        #[arg(long)]
        enclave: String,
        /// The ROS domain the rules apply to (0..=232).
        #[arg(long, value_parser = clap::value_parser!(u16).range(0..=232))]
        domain: u16,
        /// Start of validity, YYYY-MM-DDTHH:MM:SS UTC (the certificate's notBefore).
        #[arg(long)]
        not_before: String,
        /// End of validity, YYYY-MM-DDTHH:MM:SS UTC (the certificate's notAfter).
        #[arg(long)]
        not_after: String,
    },
    /// The domain's governance document (unsigned XML).
    Governance {
        /// The ROS domain (0..=232).
        #[arg(long, value_parser = clap::value_parser!(u16).range(0..=232))]
        domain: u16,
    },
}

fn load(path: &PathBuf) -> Result<Policy, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    Policy::parse(&text).map_err(|e| format!("{}: {e}", path.display()))
}

fn run(cli: Cli) -> Result<String, String> {
    match cli.what {
        What::Enclaves { policy } => {
            Ok(load(&policy)?.enclaves.iter().map(|e| format!("{}\n", e.path)).collect::<String>())
        }
        What::Permissions { policy, enclave, domain, not_before, not_after } => {
            let p = load(&policy)?;
            let e = p.enclave_at(&enclave).map_err(|e| format!("{}: {e}", policy.display()))?;
            permissions_xml(e, &Validity { domain, not_before, not_after }).map_err(|e| e.to_string())
        }
        What::Governance { domain } => Ok(governance_xml(domain)),
    }
}

/// Runs the command line; exit 0, or 2 with the reason on stderr.
#[must_use]
pub fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(doc) => {
            print!("{doc}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("gimbal_policy: {e}");
            ExitCode::from(2)
        }
    }
}
