//! The words of an expression's parts: the one place they are put together.
//!
//! | form | words |
//! |---|---|
//! | type | "the cup" |
//! | position | "the left cup", "the middle cup", "the leftmost cup", "the cup on the left", "the second cup from the top"; sizes: "the big cup", "the smallest cup" |
//! | relation | "the cup to the left of the book", "the cup behind the left book" (a qualified reference) |
//! | relations | "the cup to the left of the book and behind the plate"; KRREG's "the cup behind and to the left of the book" |
//! | next to | "the cup next to the book" |
//! | between | "the cup between the book and the plate" |
//! | to you | "the cup nearest to you", "the cup farthest from you" |
//!
//! Sides are the view's: "left" and "right" (or "your left" when `personal`), "top" and
//! "bottom" (in the table layout "back" and "front"), and "front" and "back" along depth.

use super::{Axis, Form, Landmark, Layout, Person, Phrase, Position, Qualifier, Style, View};
use crate::relation::Relation;

/// Where the words find each object's label (the scene implements it).
pub trait Labels {
    /// Object `i`'s label as said.
    fn label(&self, i: usize) -> &str;
}

/// What an expression says, by part (in the frame of the view it is said from).
#[derive(Clone, Copy, Debug)]
pub struct Parts<'a> {
    pub target: usize,
    pub form: Form,
    pub position: Option<Position>,
    pub style: Style,
    pub relations: &'a [Relation],
    pub references: &'a [usize],
    /// A qualifier for each reference that needs one to be clear ("the left banana").
    pub qualifiers: &'a [Option<(Position, Style)>],
    /// For "to you": nearest (true) or farthest (false).
    pub nearest: Option<bool>,
}

/// Where the words go: a `String`, or a [`WordCount`] that keeps only how many there are.
trait Out {
    fn push_str(&mut self, s: &str);
    fn push(&mut self, c: char);
}

impl Out for String {
    fn push_str(&mut self, s: &str) {
        String::push_str(self, s)
    }
    fn push(&mut self, c: char) {
        String::push(self, c)
    }
}

/// The words' spaces counted, not kept: the words are one more (they are joined by single
/// spaces).
#[derive(Default)]
struct WordCount {
    spaces: usize,
}

impl WordCount {
    fn words(&self) -> usize {
        self.spaces + 1
    }
}

impl Out for WordCount {
    fn push_str(&mut self, s: &str) {
        self.spaces += s.bytes().filter(|&b| b == b' ').count();
    }
    fn push(&mut self, c: char) {
        self.spaces += usize::from(c == ' ');
    }
}

/// The side word of a position: "left", "top", "back", ...
pub fn side(p: Position, view: View) -> &'static str {
    match (p.axis, p.from_end, view.layout) {
        (Axis::X, false, _) => "left",
        (Axis::X, true, _) => "right",
        (Axis::Y, false, Layout::Image) => "top",
        (Axis::Y, true, Layout::Image) => "bottom",
        (Axis::Y, false, Layout::Table) | (Axis::Depth, true, _) => "back",
        (Axis::Y, true, Layout::Table) | (Axis::Depth, false, _) => "front",
        (Axis::Size, false, _) => "small",
        (Axis::Size, true, _) => "big",
    }
}

/// Appends each of `parts` to `out`.
fn push(out: &mut impl Out, parts: &[&str]) {
    for p in parts {
        out.push_str(p);
    }
}

/// "biggest", "smallest", "leftmost", "frontmost": the extreme one of more than two.
fn push_superlative(out: &mut impl Out, p: Position, view: View) {
    match (p.axis, p.from_end) {
        (Axis::Size, true) => out.push_str("biggest"),
        (Axis::Size, false) => out.push_str("smallest"),
        _ => push(out, &[side(p, view), "most"]),
    }
}

fn superlative(p: Position, view: View) -> String {
    let mut s = String::new();
    push_superlative(&mut s, p, view);
    s
}

/// The words of a position after the label: "on the left", "on your left", "at the top",
/// "from the back" (with the ordinal before the label).
fn push_trailing(out: &mut impl Out, p: Position, view: View) {
    let s = side(p, view);
    let whose = if view.personal && p.axis == Axis::X {
        "your"
    } else {
        "the"
    };
    match (p.rank, p.axis) {
        (0, Axis::X) => push(out, &["on ", whose, " ", s]),
        (0, _) => push(out, &["at the ", s]),
        _ => push(out, &["from ", whose, " ", s]),
    }
}

