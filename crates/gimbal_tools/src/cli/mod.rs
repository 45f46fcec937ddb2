//! The command lines of the tools; each binary's `main` calls one of these.

pub mod experiment;
pub mod tune;
