//! Small validation primitives shared by the per-message validators.

use crate::error::{Result, ShmError};
use crate::field::{Field, Text};

/// `x` must be finite.
pub fn finite(field: Field, x: f64) -> Result<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(ShmError::NonFinite { field })
    }
}

/// Every element must be finite; the element index fills placeholder `slot` of `field`.
pub fn all_finite(field: Field, xs: &[f64], slot: usize) -> Result<()> {
    for (i, &x) in xs.iter().enumerate() {
        if !x.is_finite() {
            let mut f = field;
            if let Some(s) = f.index.get_mut(slot) {
                *s = u32::try_from(i).unwrap_or(u32::MAX);
            }
            return Err(ShmError::NonFinite { field: f });
        }
    }
    Ok(())
}

/// `x` must be finite and `>= 0`.
pub fn non_negative(field: Field, x: f64) -> Result<f64> {
    finite(field, x)?;
    if x >= 0.0 {
        Ok(x)
    } else {
        Err(ShmError::Invalid {
            field,
            reason: "must not be negative",
        })
    }
}

/// A length read from shared memory must be at most `max`; returns it as a `usize`.
pub fn length(field: Field, len: u32, max: usize) -> Result<usize> {
    let n = len as usize;
    if n <= max {
        Ok(n)
    } else {
        Err(ShmError::Length {
            field,
            len: u64::from(len),
            max: max as u64,
        })
    }
}

/// Text must be printable ASCII, NUL padded.
pub fn text<const N: usize>(field: Field, t: &Text<N>) -> Result<&str> {
    t.as_str().ok_or(ShmError::Invalid {
        field,
        reason: "not printable ASCII with NUL padding",
    })
}

/// Generates a `u32`-tagged Rust enum with `from_tag`/`tag` conversions.
macro_rules! wire_enum {
    ($(#[$m:meta])* $name:ident { $($(#[$vm:meta])* $variant:ident = $tag:expr),+ $(,)? }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $name { $($(#[$vm])* $variant),+ }

        impl $name {
            /// Every variant, in tag order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The variant with wire tag `tag`.
            pub fn from_tag(field: $crate::field::Field, tag: u32) -> $crate::error::Result<Self> {
                match tag {
                    $($tag => Ok($name::$variant),)+
                    _ => Err($crate::error::ShmError::BadTag { field, value: u64::from(tag) }),
                }
            }

            /// The wire tag.
            pub const fn tag(self) -> u32 {
                match self { $($name::$variant => $tag),+ }
            }
        }
    };
}
pub(crate) use wire_enum;
