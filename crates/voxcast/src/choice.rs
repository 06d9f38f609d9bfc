//! User choices with names: the one place where a field-less choice gets its list of values,
//! its names, `Display`, `FromStr` (with aliases) and its serde form (the name).

/// Implements, for a choice type whose values are listed with their names (and aliases):
/// `ALL` (every value, in order), `NAMES` (their names), `name()`, `Display` (the name),
/// `FromStr` (a name or an alias; the error lists the names) and serde as the name.
///
/// ```ignore
/// choice!(Order, "order", [
///     Order::FrontToBack => "front-to-back",
///     Order::BackToFront => "back-to-front",
/// ]);
/// ```
macro_rules! choice {
    ($ty:ident, $what:literal, [$($value:expr => $name:literal $(| $alias:literal)*),+ $(,)?]) => {
        impl $ty {
            /// Every value, in the order of [`Self::NAMES`].
            pub const ALL: &'static [$ty] = &[$($value),+];
            /// The names, as `Display` writes them and `FromStr` reads them.
            pub const NAMES: &'static [&'static str] = &[$($name),+];

            /// The name (one of [`Self::NAMES`]).
            pub fn name(self) -> &'static str {
                let at = Self::ALL.iter().position(|v| *v == self);
                at.map_or("", |i| Self::NAMES[i])
            }
        }

        impl ::std::fmt::Display for $ty {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl ::std::str::FromStr for $ty {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                $(if s == $name $(|| s == $alias)* {
                    return Ok($value);
                })+
                Err(format!("unknown {} '{s}' (expected {})", $what, Self::NAMES.join(", ")))
            }
        }

        impl ::serde::Serialize for $ty {
            fn serialize<S: ::serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.name())
            }
        }

        impl<'de> ::serde::Deserialize<'de> for $ty {
            fn deserialize<D: ::serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let name = <String as ::serde::Deserialize>::deserialize(d)?;
                name.parse().map_err(<D::Error as ::serde::de::Error>::custom)
            }
        }
    };
}

pub(crate) use choice;
