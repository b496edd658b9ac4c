//! Every word and wording the listener knows, with what it means ([`super::parse`] reads
//! them; `docs/grammar.md` lists them with their rules). Words are compared after
//! [`super::label::normalise_text`] (case-folded) and split at anything that is not a letter
//! or a digit.

use super::{Axis, Person};
use crate::relation::Relation;

/// Ordinal words by rank (rank 0 is said without one).
pub const ORDINALS: [Option<&str>; 5] = [
    None,
    Some("second"),
    Some("third"),
    Some("fourth"),
    Some("fifth"),
];

/// The most characters of an utterance that are read; the rest is cut (and said so).
pub const MAX_UTTERANCE_CHARS: usize = 400;

/// The deepest a phrase nests ("the cup left of the book next to the plate on the right").
pub const MAX_DEPTH: usize = 3;

/// Words that carry no meaning for the listener: articles, demonstratives, requests,
/// pronouns, politeness. They are skipped, not listed as ignored.
pub const FILLERS: &[&str] = &[
    "the", "a", "an", "that", "this", "these", "those", "please", "pls", "can", "could", "would",
    "will", "you", "u", "pick", "up", "give", "me", "hand", "grab", "take", "get", "bring", "pass",
    "show", "point", "at", "to", "i", "want", "need", "like", "it", "is", "are", "which", "who",
    "whats", "what", "where", "its", "there", "here", "and", "of", "on", "in", "some", "any", "my",
    "your", "for", "now", "just", "also", "then", "hey", "ok", "okay", "robot", "look", "see",
    "find", "move", "put", "fetch", "touch", "lift", "let", "s", "us", "do", "does", "did",
    "thanks", "thank", "yes", "no", "sir", "mean", "meant", "talking", "about", "over", "hello",
    "hi", "bye", "goodbye", "well", "um", "uh", "er", "so", "oh", "good", "great", "nice", "right",
    "sorry",
];

/// Head words that stand for an object of any class ("the one on the left").
pub const ANY: &[&str] = &[
    "one", "ones", "thing", "things", "object", "objects", "item", "items",
];

/// Plural head words of [`ANY`].
pub const ANY_PLURAL: &[&str] = &["ones", "things", "objects", "items"];

/// Words for the people "nearest to you" and "closest to me" measure from.
pub const PEOPLE: &[(&str, Person)] = &[
    ("me", Person::Speaker),
    ("myself", Person::Speaker),
    ("us", Person::Speaker),
    ("you", Person::Addressee),
    ("yourself", Person::Addressee),
    ("u", Person::Addressee),
];

/// Words before the label that place the object: an axis, the end counted from, and the
/// rank (None: the middle).
pub const PLACE_WORDS: &[(&str, Axis, bool, Option<usize>)] = &[
    ("left", Axis::X, false, Some(0)),
    ("leftmost", Axis::X, false, Some(0)),
    ("right", Axis::X, true, Some(0)),
    ("rightmost", Axis::X, true, Some(0)),
    ("top", Axis::Y, false, Some(0)),
    ("topmost", Axis::Y, false, Some(0)),
    ("upper", Axis::Y, false, Some(0)),
    ("uppermost", Axis::Y, false, Some(0)),
    ("highest", Axis::Y, false, Some(0)),
    ("bottom", Axis::Y, true, Some(0)),
    ("bottommost", Axis::Y, true, Some(0)),
    ("lower", Axis::Y, true, Some(0)),
    ("lowest", Axis::Y, true, Some(0)),
    ("front", Axis::Depth, false, Some(0)),
    ("frontmost", Axis::Depth, false, Some(0)),
    ("back", Axis::Depth, true, Some(0)),
    ("backmost", Axis::Depth, true, Some(0)),
    ("rear", Axis::Depth, true, Some(0)),
    ("big", Axis::Size, true, Some(0)),
    ("bigger", Axis::Size, true, Some(0)),
    ("biggest", Axis::Size, true, Some(0)),
    ("large", Axis::Size, true, Some(0)),
    ("larger", Axis::Size, true, Some(0)),
    ("largest", Axis::Size, true, Some(0)),
    ("huge", Axis::Size, true, Some(0)),
    ("small", Axis::Size, false, Some(0)),
    ("smaller", Axis::Size, false, Some(0)),
    ("smallest", Axis::Size, false, Some(0)),
    ("little", Axis::Size, false, Some(0)),
    ("tiny", Axis::Size, false, Some(0)),
    ("middle", Axis::X, false, None),
    ("centre", Axis::X, false, None),
    ("center", Axis::X, false, None),
    ("central", Axis::X, false, None),
];

