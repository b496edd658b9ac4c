//! The grammar: what refexp can say and hear, in one place.
//!
//! * the vocabulary of the words: the forms ([`Form`]), positions along an axis
//!   ([`Position`], [`Axis`]), ordinals, the side words;
//! * [`label`]: the one rule for labels (display form and class key);
//! * [`render`]: the words of an expression's parts.
//!
//! The relations' phrases are [`crate::relation::Relation::phrase`].

pub mod label;
pub mod render;

use crate::relation::Frame;

/// The shape of an expression.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Form {
    /// "the cup"
    Type,
    /// "the cup to the left of the book"
    Relation,
    /// Two relations: "the cup to the left of the book and behind the plate" (KRREG:
    /// "the cup behind and to the left of the book").
    Relations,
    /// "the cup on the left", "the second cup from the top"
    Position,
}

impl Form {
    /// The name used in the API.
    pub fn name(self) -> &'static str {
        match self {
            Form::Type => "type",
            Form::Relation => "relation",
            Form::Relations => "relations",
            Form::Position => "position",
        }
    }
}

/// An axis of the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Axis {
    /// Left to right.
    X,
    /// Top to bottom.
    Y,
}

/// "the k-th from the left / right / top / bottom".
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct Position {
    pub axis: Axis,
    /// Counting from the right (X) or from the bottom (Y).
    pub from_end: bool,
    /// 0 for the extreme one ("on the left"), 1 for "the second ... from the left", ...
    pub rank: usize,
}

impl Position {
    /// The words after the label: "on the left", "from the top" (with the ordinal before the
    /// label, see [`Position::ordinal`]).
    pub fn words(self) -> &'static str {
        self.words_for(false)
    }

    /// [`Position::words`], with the listener's own sides when `personal`: "on your left",
    /// "from your right" (top and bottom are the same for everyone and stay as they are).
    pub fn words_for(self, personal: bool) -> &'static str {
        match (self.axis, self.from_end, self.rank == 0, personal) {
            (Axis::X, false, true, false) => "on the left",
            (Axis::X, true, true, false) => "on the right",
            (Axis::X, false, false, false) => "from the left",
            (Axis::X, true, false, false) => "from the right",
            (Axis::X, false, true, true) => "on your left",
            (Axis::X, true, true, true) => "on your right",
            (Axis::X, false, false, true) => "from your left",
            (Axis::X, true, false, true) => "from your right",
            (Axis::Y, false, true, _) => "at the top",
            (Axis::Y, true, true, _) => "at the bottom",
            (Axis::Y, false, false, _) => "from the top",
            (Axis::Y, true, false, _) => "from the bottom",
        }
    }

    /// "second", "third", ... for rank 1, 2, ...; None for the extreme one.
    pub fn ordinal(self) -> Option<&'static str> {
        ORDINALS.get(self.rank).copied().flatten()
    }

    /// The position a listener in `frame` names for what the camera sees as `self`: facing
    /// the camera, left and right swap (top and bottom do not).
    pub fn in_frame(self, frame: Frame) -> Position {
        match (frame, self.axis) {
            (Frame::Facing, Axis::X) => Position {
                from_end: !self.from_end,
                ..self
            },
            _ => self,
        }
    }
}

/// Ordinal words by rank (rank 0 is said without one).
pub const ORDINALS: [Option<&str>; 5] = [
    None,
    Some("second"),
    Some("third"),
    Some("fourth"),
    Some("fifth"),
];
