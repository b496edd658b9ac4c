//! The parser's tests: every kind of phrase people say.

use super::*;
use crate::grammar::spelling::closest_label;

const KEYS: &[&str] = &["cup", "book", "laptop", "wine glass", "banana"];

fn p(text: &str) -> Parsed {
    parse(text, KEYS)
}

fn pos(axis: Axis, from_end: bool, rank: usize) -> Qualifier {
    let p = Position {
        axis,
        from_end,
        rank,
    };
    Qualifier::Position(p, None)
}

#[test]
fn the_phrase_inside_an_utterance() {
    let r = p("Please give me the RED cup next to the laptop?");
    assert_eq!(r.phrase.class.as_deref(), Some("cup"));
    assert_eq!(r.ignored, vec!["red"]);
    assert_eq!(
        r.phrase.qualifiers,
        vec![Qualifier::Nearest(Landmark::Object(Box::new(Phrase::of(
            "laptop",
            vec![]
        ))))]
    );
    assert!(p("cup").known && p("cup").phrase.qualifiers.is_empty());
    assert!(p("the cups").phrase.plural);
    assert_eq!(
        p("that wine glass").phrase.class.as_deref(),
        Some("wine glass")
    );
    assert_eq!(p("this one on the left").phrase.class, None);
    // Labels that are request words, or another label's plural.
    let keys = ["hand", "cup", "tree", "trees", "can"];
    let of = |t: &str| parse(t, &keys).phrase.class;
    assert_eq!(of("hand me the cup").as_deref(), Some("cup"));
    assert_eq!(of("hand me the hand").as_deref(), Some("hand"));
    assert_eq!(of("can you pass the can").as_deref(), Some("can"));
    assert_eq!(of("the cup next to the hand").as_deref(), Some("cup"));
    assert_eq!(of("the trees").as_deref(), Some("trees"));
    assert!(parse("the trees", &["tree"]).phrase.plural);
}

#[test]
fn positions_in_every_wording() {
    let left = vec![pos(Axis::X, false, 0)];
    for t in [
        "the left cup",
        "the cup on the left",
        "the leftmost cup",
        "the cup on the far left",
        "left cup",
        "the first cup",
    ] {
        assert_eq!(p(t).phrase.qualifiers, left, "{t}");
    }
    assert_eq!(
        p("the second cup from the left").phrase.qualifiers,
        vec![pos(Axis::X, false, 1)]
    );
    assert_eq!(
        p("the 2nd cup from the right").phrase.qualifiers,
        vec![pos(Axis::X, true, 1)]
    );
    assert_eq!(
        p("the last cup on the right").phrase.qualifiers,
        vec![pos(Axis::X, true, 0)]
    );
    assert_eq!(
        p("the third cup").phrase.qualifiers,
        vec![pos(Axis::X, false, 2)]
    );
    assert_eq!(
        p("the back cup").phrase.qualifiers,
        vec![pos(Axis::Depth, true, 0)]
    );
    assert_eq!(
        p("the cup at the top").phrase.qualifiers,
        vec![pos(Axis::Y, false, 0)]
    );
    for t in ["the middle cup", "the one in the middle", "the centre cup"] {
        assert_eq!(
            p(t).phrase.qualifiers,
            vec![Qualifier::Middle(Axis::X)],
            "{t}"
        );
    }
    for (t, want) in [
        ("the big cup", pos(Axis::Size, true, 0)),
        ("the largest cup", pos(Axis::Size, true, 0)),
        ("the little cup", pos(Axis::Size, false, 0)),
        ("the second biggest cup", pos(Axis::Size, true, 1)),
    ] {
        assert_eq!(p(t).phrase.qualifiers, vec![want], "{t}");
    }
    let mine = p("the cup on my left");
    assert!(matches!(
        mine.phrase.qualifiers[0],
        Qualifier::Position(_, Some(Person::Speaker))
    ));
}

#[test]
fn relations_and_nested_references() {
    let r = p("the cup left of the book on the right");
    let Qualifier::Relations {
        relations,
        reference,
    } = &r.phrase.qualifiers[0]
    else {
        panic!("{r:?}")
    };
    assert_eq!(relations, &vec![Relation::LeftOf]);
    assert_eq!(reference.qualifiers, vec![pos(Axis::X, true, 0)]);
    let k = p("the cup behind and to the left of the book");
    assert!(
        matches!(&k.phrase.qualifiers[0], Qualifier::Relations { relations, .. }
        if relations == &vec![Relation::Behind, Relation::LeftOf])
    );
    let two = p("the cup to the left of the book and behind the laptop");
    assert_eq!(two.phrase.qualifiers.len(), 2);
    for (text, r) in [
        ("the cup above the book", Relation::OnTopOf),
        ("the cup under the book", Relation::AtBottomOf),
        ("the cup before the book", Relation::InFrontOf),
        ("the cup at the back of the book", Relation::Behind),
        ("the cup left to the book", Relation::LeftOf),
        ("the cup on the book", Relation::OnTopOf),
    ] {
        assert!(
            matches!(&p(text).phrase.qualifiers[0], Qualifier::Relations { relations, .. } if relations == &vec![r]),
            "{text}"
        );
    }
    let b = p("the cup between the book and the laptop");
    assert!(matches!(&b.phrase.qualifiers[0], Qualifier::Between(a, c)
        if a.class.as_deref() == Some("book") && c.class.as_deref() == Some("laptop")));
    assert_eq!(
        p("the cup nearest to you").phrase.qualifiers,
        vec![Qualifier::Nearest(Landmark::Person(Person::Addressee))]
    );
    assert!(matches!(
        &p("the cup far from the book").phrase.qualifiers[0],
        Qualifier::Farthest(_)
    ));
}

#[test]
fn any_text_gives_an_answer() {
    let none = p("mug");
    assert!(!none.known && none.phrase.class.as_deref() == Some("mug"));
    assert_eq!(closest_label("cups", KEYS), Some("cup"));
    assert_eq!(closest_label("mug", KEYS), None);
    for t in [
        "",
        "   ",
        "\u{0}\u{1}",
        "日本語のテキスト",
        "the the the of of",
        "left of",
    ] {
        let r = p(t);
        assert!(r.phrase.qualifiers.len() <= 1, "{t}: {r:?}");
    }
    let long = "cup ".repeat(1000);
    assert!(p(&long).truncated);
}
