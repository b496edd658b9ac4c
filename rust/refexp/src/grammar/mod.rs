//! The grammar: what refexp can say and hear, in one place.
//!
//! * the vocabulary of the words (this module): the forms ([`Form`]), positions along an axis
//!   ([`Position`], [`Axis`], [`Style`]), the layout that says what the image's vertical axis
//!   means ([`Layout`]), the people words point at ([`Person`]), and what a phrase says of an
//!   object ([`Phrase`], [`Qualifier`], [`Landmark`]);
//! * [`label`]: the one rule for labels (display form and class key);
//! * [`lexicon`]: every word and wording the listener knows, with its meaning;
//! * [`render`]: the words of an expression's parts;
//! * [`parse`]: what a person says, as a [`Phrase`] (never an error: text is data);
//! * [`spelling`]: the scene's label nearest to a class name the scene lacks.
//!
//! The relations' phrases are [`crate::relation::Relation::phrase`].

pub mod label;
pub mod lexicon;
pub mod parse;
pub mod render;
pub mod spelling;

use crate::relation::{Frame, Relation};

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
    /// "the left cup", "the middle cup", "the cup on the left", "the second cup from the top"
    Position,
    /// "the cup next to the book": the object of its class nearest the reference
    NextTo,
    /// "the cup between the book and the plate"
    Between,
    /// "the cup nearest to you", "the cup farthest from you"
    ToYou,
}

impl Form {
    /// Every form, in the order of [`Form::name`].
    pub const ALL: [Form; 7] = [
        Form::Type,
        Form::Relation,
        Form::Relations,
        Form::Position,
        Form::NextTo,
        Form::Between,
        Form::ToYou,
    ];

    /// The name used in the API.
    pub fn name(self) -> &'static str {
        match self {
            Form::Type => "type",
            Form::Relation => "relation",
            Form::Relations => "relations",
            Form::Position => "position",
            Form::NextTo => "next_to",
            Form::Between => "between",
            Form::ToYou => "to_you",
        }
    }

    /// Parses [`Form::name`].
    pub fn parse(s: &str) -> Option<Form> {
        Form::ALL.into_iter().find(|f| f.name() == s)
    }
}

/// What the image's vertical axis means to the words (the `view` option).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
pub enum Layout {
    /// The paper's reading: up is "on top of", down is "at the bottom of".
    #[default]
    Image,
    /// A camera looking down at a table: up in the image is farther away. "on top of" is said
    /// "behind", "at the bottom of" "in front of", and the top and bottom of the image are the
    /// back and the front.
    Table,
}

impl Layout {
    /// The name used in the API.
    pub fn name(self) -> &'static str {
        match self {
            Layout::Image => "image",
            Layout::Table => "table",
        }
    }

    /// Parses [`Layout::name`].
    pub fn parse(s: &str) -> Option<Layout> {
        [Layout::Image, Layout::Table]
            .into_iter()
            .find(|l| l.name() == s)
    }

    /// The relation said for `r` in this layout (and the one a listener hears it as).
    pub fn said(self, r: Relation) -> Relation {
        match (self, r) {
            (Layout::Table, Relation::OnTopOf) => Relation::Behind,
            (Layout::Table, Relation::AtBottomOf) => Relation::InFrontOf,
            (_, r) => r,
        }
    }
}

/// Whose point of view the words take.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
pub struct View {
    /// The frame left / right and in front of / behind are said in.
    pub frame: Frame,
    /// Positions name the listener's sides: "the cup on your left".
    pub personal: bool,
    /// What the image's vertical axis means.
    pub layout: Layout,
}

/// An axis positions are counted along.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Axis {
    /// Left to right.
    X,
    /// Top to bottom of the image (in the table layout: back to front).
    Y,
    /// Near to far from the camera: measured depth, else the boxes' bottom edges (lower in the
    /// image is nearer). Counted from the front.
    Depth,
    /// Small to big, by box area ("the big cup", "the smallest cup"). Counted from the small
    /// end.
    Size,
}

/// "the k-th from the left / right / top / bottom / front / back".
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct Position {
    pub axis: Axis,
    /// Counting from the right (X), from the bottom (Y), from the back (Depth) or from the big
    /// end (Size).
    pub from_end: bool,
    /// 0 for the extreme one ("on the left"), 1 for "the second ... from the left", ...
    pub rank: usize,
}

impl Position {
    /// "second", "third", ... for rank 1, 2, ...; None for the extreme one.
    pub fn ordinal(self) -> Option<&'static str> {
        lexicon::ORDINALS.get(self.rank).copied().flatten()
    }

    /// The position a listener in `frame` names for what the camera sees as `self`, in
    /// `layout`: facing the camera, left and right swap, and so do front and back (and the
    /// image's top and bottom when they mean back and front). The map is its own inverse.
    pub fn in_frame(self, frame: Frame, layout: Layout) -> Position {
        let turns = match self.axis {
            Axis::X | Axis::Depth => frame == Frame::Facing,
            Axis::Y => frame == Frame::Facing && layout == Layout::Table,
            Axis::Size => false,
        };
        Position {
            from_end: self.from_end != turns,
            ..self
        }
    }
}

/// How a position is said.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
pub enum Style {
    /// After the label: "the cup on the left", "the second cup from the top".
    #[default]
    Trailing,
    /// Before the label: "the left cup" (two of the class).
    Adjective,
    /// "the middle cup" (three of the class in a row).
    Middle,
    /// "the leftmost cup", "the biggest cup" (the extreme one of more than two).
    Superlative,
}

/// Who "you" and "me" point at.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Person {
    /// "me", "my": whoever says the words.
    Speaker,
    /// "you", "your": whoever hears them.
    Addressee,
}

/// What a proximity qualifier measures from.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Landmark {
    /// Another object, itself a phrase ("the book", "the book on the left").
    Object(Box<Phrase>),
    /// A person ("nearest to you").
    Person(Person),
}

/// One thing a phrase says of the object it means.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Qualifier {
    /// Its place among the objects of its class along an axis; with a person when the words
    /// name whose side ("on your left", "on my left").
    Position(Position, Option<Person>),
    /// The middle one of its class along an axis.
    Middle(Axis),
    /// Every relation holds to some object the reference phrase means.
    Relations {
        relations: Vec<Relation>,
        reference: Box<Phrase>,
    },
    /// The one of its class nearest the landmark ("next to", "nearest to", "beside", ...).
    Nearest(Landmark),
    /// The one of its class farthest from the landmark ("far from", "farthest from").
    Farthest(Landmark),
    /// Between an object of one phrase and an object of the other.
    Between(Box<Phrase>, Box<Phrase>),
}

/// What words say of one object: its class (a class key; None for "the one ...") and what
/// sets it apart.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Phrase {
    pub class: Option<String>,
    /// A plural was said ("the cups"): several objects are meant.
    pub plural: bool,
    pub qualifiers: Vec<Qualifier>,
}

impl Phrase {
    /// A phrase for an object of class `key` with `qualifiers`.
    pub fn of(key: &str, qualifiers: Vec<Qualifier>) -> Phrase {
        Phrase {
            class: Some(key.to_string()),
            plural: false,
            qualifiers,
        }
    }
}