/// The adjective of a position: "left", "leftmost", "middle".
fn push_adjective(out: &mut impl Out, p: Position, style: Style, view: View) {
    match style {
        Style::Middle => out.push_str("middle"),
        Style::Adjective => out.push_str(side(p, view)),
        Style::Trailing | Style::Superlative => push_superlative(out, p, view),
    }
}

/// A noun phrase for object `i` of `labels`, with a position: "the left cup", "the second cup
/// from the left", "the cup on the left".
fn push_placed(
    out: &mut impl Out,
    labels: &impl Labels,
    i: usize,
    p: Position,
    style: Style,
    view: View,
) {
    let label = labels.label(i);
    let personal_x = view.personal && p.axis == Axis::X;
    match (style, p.ordinal()) {
        (Style::Middle, _) => push(out, &["the middle ", label]),
        // Sizes go before the label: "the big cup", "the second biggest cup".
        (_, Some(nth)) if p.axis == Axis::Size => {
            push(out, &["the ", nth, " "]);
            push_superlative(out, p, view);
            push(out, &[" ", label]);
        }
        (Style::Trailing, None) if p.axis == Axis::Size => {
            out.push_str("the ");
            push_superlative(out, p, view);
            push(out, &[" ", label]);
        }
        (Style::Adjective | Style::Superlative, None) if !personal_x => {
            out.push_str("the ");
            push_adjective(out, p, style, view);
            push(out, &[" ", label]);
        }
        (_, Some(nth)) => {
            push(out, &["the ", nth, " ", label, " "]);
            push_trailing(out, p, view);
        }
        (_, None) => {
            push(out, &["the ", label, " "]);
            push_trailing(out, p, view);
        }
    }
}

/// A reference noun phrase: "the book", or with its qualifier "the left book", "the leftmost
/// book", "the middle book" (a reference's qualifier always goes before its label, so that it
/// cannot be heard as the target's).
fn push_reference(
    out: &mut impl Out,
    labels: &impl Labels,
    v: usize,
    q: Option<(Position, Style)>,
    view: View,
) {
    out.push_str("the ");
    if let Some((p, style)) = q {
        push_adjective(out, p, style, view);
        out.push(' ');
    }
    out.push_str(labels.label(v));
}

/// The words for `parts`, said from `view`.
pub fn words(labels: &impl Labels, parts: &Parts<'_>, view: View) -> String {
    let mut out = String::with_capacity(64);
    write(&mut out, labels, parts, view);
    out
}

/// How many words [`words`] gives, counted as they would be written (no text made).
pub fn word_count(labels: &impl Labels, parts: &Parts<'_>, view: View) -> usize {
    let mut out = WordCount::default();
    write(&mut out, labels, parts, view);
    out.words()
}

/// The words for `parts`, said from `view`, into `o`.
fn write<O: Out>(o: &mut O, labels: &impl Labels, parts: &Parts<'_>, view: View) {
    let label = labels.label(parts.target);
    let refs = parts.references;
    let q = |k: usize| parts.qualifiers.get(k).copied().flatten();
    let r = |out: &mut O, k: usize| push_reference(out, labels, refs[k], q(k), view);
    match (parts.form, parts.position, refs) {
        (Form::Position, Some(p), _) => push_placed(o, labels, parts.target, p, parts.style, view),
        (Form::ToYou, ..) => match parts.nearest {
            Some(false) => push(o, &["the ", label, " farthest from you"]),
            _ => push(o, &["the ", label, " nearest to you"]),
        },
        (Form::NextTo, _, [_, ..]) => {
            push(o, &["the ", label, " next to "]);
            r(o, 0);
        }
        (Form::Between, _, [_, _, ..]) => {
            push(o, &["the ", label, " between "]);
            r(o, 0);
            o.push_str(" and ");
            r(o, 1);
        }
        (_, _, []) => push(o, &["the ", label]),
        // KRREG's "behind and to the left of the book": several relations, one reference.
        (_, _, [_]) => {
            push(o, &["the ", label, " "]);
            for (k, rel) in parts.relations.iter().enumerate() {
                push(o, &[if k == 0 { "" } else { " and " }, rel.phrase()]);
            }
            o.push(' ');
            r(o, 0);
        }
        _ => {
            push(o, &["the ", label, " "]);
            for (k, rel) in parts.relations.iter().enumerate() {
                push(o, &[if k == 0 { "" } else { " and " }, rel.phrase(), " "]);
                r(o, k);
            }
        }
    }
}

