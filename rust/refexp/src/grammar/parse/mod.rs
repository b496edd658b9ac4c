//! What a person says, as a [`Phrase`]: the referring phrase found inside an utterance
//! ("please give me the red cup next to the laptop?"), its class looked up among the scene's
//! own class keys (singular or plural), and every qualifier the [`super::lexicon`] knows. It
//! never fails: text is data. What it does not know is listed in [`Parsed::ignored`].
//!
//! The phrase: optional words before the object's noun (positions, ordinals, "nearest"; and
//! unknown words, such as colours, which are ignored), the noun (a class, or "one" for any
//! class), then qualifiers: positions ("on the left", "from the top" after an ordinal),
//! relations to a reference phrase, proximity ("next to", "nearest to", "far from"),
//! "between the A and the B", joined by "and". A reference phrase takes the positions and
//! qualifiers right after it ("the cup to the left of the book on the right": the book on the
//! right), up to "and", which returns to the object's own qualifiers.

use std::collections::{HashMap, HashSet};
use std::sync::OnceLock;

use super::label::normalise_text;
use super::lexicon::{
    self, Meaning, ANY, ANY_PLURAL, FAR_WORDS, FILLERS, LAST, MAX_DEPTH, MAX_UTTERANCE_CHARS,
    NEAR_WORDS, PEOPLE, PLACE_WORDS, RANK_WORDS, WORDINGS,
};
use super::{Axis, Landmark, Person, Phrase, Position, Qualifier};
use crate::relation::Relation;

/// What a listener made of an utterance's words.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Parsed {
    /// The object meant: its class (a key of the scene's, or the noun heard when it names no
    /// class of the scene) and its qualifiers.
    pub phrase: Phrase,
    /// Whether the object's noun is one of the scene's classes (or "one").
    pub known: bool,
    /// Whether any noun for an object was heard at all.
    pub heard_object: bool,
    /// Words the listener does not know (colours, materials, ...), in order.
    pub ignored: Vec<String>,
    /// The utterance was longer than [`MAX_UTTERANCE_CHARS`] and was cut.
    pub truncated: bool,
}

/// A class of the scene as word sequences: its key's words, and each plural spelling.
struct ClassWords {
    key: String,
    words: Vec<Vec<String>>,
    plural: Vec<bool>,
}

fn split(text: &str) -> Vec<String> {
    text.split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(str::to_owned)
        .collect()
}

fn classes_of(keys: &[&str]) -> Vec<ClassWords> {
    keys.iter()
        .map(|k| {
            let words = split(k);
            let mut all = vec![words.clone()];
            let mut plural = vec![false];
            if let Some((last, head)) = words.split_last() {
                for p in lexicon::plurals(last) {
                    let mut w = head.to_vec();
                    w.push(p);
                    all.push(w);
                    plural.push(true);
                }
            }
            ClassWords {
                key: k.to_string(),
                words: all,
                plural,
            }
        })
        .collect()
}

/// The wordings as word sequences, by first word, longest first.
type Wordings = HashMap<&'static str, Vec<(Vec<&'static str>, Meaning)>>;

fn wordings() -> &'static Wordings {
    static W: OnceLock<Wordings> = OnceLock::new();
    W.get_or_init(|| {
        let mut by: HashMap<&str, Vec<(Vec<&str>, Meaning)>> = HashMap::new();
        for (w, m) in WORDINGS {
            let words: Vec<&str> = w.split(' ').collect();
            by.entry(words[0]).or_default().push((words, *m));
        }
        for v in by.values_mut() {
            v.sort_by_key(|(w, _)| std::cmp::Reverse(w.len()));
        }
        by
    })
}

/// Whether `w` is a filler word ([`FILLERS`]).
fn filler(w: &str) -> bool {
    static F: OnceLock<HashSet<&'static str>> = OnceLock::new();
    F.get_or_init(|| FILLERS.iter().copied().collect())
        .contains(w)
}

struct Parser<'a> {
    tokens: &'a [String],
    classes: &'a [ClassWords],
    ignored: Vec<String>,
}

/// A noun found at a token: (class key or None for "one", plural, tokens used).
type Noun = (Option<String>, bool, usize);

