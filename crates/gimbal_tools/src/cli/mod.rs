//! The command lines of the tools; each binary's `main` calls one of these.

pub mod experiment;
pub mod policy;
pub mod tune;

use clap::builder::{PossibleValuesParser, TypedValueParser};

/// A clap value parser for a library enum spelled by `spelled_enum!`: the
/// possible values are its `SPELLINGS` in command-line case (`_` written
/// `-`, as `imu-orientation` for `imu_orientation`), listed in `--help` and
/// named by clap's error on a bad value; the chosen one is parsed by the
/// enum's own `FromStr`.
pub(crate) fn spelled<T>(spellings: &'static [&'static str]) -> impl TypedValueParser<Value = T>
where
    T: std::str::FromStr + Clone + Send + Sync + 'static,
    T::Err: std::error::Error + Send + Sync + 'static,
{
    let flags: Vec<&'static str> = spellings.iter().map(|s| flag_case(s)).collect();
    PossibleValuesParser::new(flags.clone()).try_map(move |given: String| {
        let spelling = flags.iter().position(|f| *f == given).map_or(given.as_str(), |i| spellings[i]);
        spelling.parse::<T>()
    })
}

/// `spelling` with `_` written `-` (the spelling itself when it has none; a
/// changed one lives for the process, as clap's possible values need).
fn flag_case(spelling: &'static str) -> &'static str {
    if spelling.contains('_') { Box::leak(spelling.replace('_', "-").into_boxed_str()) } else { spelling }
}
