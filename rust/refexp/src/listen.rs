//! The listener's side, shared by `refexp.resolve` / `resolve_strict` and by the checked
//! speaker (`select::checked`), so that what the speaker checks is what the listener does.
//!
//! What a listener hears ([`Heard`]) is one of three forms:
//! * the class alone ("the cup");
//! * clauses, each a set of relations to an object of one class: "the cup to the left of the
//!   book" (one clause), "the cup behind and to the left of the book" (one clause, two
//!   relations), "the cup to the left of the book and behind the plate" (two clauses);
//! * a position among the class along one axis: "the cup on the left", "the second cup from
//!   the top".
//!
//! Two listeners score every candidate object (every object of the class said):
//! * **soft**: a clause scores `max_v prod_r P(r | o, v) * exp(-d(o, v) / sigma)` over its
//!   references v (P from a model's RPN, d between normalised box centres); clauses multiply.
//!   A position scores 1 for the object at that rank and `exp(-gap / extent)` for every
//!   other, with `gap` the distance between its centre and the ranked object's along the
//!   axis and `extent` the mean size of the two boxes along it;
//! * **strict**: 1 when every clause has a reference for which the paper's rule of every
//!   relation holds, else 0; a position is 1 for the ranked object when its neighbours along
//!   the axis are at least [`POSITION_GAP`] extents away (a clear ordering), else 0 for all.
//!
//! A relation whose presence is below [`MIN_FIT`] does not fit at all: that reference adds
//! nothing to the soft score, so words that no object fits score 0 for every object and pick
//! none, however the scores of the misfits would compare.
//!
//! [`decide`] turns scores into a referent: the best object, unless the runner-up reaches
//! `(1 - margin)` of its score (then it is unclear), or nothing scores (nothing fits the
//! words). The lead `(best - second) / best` is the margin an expression wins by.

use crate::grammar::{Axis, Position};
use crate::nets::Networks;
use crate::relation::{Relation, COUNT};
use crate::scene::Scene;

/// Smallest gap between centres, in mean box extents along the axis, that the strict
/// listener accepts as a clear ordering.
pub const POSITION_GAP: f32 = 0.5;

/// The smallest presence P(r | o, v) with which a relation fits at all: below it, the soft
/// listener counts the reference as not fitting (score 0), so that words nothing fits pick no
/// object. Measured with the bundled model on the 2,360 VRD test triples people annotated
/// ("the <subject> <relation> the <object>", the subject's best reference of the object's
/// class): 8.4 % of them have P below 0.1 (the model disagrees with the annotator), while
/// 83.3 % of the same pairs said with the opposite relation do (at 0.05: 5.6 % and 75.9 %).
pub const MIN_FIT: f32 = 0.1;

/// `p` when the relation fits ([`MIN_FIT`]), else 0.
#[inline]
pub fn fitted(p: f32) -> f32 {
    if p >= MIN_FIT {
        p
    } else {
        0.0
    }
}

/// One clause: every relation in `relations` holds to some object among `references`.
#[derive(Clone, Debug, PartialEq)]
pub struct Clause {
    pub relations: Vec<Relation>,
    pub references: Vec<usize>,
}

/// What a listener heard, with the objects its words can point at already looked up.
#[derive(Clone, Debug, PartialEq)]
pub enum Heard {
    Type,
    Clauses(Vec<Clause>),
    Position(Position),
}

/// A listener's verdict.
#[derive(Clone, Debug, PartialEq)]
pub struct Resolution {
    /// The object meant, or None when unclear.
    pub referent: Option<usize>,
    /// The best score.
    pub score: f32,
    /// The lead of the best over the runner-up, `(best - second) / best` (1 with a single
    /// candidate, 0 when nothing scores).
    pub lead: f32,
    /// Every candidate's score, in the order of the candidates given.
    pub scores: Vec<(usize, f32)>,
    /// False when no candidate scores at all: nothing fits the words.
    pub fits: bool,
}

impl Resolution {
    /// True when the listener cannot tell.
    pub fn unclear(&self) -> bool {
        self.referent.is_none()
    }
}