impl Parser<'_> {
    fn word(&self, i: usize) -> Option<&str> {
        self.tokens.get(i).map(String::as_str)
    }

    /// The longest class (or "one") whose words start at `i`.
    fn noun_at(&self, i: usize) -> Option<Noun> {
        let mut best: Option<Noun> = None;
        for c in self.classes {
            for (words, &plural) in c.words.iter().zip(&c.plural) {
                let n = words.len();
                let fits = n > 0
                    && self.tokens.len() >= i + n
                    && self.tokens[i..i + n].iter().zip(words).all(|(a, b)| a == b);
                // The longest wins; of two as long, the class's own name over a plural form
                // ("trees" is the class "trees" when the scene has one, not "tree"s).
                let better = best
                    .as_ref()
                    .is_none_or(|b| n > b.2 || (n == b.2 && b.1 && !plural));
                if fits && better {
                    best = Some((Some(c.key.clone()), plural, n));
                }
            }
        }
        best.or_else(|| {
            let w = self.word(i)?;
            ANY.contains(&w).then(|| (None, ANY_PLURAL.contains(&w), 1))
        })
    }

    /// Whether a noun starts at or after `i`, before the next wording.
    fn noun_follows(&self, i: usize) -> bool {
        (i..self.tokens.len())
            .take_while(|&k| self.wording_at(k).is_none())
            .any(|k| self.noun_at(k).is_some())
    }

    /// The longest wording that starts at `i`, and its length in words.
    fn wording_at(&self, i: usize) -> Option<(Meaning, usize)> {
        let first = self.tokens.get(i)?;
        wordings().get(first.as_str())?.iter().find_map(|(w, m)| {
            let n = w.len();
            (self.tokens.len() >= i + n
                && self.tokens[i..i + n]
                    .iter()
                    .zip(w)
                    .all(|(a, b)| a.as_str() == *b))
            .then_some((*m, n))
        })
    }

    fn is_person(&self, i: usize) -> Option<Person> {
        let w = self.word(i)?;
        PEOPLE.iter().find(|(p, _)| *p == w).map(|(_, who)| *who)
    }

    /// A phrase starting at or after `i`: optional words before the noun, the noun, and (up to
    /// `depth`) its qualifiers. Returns the phrase and the index after it; None when no noun
    /// comes before a wording or the end.
    fn phrase(&mut self, mut i: usize, depth: usize) -> Option<(Phrase, usize)> {
        let mut pre: Vec<&str> = Vec::new();
        let start = i;
        let noun = loop {
            if i >= self.tokens.len() {
                return None;
            }
            if let Some(n) = self.noun_at(i) {
                // A request word that is also a class ("hand me the cup", "can you ..."): the
                // noun only when no other noun follows.
                let request = filler(self.tokens[i].as_str());
                if !(request && self.noun_follows(i + n.2)) {
                    break n;
                }
            }
            if depth > 0 && self.wording_at(i).is_some() && i > start {
                return None;
            }
            pre.push(self.tokens[i].as_str());
            i += 1;
        };
        let (class, plural, len) = noun;
        i += len;
        let mut phrase = Phrase {
            class,
            plural,
            qualifiers: Vec::new(),
        };
        let pre: Vec<String> = pre.iter().map(|w| w.to_string()).collect();
        let ordinal = self.before_noun(&pre, &mut phrase);
        i = self.qualifiers(i, depth, &mut phrase, ordinal);
        Some((phrase, i))
    }

    /// The words before the noun: places, ordinals and "nearest"; the rest is ignored (a
    /// filler silently). Returns a rank said by an ordinal, for a "from the left" after it.
    fn before_noun(&mut self, pre: &[String], phrase: &mut Phrase) -> Option<(usize, bool)> {
        let mut ordinal: Option<(usize, bool)> = None;
        for w in pre {
            let w = w.as_str();
            if let Some(&(_, axis, from_end, rank)) = PLACE_WORDS.iter().find(|p| p.0 == w) {
                // "the second biggest cup", "the third leftmost cup": the ordinal's rank.
                let rank = match (rank, ordinal) {
                    (Some(_), Some((r, false))) => {
                        ordinal = None;
                        Some(r)
                    }
                    _ => rank,
                };
                phrase.qualifiers.push(match rank {
                    Some(rank) => Qualifier::Position(
                        Position {
                            axis,
                            from_end,
                            rank,
                        },
                        None,
                    ),
                    None => Qualifier::Middle(axis),
                });
            } else if let Some(&(_, rank)) = RANK_WORDS.iter().find(|p| p.0 == w) {
                ordinal = Some((rank, false));
            } else if LAST.contains(&w) {
                ordinal = Some((0, true));
            } else if NEAR_WORDS.contains(&w) {
                phrase
                    .qualifiers
                    .push(Qualifier::Nearest(Landmark::Person(Person::Speaker)));
            } else if FAR_WORDS.contains(&w) {
                phrase
                    .qualifiers
                    .push(Qualifier::Farthest(Landmark::Person(Person::Speaker)));
            } else if w.parse::<f64>().is_ok() || !filler(w) {
                self.ignored.push(w.to_string());
            }
        }
        ordinal
    }

    /// Qualifiers after a noun, from `i`, until the end or (in a reference phrase) an "and".
    fn qualifiers(
        &mut self,
        mut i: usize,
        depth: usize,
        phrase: &mut Phrase,
        mut ordinal: Option<(usize, bool)>,
    ) -> usize {
        while i < self.tokens.len() {
            if self.word(i) == Some("and") {
                if depth > 0 {
                    return i;
                }
                i += 1;
                continue;
            }
            match self.wording_at(i) {
                Some((Meaning::Place(axis, from_end, rank, who), n)) => {
                    let q = match (rank, ordinal.take()) {
                        // "the last cup on the right": rank 0 from that end.
                        (Some(_), Some((r, true))) => Position {
                            axis,
                            from_end,
                            rank: r,
                        },
                        (Some(_), Some((r, false))) => Position {
                            axis,
                            from_end,
                            rank: r,
                        },
                        (Some(rank), None) => Position {
                            axis,
                            from_end,
                            rank,
                        },
                        (None, _) => {
                            phrase.qualifiers.push(Qualifier::Middle(axis));
                            i += n;
                            continue;
                        }
                    };
                    phrase.qualifiers.push(Qualifier::Position(q, who));
                    i += n;
                }
                Some((Meaning::From(axis, from_end, who), n)) => {
                    let rank = ordinal.take().map_or(0, |(r, _)| r);
                    let q = Position {
                        axis,
                        from_end,
                        rank,
                    };
                    phrase.qualifiers.push(Qualifier::Position(q, who));
                    i += n;
                }
                Some((m, n)) if depth < MAX_DEPTH => {
                    i = self.relational(i + n, m, depth, phrase);
                }
                _ => {
                    let w = self.tokens[i].as_str();
                    if !filler(w) {
                        self.ignored.push(w.to_string());
                    }
                    i += 1;
                }
            }
        }
        if let Some((rank, last)) = ordinal {
            // "the third cup", "the last cup": counted along the row, from the left.
            let q = Position {
                axis: Axis::X,
                from_end: last,
                rank,
            };
            phrase.qualifiers.push(Qualifier::Position(q, None));
        }
        i
    }

    /// What follows a relation, proximity or "between" wording at `i` (after the wording).
    fn relational(&mut self, mut i: usize, m: Meaning, depth: usize, phrase: &mut Phrase) -> usize {
        // Several relations to one reference: "behind and to the left of the book".
        let mut relations: Vec<Relation> = Vec::new();
        if let Meaning::Relation(r) = m {
            relations.push(r);
            while self.word(i) == Some("and") {
                match self.wording_at(i + 1) {
                    Some((Meaning::Relation(r2), n)) => {
                        relations.push(r2);
                        i += 1 + n;
                    }
                    _ => break,
                }
            }
        }
        // "nearest to me", "closest to you".
        let person = (i..i + 2).find_map(|k| self.is_person(k).map(|p| (p, k)));
        if let (Meaning::Nearest | Meaning::Farthest, Some((who, k))) = (m, person) {
            if (i..k).all(|j| filler(self.tokens[j].as_str())) {
                let l = Landmark::Person(who);
                phrase.qualifiers.push(if m == Meaning::Nearest {
                    Qualifier::Nearest(l)
                } else {
                    Qualifier::Farthest(l)
                });
                return k + 1;
            }
        }
        let Some((first, mut j)) = self.phrase(i, depth + 1) else {
            // No noun of the scene after the wording: the next word that is not a filler is
            // the noun heard ("next to the mug"), a class the scene does not have.
            let Some(k) = (i..self.tokens.len()).find(|&k| !filler(self.tokens[k].as_str())) else {
                // Nothing after a relation ("the cup on the left of"): its side, as a
                // position among the class.
                if let [r] = relations[..] {
                    phrase
                        .qualifiers
                        .push(Qualifier::Position(side_of(r), None));
                }
                return i;
            };
            let noun = Phrase {
                class: Some(self.tokens[k].clone()),
                plural: false,
                qualifiers: Vec::new(),
            };
            phrase.qualifiers.push(match m {
                Meaning::Relation(_) => Qualifier::Relations {
                    relations,
                    reference: Box::new(noun),
                },
                Meaning::Farthest => Qualifier::Farthest(Landmark::Object(Box::new(noun))),
                Meaning::Between => Qualifier::Between(Box::new(noun.clone()), Box::new(noun)),
                _ => Qualifier::Nearest(Landmark::Object(Box::new(noun))),
            });
            return k + 1;
        };
        let q = match m {
            Meaning::Relation(_) => Qualifier::Relations {
                relations,
                reference: Box::new(first),
            },
            Meaning::Nearest => Qualifier::Nearest(Landmark::Object(Box::new(first))),
            Meaning::Farthest => Qualifier::Farthest(Landmark::Object(Box::new(first))),
            Meaning::Between => {
                if self.word(j) == Some("and") {
                    if let Some((second, k)) = self.phrase(j + 1, depth + 1) {
                        j = k;
                        phrase
                            .qualifiers
                            .push(Qualifier::Between(Box::new(first), Box::new(second)));
                        return j;
                    }
                }
                // "between the cups": one phrase for both ends.
                Qualifier::Between(Box::new(first.clone()), Box::new(first))
            }
            _ => return j,
        };
        phrase.qualifiers.push(q);
        j
    }
}

