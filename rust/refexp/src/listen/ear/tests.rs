use super::*;
use crate::grammar::parse::parse;
use crate::grammar::Position;
use crate::nets::testnet::{scene, RuleNet};

fn ear<'a>(s: &'a Scene, frame: Frame) -> Ear<'a, RuleNet> {
    Ear::new(
        Some(&RuleNet),
        s,
        Hearing {
            sigma: 0.3,
            min_lead: 0.1,
            frame,
            layout: Layout::Image,
            voice: Voice::Person,
        },
    )
}

fn table() -> Scene {
    // Two bananas (left, right), a cup left of the right banana, a book.
    scene(
        &[
            [0.05, 0.40, 0.10, 0.10],
            [0.80, 0.40, 0.10, 0.10],
            [0.62, 0.42, 0.08, 0.08],
            [0.35, 0.70, 0.20, 0.15],
        ],
        &["banana", "banana", "cup", "book"],
    )
}

fn heard(s: &Scene, text: &str, frame: Frame) -> Answer {
    let keys: Vec<&str> = s.names().iter().map(|n| &**n).collect();
    let e = ear(s, frame);
    e.answer(&parse(text, &keys), false)
}

#[test]
fn what_people_say_is_resolved_or_explained() {
    let s = table();
    let at = |t: &str| heard(&s, t, Frame::Camera);
    assert_eq!(at("the left banana").resolution.referent, Some(0));
    assert_eq!(
        at("hand me the banana on the right please")
            .resolution
            .referent,
        Some(1)
    );
    assert_eq!(
        at("the banana next to the cup").resolution.referent,
        Some(1)
    );
    assert_eq!(at("the banana").reason, Some(Reason::Ambiguous));
    assert_eq!(at("the bananas").reason, Some(Reason::Ambiguous));
    assert_eq!(at("the cup").resolution.referent, Some(2));
    let mug = at("the mug");
    assert_eq!(
        (mug.reason, mug.missing.as_deref()),
        (Some(Reason::NotSeen), Some("mug"))
    );
    assert_eq!(at("hello").reason, Some(Reason::NoObject));
    let beside = at("the banana next to the mug");
    assert_eq!(
        (beside.reason, beside.missing.as_deref()),
        (Some(Reason::NotSeen), Some("mug"))
    );
    assert_eq!(at("").reason, Some(Reason::NoObject));
    // The reference's own qualifier first: the cup is left of the right banana.
    assert_eq!(
        at("the cup to the left of the banana on the right")
            .resolution
            .referent,
        Some(2)
    );
    // Facing the camera, the person's left is the image's right.
    assert_eq!(
        heard(&s, "the left banana", Frame::Facing)
            .resolution
            .referent,
        Some(1)
    );
    // "your left", said by that person, is the robot's: the camera's left.
    assert_eq!(
        heard(&s, "the banana on your left", Frame::Facing)
            .resolution
            .referent,
        Some(0)
    );
}

#[test]
fn own_words_heard_without_a_phrase_score_as_the_phrase() {
    // In the camera's frame, as the speaker hears its words: "the banana on the right"
    // is banana 1 there.
    let s = table();
    let e = ear(&s, Frame::Camera);
    let of = |key: &str, qualifiers| Phrase::of(key, qualifiers);
    let rel = |r: Relation, reference: Phrase| Qualifier::Relations {
        relations: vec![r],
        reference: Box::new(reference),
    };
    let right = Qualifier::Position(
        Position {
            axis: Axis::X,
            from_end: true,
            rank: 0,
        },
        None,
    );
    let bananas = e.class_members(s.class(0));
    // A reference alone in its class; one singled out by its position; two relations.
    type Case<'s> = (Phrase, &'s [usize], Vec<(&'s [Relation], usize)>);
    let cases: [Case; 3] = [
        (
            of("banana", vec![rel(Relation::LeftOf, of("cup", vec![]))]),
            bananas,
            vec![(&[Relation::LeftOf][..], 2)],
        ),
        (
            of(
                "cup",
                vec![rel(Relation::LeftOf, of("banana", vec![right]))],
            ),
            e.class_members(s.class(2)),
            vec![(&[Relation::LeftOf][..], 1)],
        ),
        (
            of(
                "banana",
                vec![
                    rel(Relation::RightOf, of("cup", vec![])),
                    rel(Relation::RightOf, of("book", vec![])),
                ],
            ),
            bananas,
            vec![(&[Relation::RightOf][..], 2), (&[Relation::RightOf][..], 3)],
        ),
    ];
    for (phrase, members, said) in &cases {
        let heard = e.hear(phrase);
        assert_eq!(e.hear_relations(members, said, true), heard, "{phrase:?}");
        let strict = e.hear_relations(members, said, false).strict;
        assert_eq!(strict, e.hear_strict(phrase), "{phrase:?}");
        assert!(heard.soft.iter().any(|x| x.1 > 0.0), "{phrase:?}");
        let class = s.class(members[0]);
        assert_eq!(e.hear_in(class, &phrase.qualifiers, true), heard);
    }
}