/// The best candidate, unless the runner-up scores at least `(1 - margin)` times as much, or
/// nothing scores above 0 (nothing fits). Ties between equal scores go to the earlier
/// candidate.
pub fn decide(scores: Vec<(usize, f32)>, margin: f32) -> Resolution {
    let mut best: Option<(usize, f32)> = None;
    let mut second = 0.0f32;
    for &(i, s) in &scores {
        match best {
            Some((_, b)) if s <= b => second = second.max(s),
            Some((_, b)) => {
                second = b;
                best = Some((i, s));
            }
            None => best = Some((i, s)),
        }
    }
    let Some((i, s1)) = best.filter(|&(_, s)| s > 0.0) else {
        return Resolution {
            referent: None,
            score: 0.0,
            lead: 0.0,
            scores,
            fits: false,
        };
    };
    let lead = (s1 - second) / s1;
    let clear = second < (1.0 - margin) * s1;
    Resolution {
        referent: clear.then_some(i),
        score: s1,
        lead,
        scores,
        fits: true,
    }
}

/// Centre distance between objects `a` and `b`.
fn distance(scene: &Scene, a: usize, b: usize) -> f32 {
    nalgebra::distance(&scene.centre(a), &scene.centre(b))
}

/// The soft listener's score of each candidate for clauses; `presence(o, v)` gives RPN's
/// output for the pair.
pub fn soft_clauses(
    scene: &Scene,
    candidates: &[usize],
    clauses: &[Clause],
    sigma: f32,
    mut presence: impl FnMut(usize, usize) -> [f32; COUNT],
) -> Vec<(usize, f32)> {
    candidates
        .iter()
        .map(|&o| {
            let mut score = 1.0f32;
            for c in clauses {
                let mut best = 0.0f32;
                for &v in c.references.iter().filter(|&&v| v != o) {
                    let p = presence(o, v);
                    let fit: f32 = c.relations.iter().map(|r| fitted(p[r.index()])).product();
                    best = best.max(fit * (-distance(scene, o, v) / sigma).exp());
                }
                score *= best;
            }
            (o, score)
        })
        .collect()
}

/// The strict listener's score (1 or 0) of each candidate for clauses.
pub fn strict_clauses(
    scene: &Scene,
    candidates: &[usize],
    clauses: &[Clause],
) -> Vec<(usize, f32)> {
    candidates
        .iter()
        .map(|&o| {
            let fits = clauses.iter().all(|c| {
                c.references
                    .iter()
                    .any(|&v| v != o && c.relations.iter().all(|&r| scene.rule_holds(r, o, v)))
            });
            (o, if fits { 1.0 } else { 0.0 })
        })
        .collect()
}

/// The candidates ordered along the position's axis (centre, then index), and the extent of
/// each box along it.
fn ordered(scene: &Scene, candidates: &[usize], p: Position) -> Vec<(usize, f32, f32)> {
    let k = match p.axis {
        Axis::X => 0,
        Axis::Y => 1,
    };
    let mut v: Vec<(usize, f32, f32)> = candidates
        .iter()
        .map(|&o| {
            let c = scene.centre(o);
            let centre = if k == 0 { c.x } else { c.y };
            (o, centre, scene.boxes()[o][k + 2])
        })
        .collect();
    v.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    if p.from_end {
        v.reverse();
    }
    v
}

/// Gap between two ordered entries in mean extents (a zero extent counts as a tiny one).
fn gap(a: (usize, f32, f32), b: (usize, f32, f32)) -> f32 {
    (a.1 - b.1).abs() / (0.5 * (a.2 + b.2)).max(1e-6)
}

/// The soft listener's score of each candidate for a position.
pub fn soft_position(scene: &Scene, candidates: &[usize], p: Position) -> Vec<(usize, f32)> {
    let order = ordered(scene, candidates, p);
    let Some(&meant) = order.get(p.rank) else {
        return candidates.iter().map(|&o| (o, 0.0)).collect();
    };
    candidates
        .iter()
        .map(|&o| {
            let e = order.iter().find(|e| e.0 == o).copied().unwrap_or(meant);
            (
                o,
                if o == meant.0 {
                    1.0
                } else {
                    (-gap(e, meant)).exp()
                },
            )
        })
        .collect()
}

