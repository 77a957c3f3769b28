//! Identifiers shared with the wire contract: arms and links.

use core::fmt;

/// The two arms: the wire contract's ids (discriminants = wire tags), shared so that the
/// world model and the messages never disagree.
pub use shm_types::ArmId;

/// Number of capsules per arm (see [`Link`]).
pub const NUM_LINKS: usize = 9;

/// The capsules of one arm, in chain order.
///
/// The scene file gives 8 radii (column .. jaw); both jaw halves use the last one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Link {
    /// o0 - o1, along the base axis (length l1).
    Column = 0,
    /// o1 - o2, the lateral offset l2.
    Offset = 1,
    /// o2 - o3, the long link (a = l4).
    LinkL4 = 2,
    /// o3 - o4, the elbow link (d = l3).
    LinkL3 = 3,
    /// o4 - o5, the wrist offset l5.
    Wrist = 4,
    /// o5 - o6, the prismatic carriage (|d|, may be zero length).
    Carriage = 5,
    /// o6 - jaw pivot, the instrument shaft.
    Shaft = 6,
    /// The jaw half opening towards +y6.
    JawLeft = 7,
    /// The jaw half opening towards -y6.
    JawRight = 8,
}

impl Link {
    /// All links in chain order.
    pub const ALL: [Link; NUM_LINKS] = [
        Link::Column,
        Link::Offset,
        Link::LinkL4,
        Link::LinkL3,
        Link::Wrist,
        Link::Carriage,
        Link::Shaft,
        Link::JawLeft,
        Link::JawRight,
    ];

    /// Index into per-link arrays.
    #[inline]
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The name used in scene files (self-collision skip list) and reports.
    pub const fn name(self) -> &'static str {
        match self {
            Link::Column => "column",
            Link::Offset => "offset",
            Link::LinkL4 => "link_l4",
            Link::LinkL3 => "link_l3",
            Link::Wrist => "wrist",
            Link::Carriage => "carriage",
            Link::Shaft => "shaft",
            Link::JawLeft => "jaw_left",
            Link::JawRight => "jaw_right",
        }
    }

    /// Parse a link name.
    pub fn from_name(name: &str) -> Option<Link> {
        Link::ALL.iter().copied().find(|l| l.name() == name)
    }

    /// Whether this link is one of the two jaw halves.
    #[inline]
    pub const fn is_jaw(self) -> bool {
        matches!(self, Link::JawLeft | Link::JawRight)
    }
}

impl fmt::Display for Link {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}
