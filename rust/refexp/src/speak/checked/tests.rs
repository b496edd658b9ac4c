//! The checked speaker's tests.

use super::*;
use crate::listen::{decide, Voice};
use crate::nets::testnet::{scene, RuleNet};

fn heard(e: &Expression, s: &Scene) -> Scores {
    let ear = Ear::new(
        Some(&RuleNet),
        s,
        Hearing {
            sigma: 0.3,
            min_lead: 0.2,
            frame: e.view.frame,
            layout: e.view.layout,
            voice: Voice::Robot,
        },
    );
    ear.hear(&e.phrase(s))
}

#[test]
fn a_unique_class_is_said_by_type() {
    let s = scene(
        &[[0.1, 0.1, 0.1, 0.1], [0.5, 0.1, 0.1, 0.1]],
        &["cup", "book"],
    );
    let e = describe(&RuleNet, &s, 0, &Options::default()).unwrap();
    assert_eq!(
        (e.text.as_str(), e.form, e.unique),
        ("the cup", Form::Type, true)
    );
}

#[test]
fn the_shortest_words_that_pass_and_every_unique_answer_resolves() {
    // Two cups: one left of the book, one right of it; a plate far below.
    let s = scene(
        &[
            [0.10, 0.30, 0.08, 0.10],
            [0.70, 0.30, 0.08, 0.10],
            [0.40, 0.28, 0.15, 0.15],
            [0.00, 0.80, 1.00, 0.15],
        ],
        &["cup", "cup", "book", "plate"],
    );
    let opts = Options::default();
    let texts: Vec<String> = (0..2)
        .map(|t| describe(&RuleNet, &s, t, &opts).unwrap().text)
        .collect();
    assert_eq!(texts, vec!["the left cup", "the right cup"]);
    for t in 0..2 {
        let e = describe(&RuleNet, &s, t, &opts).unwrap();
        let h = heard(&e, &s);
        assert_eq!(
            decide(h.soft, opts.min_lead).referent,
            Some(t),
            "{}",
            e.text
        );
        assert_eq!(decide(h.strict, 0.0).referent, Some(t), "{}", e.text);
    }
    // Three cups in a row and nothing else: positions, the middle one by name.
    let row = scene(
        &[
            [0.1, 0.4, 0.1, 0.1],
            [0.45, 0.4, 0.1, 0.1],
            [0.8, 0.4, 0.1, 0.1],
        ],
        &["cup", "cup", "cup"],
    );
    let texts: Vec<String> = (0..3)
        .map(|t| describe(&RuleNet, &row, t, &opts).unwrap().text)
        .collect();
    assert_eq!(
        texts,
        vec!["the leftmost cup", "the middle cup", "the rightmost cup"]
    );
}

#[test]
fn references_are_clear_on_their_own() {
    // Two cups stacked vertically at the same x, two bananas left and right: "the cup
    // ... the left banana", never a bare "the banana".
    let s = scene(
        &[
            [0.40, 0.10, 0.08, 0.08],
            [0.40, 0.60, 0.08, 0.08],
            [0.05, 0.10, 0.10, 0.10],
            [0.85, 0.62, 0.10, 0.10],
        ],
        &["cup", "cup", "banana", "banana"],
    );
    for t in 0..2 {
        let e = describe(&RuleNet, &s, t, &Options::default()).unwrap();
        for (k, &v) in e.references.iter().enumerate() {
            if s.label(v) == "banana" {
                assert!(e.qualifiers[k].is_some(), "{}", e.text);
            }
        }
    }
}

#[test]
fn it_always_speaks_and_never_contradicts_itself() {
    // Two identical cups: nothing can tell them apart; still words, marked not unique.
    let s = scene(
        &[[0.2, 0.2, 0.1, 0.1], [0.2, 0.2, 0.1, 0.1]],
        &["cup", "cup"],
    );
    let e = describe(&RuleNet, &s, 1, &Options::default()).unwrap();
    assert!(e.found && !e.unique && !e.text.is_empty());
    assert_ne!(e.form, Form::Relations);
}

#[test]
fn no_candidate_but_a_position_is_shorter_than_the_least_found_from_the_labels() {
    // Random scenes with one- and two-word labels, classes of one to four, in both layouts
    // and with measured depth: every candidate made (relations, next to, between, to you)
    // has at least `least_other` words, and each pending one at least its own least.
    let mut state = 5u32;
    let mut rnd = || {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (state >> 8) as f32 / (1u32 << 24) as f32
    };
    let names = ["cup", "sports_ball", "book", "wine_glass", "plate"];
    let (mut made, mut tight) = (0, 0);
    for round in 0..60 {
        let n = 3 + round % 9;
        let boxes: Vec<[f32; 4]> = (0..n)
            .map(|_| {
                let (x, y) = (rnd() * 0.8, rnd() * 0.8);
                [
                    x,
                    y,
                    0.02 + rnd() * (0.9 - x) * 0.5,
                    0.02 + rnd() * (0.9 - y) * 0.5,
                ]
            })
            .collect();
        let labels: Vec<&str> = (0..n)
            .map(|_| names[(rnd() * (2 + round % 4) as f32) as usize])
            .collect();
        let plain = scene(&boxes, &labels);
        let depth: Vec<f32> = (0..n).map(|_| 0.5 + 3.0 * rnd()).collect();
        for s in [plain.clone(), plain.with_depth(&depth).unwrap()] {
            for layout in [Layout::Image, Layout::Table] {
                let mut opts = Options::default();
                opts.view.layout = layout;
                for t in 0..n {
                    let members = s.members(s.class(t));
                    if members.len() == 1 {
                        continue;
                    }
                    let c = cache(&RuleNet, &s, members);
                    let sp = speech(&RuleNet, &s, &opts, members, &c);
                    let least = sp.least_other(t);
                    let dist: Vec<f32> = (0..n).map(|v| distance(&s, t, v)).collect();
                    let mut slots = Vec::new();
                    sp.relations(t, &dist, &mut slots);
                    sp.next_to(t, &dist, &mut slots);
                    sp.betweens(t, &dist, &mut slots);
                    sp.to_you(t, &mut slots);
                    for slot in slots {
                        let (e, own) = match slot {
                            Slot::Pending { least, spec } => (sp.make(t, spec), least),
                            Slot::Made(e) => (e, 0),
                            _ => unreachable!("candidates are made or pending"),
                        };
                        let Some(e) = e else { continue };
                        let words = e.word_count(&s);
                        assert!(words >= least, "{} under {least}", sp.text(&e));
                        assert!(words >= own, "{} under its least {own}", sp.text(&e));
                        made += 1;
                        tight += usize::from(words == least);
                    }
                }
            }
        }
    }
    // The bound is met, not only kept below.
    assert!(
        made > 500 && tight > 20,
        "{made} made, {tight} at the least"
    );
}
