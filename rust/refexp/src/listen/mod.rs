//! The listener's side, shared by `refexp.resolve` / `resolve_strict` / `clarify`, the
//! checked speaker and the stateful speaker, so that what the speakers check is what the
//! listener does. A listener hears a [`crate::grammar::Phrase`] (from [`crate::grammar::parse`], or built
//! from an expression's parts) and scores every candidate: every object of the class said
//! (every object for "the one ..."). Two listeners do it at once ([`Ear::hear`]):
//!
//! * **soft**: every qualifier gives each candidate a score in [0, 1]; they multiply;
//! * **strict**: every qualifier's rule holds (1) or not (0); all must hold.
//!
//! The qualifiers and their rules (`docs/grammar.md` says the same in words):
//!
//! * **a relation** to a reference phrase: soft `max_v prod_r P(r | o, v) * exp(-d(o, v) /
//!   sigma)` over the objects v the reference means (P from a model's RPN, d between
//!   normalised box centres); a relation whose presence is below [`MIN_FIT`] does not fit that
//!   reference at all, so words nothing fits score 0 everywhere and pick no object. Strict:
//!   the paper's rule of every relation holds to some v. With measured depth, in front of /
//!   behind are the depth rule. In the table layout, "behind" is heard as behind or on top of
//!   (whichever fits better), "in front of" as in front of or at the bottom of.
//! * **a position** ([`position`]): the object at that rank along the axis scores 1, the
//!   others `exp(-gap)` (the distance to it along the axis, in mean box sizes); strict when
//!   its neighbours are at least [`POSITION_GAP`] box sizes away.
//! * **nearest / farthest** ([`proximity`]): by distance between box centres to the objects
//!   the landmark phrase means (or nearness to a person), the same way as a position.
//! * **between** ([`proximity`]): the object whose centre lies on the segment joining the two
//!   references' centres.
//!
//! A reference phrase with qualifiers of its own ("the left banana") is heard first: when it
//! means one object clearly, the relation is to that object; otherwise to every object of
//! its class.
//!
//! [`decide`] turns scores into a referent: the best object, unless the runner-up reaches
//! `(1 - min_lead)` of its score (then it is unclear), or nothing scores (nothing fits the
//! words). The lead `(best - second) / best` is the margin the words win by.

pub mod ear;
pub mod position;
pub mod proximity;

pub use ear::{Answer, Ear, Hearing, Presences, Reason, Voice};

use crate::grammar::Layout;
use crate::relation::{Relation, COUNT};

/// Smallest gap between centres, in mean box extents along the axis, that the strict
/// listener accepts as a clear ordering (positions, nearest, farthest).
pub const POSITION_GAP: f32 = 0.5;

/// The smallest presence P(r | o, v) with which a relation fits at all: below it, the soft
/// listener counts the reference as not fitting (score 0), so that words nothing fits pick no
/// object. Measured with the bundled model on the 2,360 VRD test triples people annotated
/// (`the <subject> <relation> the <object>`, the subject's best reference of the object's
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

/// RPN's presences as a listener in `layout` hears the relations: in the table layout
/// "behind" is behind or on top of, "in front of" is in front of or at the bottom of (unless
/// measured depth decides them: `depth`).
pub fn heard_presence(mut p: [f32; COUNT], layout: Layout, depth: bool) -> [f32; COUNT] {
    if layout == Layout::Table && !depth {
        let (b, t) = (Relation::Behind.index(), Relation::OnTopOf.index());
        let (f, u) = (Relation::InFrontOf.index(), Relation::AtBottomOf.index());
        p[b] = p[b].max(p[t]);
        p[f] = p[f].max(p[u]);
    }
    p
}

/// Whether the strict listener in `layout` takes relation `r` of `o` to `v` to hold: the
/// paper's rule (the depth rule for front and behind with measured depth); in the table
/// layout "behind" also when "on top of" holds, "in front of" when "at the bottom of" does.
pub fn heard_rule(
    scene: &crate::scene::Scene,
    layout: Layout,
    r: Relation,
    o: usize,
    v: usize,
) -> bool {
    scene.rule_holds(r, o, v)
        || (layout == Layout::Table
            && scene.depth().is_none()
            && match r {
                Relation::Behind => scene.rule_holds(Relation::OnTopOf, o, v),
                Relation::InFrontOf => scene.rule_holds(Relation::AtBottomOf, o, v),
                _ => false,
            })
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
    let (referent, score, lead, fits) = pick(&scores, margin);
    Resolution {
        referent,
        score,
        lead,
        scores,
        fits,
    }
}

/// The object [`decide`] picks from `scores`, without taking them.
pub fn referent(scores: &[(usize, f32)], margin: f32) -> Option<usize> {
    pick(scores, margin).0
}

/// [`decide`]'s verdict on borrowed scores: the referent, the best score, the lead and
/// whether anything fits.
fn pick(scores: &[(usize, f32)], margin: f32) -> (Option<usize>, f32, f32, bool) {
    let mut best: Option<(usize, f32)> = None;
    let mut second = 0.0f32;
    for &(i, s) in scores {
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
        return (None, 0.0, 0.0, false);
    };
    let lead = (s1 - second) / s1;
    let clear = second < (1.0 - margin) * s1;
    (clear.then_some(i), s1, lead, true)
}

/// The signed lead of `t` in `scores`: its lead over the best other object, relative to the
/// larger of the two; 0 when nothing scores.
pub fn signed_lead(scores: &[(usize, f32)], t: usize) -> f32 {
    let mine = scores.iter().find(|s| s.0 == t).map_or(0.0, |s| s.1);
    let other = scores
        .iter()
        .filter(|s| s.0 != t)
        .map(|s| s.1)
        .fold(0.0f32, f32::max);
    let top = mine.max(other);
    if top > 0.0 {
        (mine - other) / top
    } else {
        0.0
    }
}

/// What both listeners made of a phrase: the candidates' soft and strict scores.
#[derive(Clone, Debug, PartialEq)]
pub struct Scores {
    pub soft: Vec<(usize, f32)>,
    pub strict: Vec<(usize, f32)>,
}

impl Scores {
    /// Whether both listeners pick `t`: the soft one with a lead of at least `min_lead`, the
    /// strict one alone; and the soft lead `t` has (negative when another object wins).
    pub fn verdict(&self, t: usize, min_lead: f32) -> (bool, f32) {
        let lead = signed_lead(&self.soft, t);
        let soft = pick(&self.soft, min_lead).0 == Some(t);
        let strict = pick(&self.strict, 0.0).0 == Some(t);
        (soft && strict, lead)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        assert!((signed_lead(&[(0, 0.5), (1, 1.0)], 0) + 0.5).abs() < 1e-6);
    }

    #[test]
    fn the_table_layout_hears_vertical_words_as_depth() {
        let mut p = [0.0; COUNT];
        p[Relation::OnTopOf.index()] = 0.8;
        let heard = heard_presence(p, Layout::Table, false);
        assert_eq!(heard[Relation::Behind.index()], 0.8);
        assert_eq!(heard_presence(p, Layout::Image, false), p);
        assert_eq!(heard_presence(p, Layout::Table, true), p);
    }
}
