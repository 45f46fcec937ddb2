//! Console log lines in the ROS 2 layout, so that our nodes' stderr reads
//! like an rclcpp node's next to it: `[SEVERITY] [epoch_s.ns] [target]:
//! message` (rcutils' default `RCUTILS_CONSOLE_OUTPUT_FORMAT`, with the
//! Rust module path as the logger name). The severity is coloured when
//! stderr is a terminal.

use std::io::Write;
use std::time::{SystemTime, UNIX_EPOCH};

/// The rcutils name of a `log` level (`DEBUG` for trace too).
#[must_use]
pub fn severity(level: log::Level) -> &'static str {
    match level {
        log::Level::Error => "ERROR",
        log::Level::Warn => "WARN",
        log::Level::Info => "INFO",
        log::Level::Debug | log::Level::Trace => "DEBUG",
    }
}

/// Writes one record as `[SEVERITY] [epoch_s.ns] [target]: message`.
///
/// # Errors
/// The formatter's write error.
pub fn format(buf: &mut env_logger::fmt::Formatter, record: &log::Record<'_>) -> std::io::Result<()> {
    let t = SystemTime::now().duration_since(UNIX_EPOCH).unwrap_or_default();
    let style = buf.default_level_style(record.level());
    writeln!(
        buf,
        "[{style}{}{style:#}] [{}.{:09}] [{}]: {}",
        severity(record.level()),
        t.as_secs(),
        t.subsec_nanos(),
        record.target(),
        record.args()
    )
}

/// The command-line tools' default filter: ours at info, the middleware's
/// chatter at warn (its large discovery datagrams at error, its discovery
/// database off).
pub const TOOL_FILTER: &str =
    "info,rustdds=warn,rustdds::network::udp_sender=error,rustdds::discovery::discovery_db=off,ros2_client=warn";

/// An env_logger builder for a command-line tool: `RUST_LOG` if set, else
/// [`TOOL_FILTER`], in the ROS 2 layout.
#[must_use]
pub fn tool_logger() -> env_logger::Builder {
    let mut b = env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(TOOL_FILTER));
    b.format(format);
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn severities_are_the_rcutils_names() {
        assert_eq!(severity(log::Level::Error), "ERROR");
        assert_eq!(severity(log::Level::Warn), "WARN");
        assert_eq!(severity(log::Level::Info), "INFO");
        assert_eq!(severity(log::Level::Trace), "DEBUG");
    }
}