/// The words of a heard phrase, as said back ("the cup behind the left book"): `label` gives
/// a class key's label (None: "one"); sides are `layout`'s. Used to repeat what was understood.
pub fn phrase(p: &Phrase, label: &dyn Fn(Option<&str>) -> String, layout: Layout) -> String {
    let view = View {
        layout,
        ..View::default()
    };
    let mut noun = label(p.class.as_deref());
    if p.plural {
        noun = super::lexicon::plurals(&noun).swap_remove(0);
    }
    let mut before: Vec<String> = Vec::new();
    let mut after: Vec<String> = Vec::new();
    let whose = |who: Option<Person>| match who {
        Some(Person::Speaker) => "my",
        Some(Person::Addressee) => "your",
        None => "the",
    };
    for q in &p.qualifiers {
        match q {
            Qualifier::Position(pos, who) => {
                let s = side(*pos, view);
                if pos.axis == Axis::Size {
                    if let Some(nth) = pos.ordinal() {
                        before.push(nth.to_string());
                    }
                    before.push(superlative(*pos, view));
                } else if let Some(nth) = pos.ordinal() {
                    before.push(nth.to_string());
                    after.push(format!("from {} {s}", whose(*who)));
                } else if pos.axis == Axis::X || who.is_some() {
                    after.push(format!("on {} {s}", whose(*who)));
                } else {
                    after.push(format!("at the {s}"));
                }
            }
            Qualifier::Middle(_) => before.push("middle".to_string()),
            Qualifier::Relations {
                relations,
                reference,
            } => {
                let said: Vec<&str> = relations.iter().map(|r| r.phrase()).collect();
                after.push(format!(
                    "{} {}",
                    said.join(" and "),
                    phrase(reference, label, layout)
                ));
            }
            Qualifier::Nearest(l) | Qualifier::Farthest(l) => {
                let near = matches!(q, Qualifier::Nearest(_));
                after.push(match (l, near) {
                    (Landmark::Object(o), true) => format!("next to {}", phrase(o, label, layout)),
                    (Landmark::Object(o), false) => {
                        format!("far from {}", phrase(o, label, layout))
                    }
                    (Landmark::Person(who), true) => {
                        format!("nearest to {}", person_word(*who))
                    }
                    (Landmark::Person(who), false) => {
                        format!("farthest from {}", person_word(*who))
                    }
                });
            }
            Qualifier::Between(a, b) => after.push(format!(
                "between {} and {}",
                phrase(a, label, layout),
                phrase(b, label, layout)
            )),
        }
    }
    let mut words = vec!["the".to_string()];
    words.extend(before);
    words.push(noun);
    words.extend(after);
    words.join(" ")
}