/// The strict listener's score of each candidate for a position: 1 for the ranked object
/// when its neighbours are at least [`POSITION_GAP`] extents away.
pub fn strict_position(scene: &Scene, candidates: &[usize], p: Position) -> Vec<(usize, f32)> {
    let order = ordered(scene, candidates, p);
    let clear = order.get(p.rank).is_some_and(|&m| {
        let prev = p.rank.checked_sub(1).and_then(|k| order.get(k));
        let next = order.get(p.rank + 1);
        [prev, next]
            .into_iter()
            .flatten()
            .all(|&n| gap(n, m) >= POSITION_GAP)
    });
    let meant = order.get(p.rank).map(|e| e.0);
    candidates
        .iter()
        .map(|&o| (o, if clear && Some(o) == meant { 1.0 } else { 0.0 }))
        .collect()
}

/// Both listeners' scores for `heard`. `presence` is called only for clauses.
pub fn scores(
    scene: &Scene,
    candidates: &[usize],
    heard: &Heard,
    sigma: f32,
    strict: bool,
    presence: impl FnMut(usize, usize) -> [f32; COUNT],
) -> Vec<(usize, f32)> {
    match (heard, strict) {
        (Heard::Type, _) => candidates.iter().map(|&o| (o, 1.0)).collect(),
        (Heard::Clauses(c), false) => soft_clauses(scene, candidates, c, sigma, presence),
        (Heard::Clauses(c), true) => strict_clauses(scene, candidates, c),
        (Heard::Position(p), false) => soft_position(scene, candidates, *p),
        (Heard::Position(p), true) => strict_position(scene, candidates, *p),
    }
}

