//! What `std`'s prelude gives and `core`'s does not, for the `no_std`
//! build: the `alloc` types and macros, and the float functions through
//! `libm` (with `std` the inherent methods are used, bit for bit as before).

pub(crate) use alloc::borrow::ToOwned;
pub(crate) use alloc::boxed::Box;
pub(crate) use alloc::format;
pub(crate) use alloc::string::{String, ToString};
pub(crate) use alloc::vec;
pub(crate) use alloc::vec::Vec;
#[cfg(not(feature = "std"))]
pub(crate) use num_traits::Float;