/// Ordinal words before the label (rank; "last" counts from the other end).
pub const RANK_WORDS: &[(&str, usize)] = &[
    ("first", 0),
    ("1st", 0),
    ("second", 1),
    ("2nd", 1),
    ("third", 2),
    ("3rd", 2),
    ("fourth", 3),
    ("4th", 3),
    ("fifth", 4),
    ("5th", 4),
];

/// "the last cup", "the last cup on the right": rank 0 from the far end.
pub const LAST: &[&str] = &["last", "final"];

/// Words before the label that measure from the speaker ("the nearest cup").
pub const NEAR_WORDS: &[&str] = &["nearest", "closest", "near", "close"];
/// Words before the label that measure away from the speaker ("the farthest cup").
pub const FAR_WORDS: &[&str] = &["farthest", "furthest", "far"];

/// What a wording after the label means.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Meaning {
    /// A relation to a reference phrase that follows.
    Relation(Relation),
    /// The nearest of the class to what follows (an object, or "you" / "me").
    Nearest,
    /// The farthest of the class from what follows.
    Farthest,
    /// Between two objects: "between the A and the B".
    Between,
    /// A position among the class: axis, from the far end, rank (None: the middle), and
    /// whose side the words name.
    Place(Axis, bool, Option<usize>, Option<Person>),
    /// "from the left" after an ordinal: the end the rank counts from.
    From(Axis, bool, Option<Person>),
}

use Meaning::*;

