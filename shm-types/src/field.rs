//! Allocation-free field paths and fixed-capacity text.
//!
//! Validation runs inside the controller's 1 kHz loop, so a rejection must be able to say
//! *which* field was wrong without formatting into a `String`. A [`Field`] is a static
//! template such as `"steps[].waypoints[][]"` plus up to three indices, and only turns into
//! text (`steps[2].waypoints[17][3]`) when it is displayed or written into a [`Text`].

use core::fmt;

use iceoryx2::prelude::ZeroCopySend;

/// A field of a payload: a static name with `[]` placeholders filled by `index` in order.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Field {
    /// The template, for example `"steps[].waypoints[][]"`.
    pub template: &'static str,
    /// The indices that fill the `[]` placeholders, in order.
    pub index: [u32; 3],
}

impl Field {
    /// A field without indices.
    pub const fn new(template: &'static str) -> Self {
        Self {
            template,
            index: [0; 3],
        }
    }

    /// A field with up to three indices.
    pub const fn at(template: &'static str, index: [u32; 3]) -> Self {
        Self { template, index }
    }
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut rest = self.template;
        let mut n = 0;
        while let Some(pos) = rest.find("[]") {
            f.write_str(&rest[..pos])?;
            let i = self.index.get(n).copied().unwrap_or(0);
            write!(f, "[{i}]")?;
            n += 1;
            rest = &rest[pos + 2..];
        }
        f.write_str(rest)
    }
}

impl fmt::Debug for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

/// Fixed-capacity, NUL-padded ASCII text for names and reasons on the wire.
///
/// # Behavior
/// Writing truncates at capacity instead of failing, so a long reason never turns into a
/// second error. Reading validates: only printable ASCII up to the first NUL, and only NULs
/// after it.
#[repr(C)]
#[derive(Clone, Copy, PartialEq, Eq, ZeroCopySend)]
pub struct Text<const N: usize> {
    /// The bytes, NUL padded.
    pub bytes: [u8; N],
}

impl<const N: usize> Default for Text<N> {
    fn default() -> Self {
        Self { bytes: [0; N] }
    }
}

impl<const N: usize> Text<N> {
    /// Text from a string, truncated at capacity.
    pub fn from_str_truncated(s: &str) -> Self {
        let mut t = Self::default();
        t.push_str(s);
        t
    }

    /// The length up to the first NUL.
    pub fn len(&self) -> usize {
        self.bytes.iter().position(|&b| b == 0).unwrap_or(N)
    }

    /// True when no byte is set.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Appends as much of `s` as fits.
    pub fn push_str(&mut self, s: &str) {
        let start = self.len();
        let room = N - start;
        let n = s.len().min(room);
        self.bytes[start..start + n].copy_from_slice(&s.as_bytes()[..n]);
    }

    /// The text, if it is valid: printable ASCII, then only NUL padding.
    pub fn as_str(&self) -> Option<&str> {
        let len = self.len();
        if self.bytes[..len].iter().any(|b| !(0x20..0x7f).contains(b)) {
            return None;
        }
        if self.bytes[len..].iter().any(|&b| b != 0) {
            return None;
        }
        core::str::from_utf8(&self.bytes[..len]).ok()
    }

    /// The text for display: the valid prefix, or `"<invalid>"`.
    pub fn display(&self) -> &str {
        self.as_str().unwrap_or("<invalid>")
    }
}

impl<const N: usize> fmt::Write for Text<N> {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        self.push_str(s);
        Ok(())
    }
}

impl<const N: usize> fmt::Debug for Text<N> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.display())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::fmt::Write;

    #[test]
    fn field_fills_placeholders_in_order() {
        let f = Field::at("steps[].waypoints[][]", [2, 17, 3]);
        assert_eq!(f.to_string(), "steps[2].waypoints[17][3]");
        assert_eq!(Field::new("header.seq").to_string(), "header.seq");
    }

    #[test]
    fn text_truncates_and_validates() {
        let mut t = Text::<8>::default();
        let long = "abcdefghijk";
        write!(t, "{long}").unwrap();
        assert_eq!(t.as_str(), Some("abcdefgh"));
        let mut bad = Text::<8>::from_str_truncated("ab");
        bad.bytes[4] = b'x';
        assert_eq!(bad.as_str(), None);
        bad.bytes[4] = 0;
        bad.bytes[1] = 0xff;
        assert_eq!(bad.as_str(), None);
    }
}
