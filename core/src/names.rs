//! Names of the settings enumerations, written once.
//!
//! Each settings enumeration ([`crate::Dashpot`], [`crate::Kernels`],
//! [`crate::SpringMode`], [`crate::Solver`]) has one lower-case name per variant, the
//! one scene files, the command line, the C API's messages and the reports all use:
//! `name()` gives it, [`std::fmt::Display`] prints it, [`std::str::FromStr`] parses
//! it (case-insensitive, `-` read as `_`), and `ALL` / `NAMES` list the variants in
//! order. With the `serde` feature the same names are the serialized form.

/// A name that is no variant of a settings enumeration.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown {what} `{given}` (expected {})", expected.join(", "))]
pub struct UnknownName {
    /// Which setting was being parsed (`"solver"`, `"kernels"`, ...).
    pub what: &'static str,
    /// The text given.
    pub given: String,
    /// The names it accepts.
    pub expected: &'static [&'static str],
}

/// Give `$ty` its names: `ALL`, `NAMES`, `name()`, `Display` and `FromStr`.
macro_rules! settings_names {
    ($ty:ident, $what:literal, [$($variant:ident => $name:literal),+ $(,)?]) => {
        impl $ty {
            /// Every variant, in order.
            pub const ALL: &'static [Self] = &[$(Self::$variant),+];
            /// The variants' names, in the order of [`Self::ALL`].
            pub const NAMES: &'static [&'static str] = &[$($name),+];

            /// The variant's name (see [`crate::names`]).
            #[must_use]
            pub fn name(self) -> &'static str {
                match self {
                    $(Self::$variant => $name),+
                }
            }
        }

        impl ::std::fmt::Display for $ty {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl ::std::str::FromStr for $ty {
            type Err = $crate::names::UnknownName;

            /// A variant from its name, case-insensitive, with `-` read as `_`.
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                let key = s.trim().to_ascii_lowercase().replace('-', "_");
                Self::ALL
                    .iter()
                    .copied()
                    .find(|v| v.name() == key)
                    .ok_or_else(|| $crate::names::UnknownName {
                        what: $what,
                        given: s.to_string(),
                        expected: Self::NAMES,
                    })
            }
        }
    };
}
pub(crate) use settings_names;
