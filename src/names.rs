//! The names users type for the values of an enum (`blinn-phong`, `oct16`, `depth-ray`): one
//! table per enum, written where the enum is, by [`named!`]. Scene files, manifests and Python
//! parse through it, `--explain` prints through it, and with the `clap` feature the command
//! line's `clap::ValueEnum` (its parsing and its `--help` list, each value's doc comment as
//! its help) is derived from the same table.

/// An enum whose values have the names users type.
pub trait Named: Copy + 'static {
    /// Every value, in the order help lists them.
    const VALUES: &'static [Self];
    /// The value's name.
    fn name(self) -> &'static str;
}

/// `v`'s name, as users type it.
pub fn name_of<T: Named>(v: &T) -> String {
    v.name().to_string()
}

/// Parses `s` as one of `T`'s names, or says which it expected; `what` names the setting in
/// the message.
pub fn parse_name<T: Named>(what: &str, s: &str) -> Result<T, String> {
    T::VALUES.iter().copied().find(|v| v.name() == s).ok_or_else(|| {
        let names: Vec<&str> = T::VALUES.iter().map(|v| v.name()).collect();
        format!("unknown {what} {s:?}; expected one of: {}", names.join(", "))
    })
}

/// Defines an enum with each variant's name: `named! { /// doc  #[derive(..)] pub enum E {
/// /// doc  A = "a", ... } }`. Variants carry doc comments alone (a `Default` is written out).
macro_rules! named {
    (
        $(#[$meta:meta])*
        $vis:vis enum $ty:ident {
            $( $(#[doc = $doc:literal])* $variant:ident = $name:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        $vis enum $ty {
            $( $(#[doc = $doc])* $variant ),+
        }

        impl $crate::names::Named for $ty {
            const VALUES: &'static [Self] = &[$($ty::$variant),+];
            fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }
        }

        #[cfg(feature = "clap")]
        impl clap::ValueEnum for $ty {
            fn value_variants<'a>() -> &'a [Self] {
                <Self as $crate::names::Named>::VALUES
            }
            fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
                let (name, help): (&'static str, &'static str) = match self {
                    $($ty::$variant => ($name, concat!($($doc),*))),+
                };
                Some(clap::builder::PossibleValue::new(name).help(help.trim()))
            }
        }
    };
}