/// The wordings after the label, as word sequences. The longest match wins.
pub const WORDINGS: &[(&str, Meaning)] = &[
    // Relations to a reference.
    ("to the left of", Relation(Relation::LeftOf)),
    ("on the left of", Relation(Relation::LeftOf)),
    ("to the left side of", Relation(Relation::LeftOf)),
    ("on the left side of", Relation(Relation::LeftOf)),
    ("left of", Relation(Relation::LeftOf)),
    ("left to", Relation(Relation::LeftOf)),
    ("to the right of", Relation(Relation::RightOf)),
    ("on the right of", Relation(Relation::RightOf)),
    ("to the right side of", Relation(Relation::RightOf)),
    ("on the right side of", Relation(Relation::RightOf)),
    ("right of", Relation(Relation::RightOf)),
    ("right to", Relation(Relation::RightOf)),
    ("on top of", Relation(Relation::OnTopOf)),
    ("on the top of", Relation(Relation::OnTopOf)),
    ("at the top of", Relation(Relation::OnTopOf)),
    ("above", Relation(Relation::OnTopOf)),
    ("over", Relation(Relation::OnTopOf)),
    ("atop", Relation(Relation::OnTopOf)),
    ("upon", Relation(Relation::OnTopOf)),
    ("on", Relation(Relation::OnTopOf)),
    ("at the bottom of", Relation(Relation::AtBottomOf)),
    ("below", Relation(Relation::AtBottomOf)),
    ("under", Relation(Relation::AtBottomOf)),
    ("beneath", Relation(Relation::AtBottomOf)),
    ("underneath", Relation(Relation::AtBottomOf)),
    ("in front of", Relation(Relation::InFrontOf)),
    ("in the front of", Relation(Relation::InFrontOf)),
    ("before", Relation(Relation::InFrontOf)),
    ("behind", Relation(Relation::Behind)),
    ("at the back of", Relation(Relation::Behind)),
    ("in back of", Relation(Relation::Behind)),
    ("back of", Relation(Relation::Behind)),
    // Proximity.
    ("next to", Nearest),
    ("beside", Nearest),
    ("besides", Nearest),
    ("by", Nearest),
    ("near", Nearest),
    ("near to", Nearest),
    ("nearest to", Nearest),
    ("nearest", Nearest),
    ("closest to", Nearest),
    ("closest", Nearest),
    ("close to", Nearest),
    ("closer to", Nearest),
    ("nearer to", Nearest),
    ("far from", Farthest),
    ("farthest from", Farthest),
    ("furthest from", Farthest),
    ("farthest", Farthest),
    ("furthest", Farthest),
    ("away from", Farthest),
    ("farther from", Farthest),
    ("further from", Farthest),
    ("between", Between),
    ("in between", Between),
    // Positions among the class.
    ("on the left", Place(Axis::X, false, Some(0), None)),
    ("on the far left", Place(Axis::X, false, Some(0), None)),
    ("to the left", Place(Axis::X, false, Some(0), None)),
    ("at the left", Place(Axis::X, false, Some(0), None)),
    ("on the left side", Place(Axis::X, false, Some(0), None)),
    (
        "on the left hand side",
        Place(Axis::X, false, Some(0), None),
    ),
    (
        "on my left",
        Place(Axis::X, false, Some(0), Some(Person::Speaker)),
    ),
    (
        "on your left",
        Place(Axis::X, false, Some(0), Some(Person::Addressee)),
    ),
    (
        "to my left",
        Place(Axis::X, false, Some(0), Some(Person::Speaker)),
    ),
    (
        "to your left",
        Place(Axis::X, false, Some(0), Some(Person::Addressee)),
    ),
    ("on the right", Place(Axis::X, true, Some(0), None)),
    ("on the far right", Place(Axis::X, true, Some(0), None)),
    ("to the right", Place(Axis::X, true, Some(0), None)),
    ("at the right", Place(Axis::X, true, Some(0), None)),
    ("on the right side", Place(Axis::X, true, Some(0), None)),
    (
        "on the right hand side",
        Place(Axis::X, true, Some(0), None),
    ),
    (
        "on my right",
        Place(Axis::X, true, Some(0), Some(Person::Speaker)),
    ),
    (
        "on your right",
        Place(Axis::X, true, Some(0), Some(Person::Addressee)),
    ),
    (
        "to my right",
        Place(Axis::X, true, Some(0), Some(Person::Speaker)),
    ),
    (
        "to your right",
        Place(Axis::X, true, Some(0), Some(Person::Addressee)),
    ),
    ("at the top", Place(Axis::Y, false, Some(0), None)),
    ("on top", Place(Axis::Y, false, Some(0), None)),
    ("on the top", Place(Axis::Y, false, Some(0), None)),
    ("at the bottom", Place(Axis::Y, true, Some(0), None)),
    ("on the bottom", Place(Axis::Y, true, Some(0), None)),
    ("at the front", Place(Axis::Depth, false, Some(0), None)),
    ("in front", Place(Axis::Depth, false, Some(0), None)),
    ("in the front", Place(Axis::Depth, false, Some(0), None)),
    ("at the back", Place(Axis::Depth, true, Some(0), None)),
    ("in the back", Place(Axis::Depth, true, Some(0), None)),
    ("in back", Place(Axis::Depth, true, Some(0), None)),
    ("at the rear", Place(Axis::Depth, true, Some(0), None)),
    ("in the middle", Place(Axis::X, false, None, None)),
    ("in the centre", Place(Axis::X, false, None, None)),
    ("in the center", Place(Axis::X, false, None, None)),
    (
        "in the middle of the row",
        Place(Axis::X, false, None, None),
    ),
    // The end an ordinal counts from.
    ("from the left", From(Axis::X, false, None)),
    ("from left", From(Axis::X, false, None)),
    ("from my left", From(Axis::X, false, Some(Person::Speaker))),
    (
        "from your left",
        From(Axis::X, false, Some(Person::Addressee)),
    ),
    ("from the right", From(Axis::X, true, None)),
    ("from right", From(Axis::X, true, None)),
    ("from my right", From(Axis::X, true, Some(Person::Speaker))),
    (
        "from your right",
        From(Axis::X, true, Some(Person::Addressee)),
    ),
    ("from the top", From(Axis::Y, false, None)),
    ("from the bottom", From(Axis::Y, true, None)),
    ("from the front", From(Axis::Depth, false, None)),
    ("from the back", From(Axis::Depth, true, None)),
];

/// Irregular plurals of common object names (the regular ones add "s" or "es", or turn a
/// final "y" into "ies").
pub const IRREGULAR_PLURALS: &[(&str, &str)] = &[
    ("person", "people"),
    ("man", "men"),
    ("woman", "women"),
    ("child", "children"),
    ("mouse", "mice"),
    ("knife", "knives"),
    ("leaf", "leaves"),
    ("shelf", "shelves"),
    ("foot", "feet"),
    ("tooth", "teeth"),
    ("sheep", "sheep"),
    ("fish", "fish"),
];

/// The plural spellings of the last word `word` of a label.
pub fn plurals(word: &str) -> Vec<String> {
    let mut out: Vec<String> = IRREGULAR_PLURALS
        .iter()
        .filter(|(s, _)| *s == word)
        .map(|(_, p)| p.to_string())
        .collect();
    out.push(format!("{word}s"));
    out.push(format!("{word}es"));
    if let Some(stem) = word.strip_suffix('y') {
        out.push(format!("{stem}ies"));
    }
    if let Some(stem) = word.strip_suffix("fe") {
        out.push(format!("{stem}ves"));
    }
    out
}