/// The soft listener with a model's RPN: every pair it needs evaluated in one batch.
pub fn soft_with<N: Networks>(
    nets: &N,
    scene: &Scene,
    candidates: &[usize],
    heard: &Heard,
    sigma: f32,
) -> Vec<(usize, f32)> {
    let Heard::Clauses(clauses) = heard else {
        return scores(scene, candidates, heard, sigma, false, |_, _| [0.0; COUNT]);
    };
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    for &o in candidates {
        for c in clauses {
            pairs.extend(c.references.iter().filter(|&&v| v != o).map(|&v| (o, v)));
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    let mut p = Vec::with_capacity(pairs.len());
    if !pairs.is_empty() {
        nets.with_work(scene, |w| nets.presence(w, scene, &pairs, &mut p));
    }
    let lookup = |o: usize, v: usize| {
        pairs
            .binary_search(&(o, v))
            .map(|k| p[k])
            .unwrap_or([0.0; COUNT])
    };
    soft_clauses(scene, candidates, clauses, sigma, lookup)
}

/// For object `o`, the reference each clause grounds on under the soft listener (the one
/// maximising `prod_r P(r | o, v) * exp(-d(o, v) / sigma)`, the first on ties) and the
/// smallest presence of the clause's relations for it; None for a clause nothing fits.
pub fn ground<N: Networks>(
    nets: &N,
    scene: &Scene,
    o: usize,
    clauses: &[Clause],
    sigma: f32,
) -> Vec<Option<(usize, f32)>> {
    let mut pairs: Vec<(usize, usize)> = clauses
        .iter()
        .flat_map(|c| c.references.iter().filter(|&&v| v != o).map(|&v| (o, v)))
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    let mut p = Vec::with_capacity(pairs.len());
    if !pairs.is_empty() {
        nets.with_work(scene, |w| nets.presence(w, scene, &pairs, &mut p));
    }
    clauses
        .iter()
        .map(|c| {
            let mut best: Option<(usize, f32, f32)> = None;
            for &v in c.references.iter().filter(|&&v| v != o) {
                let k = pairs.binary_search(&(o, v)).ok()?;
                let fit: f32 = c
                    .relations
                    .iter()
                    .map(|r| fitted(p[k][r.index()]))
                    .product();
                let score = fit * (-distance(scene, o, v) / sigma).exp();
                if score > 0.0 && best.is_none_or(|b| score > b.1) {
                    let least = c
                        .relations
                        .iter()
                        .map(|r| p[k][r.index()])
                        .fold(1.0f32, f32::min);
                    best = Some((v, score, least));
                }
            }
            best.map(|b| (b.0, b.2))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::BoxFormat;
    use crate::nets::testnet::RuleNet;

    fn scene() -> Scene {
        // Two cups left of a book (one near, one far), a plate below.
        Scene::new(
            &[
                [0.05, 0.30, 0.08, 0.10],
                [0.40, 0.30, 0.08, 0.10],
                [0.55, 0.28, 0.15, 0.15],
                [0.00, 0.70, 1.00, 0.25],
            ],
            BoxFormat::Xywh,
            None,
            &["cup", "cup", "book", "plate"],
        )
        .unwrap()
    }

    #[test]
    fn decide_needs_a_lead() {
        let r = decide(vec![(0, 0.5), (1, 1.0)], 0.1);
        assert_eq!(r.referent, Some(1));
        assert!((r.lead - 0.5).abs() < 1e-6);
        assert!(decide(vec![(0, 0.95), (1, 1.0)], 0.1).unclear());
        assert!(decide(vec![(0, 0.0), (1, 0.0)], 0.1).unclear());
        assert_eq!(decide(vec![(3, 1.0)], 0.1).referent, Some(3));
        // Equal scores: unclear, whatever the margin.
        assert!(decide(vec![(0, 1.0), (1, 1.0)], 0.0).unclear());
        // Nothing scores: unclear, and said so.
        let none = decide(vec![(0, 0.0), (1, 0.0)], 0.1);
        assert!(none.unclear() && !none.fits);
        assert!(decide(vec![(0, 0.3), (1, 0.0)], 0.1).fits);
        assert_eq!((fitted(0.09), fitted(0.1), fitted(0.7)), (0.0, 0.1, 0.7));
    }

    #[test]
    fn clauses_under_both_listeners() {
        let s = scene();
        let left_of_book = Heard::Clauses(vec![Clause {
            relations: vec![Relation::LeftOf],
            references: vec![2],
        }]);
        // Both cups are left of the book by the rule: the strict listener cannot tell.
        let strict = scores(&s, &[0, 1], &left_of_book, 0.3, true, |_, _| [0.0; COUNT]);
        assert_eq!(strict, vec![(0, 1.0), (1, 1.0)]);
        // The soft one prefers the nearer cup.
        let soft = soft_with(&RuleNet, &s, &[0, 1], &left_of_book, 0.3);
        assert!(soft[1].1 > soft[0].1 && soft[0].1 > 0.0);
        assert_eq!(decide(soft, 0.1).referent, Some(1));
        // Nothing of the class said: nobody fits.
        let none = Heard::Clauses(vec![Clause {
            relations: vec![Relation::LeftOf],
            references: vec![],
        }]);
        assert!(decide(soft_with(&RuleNet, &s, &[0, 1], &none, 0.3), 0.1).unclear());
    }

    #[test]
    fn positions_need_a_clear_ordering() {
        let s = scene();
        let left = Heard::Position(Position {
            axis: Axis::X,
            from_end: false,
            rank: 0,
        });
        assert_eq!(
            decide(scores(&s, &[0, 1], &left, 0.3, true, |_, _| [0.0; 6]), 0.1).referent,
            Some(0)
        );
        assert_eq!(
            decide(scores(&s, &[0, 1], &left, 0.3, false, |_, _| [0.0; 6]), 0.1).referent,
            Some(0)
        );
        let second = Heard::Position(Position {
            axis: Axis::X,
            from_end: false,
            rank: 1,
        });
        assert_eq!(
            decide(
                scores(&s, &[0, 1], &second, 0.3, true, |_, _| [0.0; 6]),
                0.1
            )
            .referent,
            Some(1)
        );
        // Along y the two cups are level: no clear "at the top".
        let top = Heard::Position(Position {
            axis: Axis::Y,
            from_end: false,
            rank: 0,
        });
        assert!(decide(scores(&s, &[0, 1], &top, 0.3, true, |_, _| [0.0; 6]), 0.1).unclear());
        assert!(decide(scores(&s, &[0, 1], &top, 0.3, false, |_, _| [0.0; 6]), 0.1).unclear());
        // A rank past the class: nobody.
        let third = Heard::Position(Position {
            axis: Axis::X,
            from_end: false,
            rank: 2,
        });
        assert!(decide(
            scores(&s, &[0, 1], &third, 0.3, false, |_, _| [0.0; 6]),
            0.1
        )
        .unclear());
        assert_eq!(
            Position {
                axis: Axis::Y,
                from_end: true,
                rank: 0
            }
            .words(),
            "at the bottom"
        );
        assert_eq!(
            Position {
                axis: Axis::X,
                from_end: true,
                rank: 2
            }
            .ordinal(),
            Some("third")
        );
    }
}
