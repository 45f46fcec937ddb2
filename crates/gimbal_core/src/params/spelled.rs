//! Enums spelled as parameter strings: [`spelled_enum!`](crate::spelled_enum),
//! [`choice_slot!`](crate::choice_slot) and the error of a spelling that names none
//! of the values, [`UnknownVariant`].

#[allow(unused_imports)]
use crate::prelude::*;

/// Implements [`Slot`](crate::params::Slot) for an enum spelled by `as_str()` and parsed by
/// `FromStr<Err = UnknownVariant>` (the error lists the valid spellings).
#[macro_export]
macro_rules! choice_slot {
    ($($t:ty),+ $(,)?) => {$(
        impl $crate::params::Slot for $t {
            fn get(&self) -> $crate::params::ParamValue {
                $crate::params::ParamValue::String(self.as_str().into())
            }
            fn set(&mut self, name: &str, v: &$crate::params::ParamValue) -> Result<(), $crate::params::ParamError> {
                let s = $crate::params::as_string(name, v)?;
                *self = s.parse().map_err(|e: $crate::params::UnknownVariant| {
                    $crate::params::ParamError::invalid(name, &s, $crate::alloc::string::ToString::to_string(&e))
                })?;
                Ok(())
            }
        }
    )+};
}

/// Declares an enum whose values are spelled as parameter strings: the
/// enum, `as_str()`, `Display`, `FromStr` (the error names the kind and
/// lists the valid spellings) and its [`Slot`](crate::params::Slot), from one list.
///
/// ```
/// gimbal_core::spelled_enum! {
///     /// A mode.
///     #[derive(Debug, Clone, Copy, PartialEq, Eq)]
///     pub enum Mode("mode") {
///         /// Fast.
///         Fast => "fast",
///         /// Slow.
///         Slow => "slow",
///     }
/// }
/// assert_eq!("slow".parse::<Mode>(), Ok(Mode::Slow));
/// assert_eq!(Mode::Fast.to_string(), "fast");
/// assert_eq!("x".parse::<Mode>().unwrap_err().to_string(), "unknown mode 'x' (valid: fast, slow)");
/// ```
#[macro_export]
macro_rules! spelled_enum {
    (
        $(#[$m:meta])*
        $vis:vis enum $name:ident ($what:literal) {
            $($(#[$vm:meta])* $v:ident => $s:literal),+ $(,)?
        }
    ) => {
        $(#[$m])*
        $vis enum $name {
            $($(#[$vm])* $v),+
        }

        impl $name {
            /// The parameter spelling.
            #[must_use]
            pub fn as_str(self) -> &'static str {
                match self {
                    $(Self::$v => $s),+
                }
            }
        }

        impl $name {
            /// Every spelling, in declaration order.
            pub const SPELLINGS: &'static [&'static str] = &[$($s),+];
        }

        impl ::core::fmt::Display for $name {
            fn fmt(&self, f: &mut ::core::fmt::Formatter<'_>) -> ::core::fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl ::core::str::FromStr for $name {
            type Err = $crate::params::UnknownVariant;
            fn from_str(s: &str) -> ::core::result::Result<Self, Self::Err> {
                match s {
                    $($s => Ok(Self::$v),)+
                    other => Err($crate::params::UnknownVariant::new($what, other, Self::SPELLINGS)),
                }
            }
        }

        $crate::choice_slot!($name);
    };
}

/// A string that names none of an enum's values: what was given and what
/// would have been valid (the `FromStr` error of every [`spelled_enum!`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown {kind} '{given}' (valid: {})", valid.join(", "))]
pub struct UnknownVariant {
    /// What was being parsed (`"controller"`, `"yaw mode"`).
    pub kind: &'static str,
    /// The string given.
    pub given: String,
    /// The valid spellings.
    pub valid: &'static [&'static str],
}

impl UnknownVariant {
    /// `given` is not one of `valid` for a `kind`.
    #[must_use]
    pub fn new(kind: &'static str, given: &str, valid: &'static [&'static str]) -> Self {
        Self { kind, given: given.to_owned(), valid }
    }
}