fn person_word(who: Person) -> &'static str {
    match who {
        Person::Speaker => "me",
        Person::Addressee => "you",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct L;
    impl Labels for L {
        fn label(&self, i: usize) -> &str {
            ["cup", "book", "plate", "banana"][i]
        }
    }

    fn parts<'a>(form: Form, refs: &'a [usize], rels: &'a [Relation]) -> Parts<'a> {
        Parts {
            target: 0,
            form,
            position: None,
            style: Style::Trailing,
            relations: rels,
            references: refs,
            qualifiers: &[],
            nearest: None,
        }
    }

    #[test]
    fn words_counted_are_the_words_made() {
        // Labels of one and of two words.
        struct Two;
        impl Labels for Two {
            fn label(&self, i: usize) -> &str {
                ["traffic light", "book", "wine glass", "cup"][i]
            }
        }
        let views = [
            View::default(),
            View {
                layout: Layout::Table,
                ..View::default()
            },
            View {
                personal: true,
                ..View::default()
            },
        ];
        let mut checked = 0;
        for v in views {
            for axis in [Axis::X, Axis::Y, Axis::Depth, Axis::Size] {
                for (from_end, rank) in [(false, 0), (true, 0), (false, 1), (true, 2)] {
                    let at = Position {
                        axis,
                        from_end,
                        rank,
                    };
                    let q = [Some((at, Style::Adjective)), None];
                    for style in [
                        Style::Adjective,
                        Style::Middle,
                        Style::Trailing,
                        Style::Superlative,
                    ] {
                        let rels = [Relation::LeftOf, Relation::Behind];
                        let all = [
                            Parts {
                                position: Some(at),
                                style,
                                ..parts(Form::Position, &[], &[])
                            },
                            Parts {
                                qualifiers: &q,
                                ..parts(Form::Relation, &[2], &rels[..1])
                            },
                            parts(Form::Relations, &[2], &rels),
                            Parts {
                                qualifiers: &q,
                                ..parts(Form::Relations, &[2, 3], &rels)
                            },
                            parts(Form::NextTo, &[1], &[]),
                            Parts {
                                qualifiers: &q,
                                ..parts(Form::Between, &[2, 3], &[])
                            },
                            parts(Form::ToYou, &[], &[]),
                            parts(Form::Type, &[], &[]),
                        ];
                        for p in &all {
                            let made = words(&Two, p, v);
                            assert_eq!(word_count(&Two, p, v), made.split(' ').count(), "{made}");
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert_eq!(checked, 3 * 4 * 4 * 4 * 8);
    }

    #[test]
    fn every_form_in_words() {
        let v = View::default();
        let pos = |axis, from_end, rank| Position {
            axis,
            from_end,
            rank,
        };
        let p = |position, style| Parts {
            position: Some(position),
            style,
            ..parts(Form::Position, &[], &[])
        };
        assert_eq!(
            words(&L, &p(pos(Axis::X, false, 0), Style::Adjective), v),
            "the left cup"
        );
        assert_eq!(
            words(&L, &p(pos(Axis::X, false, 1), Style::Middle), v),
            "the middle cup"
        );
        assert_eq!(
            words(&L, &p(pos(Axis::Y, true, 1), Style::Trailing), v),
            "the second cup from the bottom"
        );
        let table = View {
            layout: Layout::Table,
            ..v
        };
        assert_eq!(
            words(&L, &p(pos(Axis::Y, false, 0), Style::Trailing), table),
            "the cup at the back"
        );
        assert_eq!(
            words(&L, &p(pos(Axis::Depth, false, 0), Style::Adjective), v),
            "the front cup"
        );
        let mine = View {
            personal: true,
            ..v
        };
        assert_eq!(
            words(&L, &p(pos(Axis::X, false, 0), Style::Adjective), mine),
            "the cup on your left"
        );
        let q = [Some((pos(Axis::X, true, 0), Style::Adjective))];
        let rel = Parts {
            qualifiers: &q,
            ..parts(Form::Relation, &[3], &[Relation::LeftOf])
        };
        assert_eq!(
            words(&L, &rel, v),
            "the cup to the left of the right banana"
        );
        assert_eq!(
            words(&L, &parts(Form::NextTo, &[1], &[]), v),
            "the cup next to the book"
        );
        assert_eq!(
            words(&L, &parts(Form::Between, &[1, 2], &[]), v),
            "the cup between the book and the plate"
        );
        let far = Parts {
            nearest: Some(false),
            ..parts(Form::ToYou, &[], &[])
        };
        assert_eq!(words(&L, &far, v), "the cup farthest from you");
        assert_eq!(
            words(
                &L,
                &parts(Form::Relations, &[1], &[Relation::Behind, Relation::LeftOf]),
                v
            ),
            "the cup behind and to the left of the book"
        );
        assert_eq!(
            words(
                &L,
                &parts(
                    Form::Relations,
                    &[1, 2],
                    &[Relation::LeftOf, Relation::Behind]
                ),
                v
            ),
            "the cup to the left of the book and behind the plate"
        );
    }

    #[test]
    fn a_heard_phrase_is_said_back_plainly() {
        use crate::grammar::parse::parse;
        let keys = ["cup", "book", "laptop"];
        let back = |t: &str| {
            let p = parse(t, &keys).phrase;
            phrase(&p, &|k| k.unwrap_or("one").to_string(), Layout::Image)
        };
        assert_eq!(
            back("please hand me the red cup behind the laptop!"),
            "the cup behind the laptop"
        );
        assert_eq!(
            back("the 2nd cup from the left"),
            "the second cup from the left"
        );
        assert_eq!(
            back("the cups next to the book on my left"),
            "the cups next to the book on my left"
        );
        assert_eq!(back("the middle one"), "the middle one");
        assert_eq!(back("the cup closest to you"), "the cup nearest to you");
        assert_eq!(
            back("the cup between the laptop and the book"),
            "the cup between the laptop and the book"
        );
    }
}