/// The extreme position on the side a relation points to (its reference left unsaid).
fn side_of(r: Relation) -> Position {
    let (axis, from_end) = match r {
        Relation::LeftOf => (Axis::X, false),
        Relation::RightOf => (Axis::X, true),
        Relation::OnTopOf => (Axis::Y, false),
        Relation::AtBottomOf => (Axis::Y, true),
        Relation::InFrontOf => (Axis::Depth, false),
        Relation::Behind => (Axis::Depth, true),
    };
    Position {
        axis,
        from_end,
        rank: 0,
    }
}

/// Parses `text` for a scene whose classes have the keys `keys` (see the module docs).
pub fn parse(text: &str, keys: &[&str]) -> Parsed {
    let truncated = text.chars().count() > MAX_UTTERANCE_CHARS;
    let cut: String = text.chars().take(MAX_UTTERANCE_CHARS).collect();
    let normal = normalise_text(&cut).replace("'s", "").replace('\'', "");
    let tokens = split(&normal);
    let classes = classes_of(keys);
    let mut p = Parser {
        tokens: &tokens,
        classes: &classes,
        ignored: Vec::new(),
    };
    match p.phrase(0, 0) {
        Some((phrase, _)) => Parsed {
            phrase,
            known: true,
            heard_object: true,
            ignored: p.ignored,
            truncated,
        },
        None => {
            // No noun of the scene: the noun heard is the last word that is neither a filler
            // nor part of a wording (for "I don't see a mug").
            let noun = guess_noun(&tokens);
            let mut ignored: Vec<String> = tokens
                .iter()
                .filter(|w| !filler(w.as_str()) && Some(*w) != noun.as_ref())
                .cloned()
                .collect();
            ignored.dedup();
            Parsed {
                phrase: Phrase {
                    class: noun.clone(),
                    plural: false,
                    qualifiers: Vec::new(),
                },
                known: false,
                heard_object: noun.is_some(),
                ignored,
                truncated,
            }
        }
    }
}

/// The noun of an utterance that names no class of the scene: the last word before the first
/// wording (or of all) that is not a filler, a place word or a number.
fn guess_noun(tokens: &[String]) -> Option<String> {
    let parser = Parser {
        tokens,
        classes: &[],
        ignored: Vec::new(),
    };
    let end = (0..tokens.len())
        .find(|&i| parser.wording_at(i).is_some())
        .unwrap_or(tokens.len());
    tokens[..end]
        .iter()
        .rev()
        .find(|w| {
            let w = w.as_str();
            !filler(w)
                && !PLACE_WORDS.iter().any(|p| p.0 == w)
                && !RANK_WORDS.iter().any(|p| p.0 == w)
                && !LAST.contains(&w)
                && w.chars().any(char::is_alphabetic)
        })
        .cloned()
}

#[cfg(test)]
mod tests;
