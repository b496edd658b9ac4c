//! KRREG, Kunze et al.'s relative referring expression generation, as the paper implements it
//! for its comparison (paper section "Kunze et al.'s Relative Referring Expression Generation").
//!
//! * Distractors D_t: the other objects of the target's class. Landmarks L_t: every object of
//!   another class.
//! * Landmark rank q_l = (w_l h_l) / (d(t, l) |D_l|), normalised boxes, d between box centres.
//!   Documented guards: |D_l| counts the landmark itself (the number of objects of its class,
//!   so a unique landmark divides by 1, never 0) and d is floored at [`MIN_DISTANCE`].
//!   Landmarks are tried in decreasing q_l (ties: lower index first).
//! * Relations come from the same RPN as the learned method (p > T).
//! * For a landmark l, every non-empty subset of the relations that hold between t and l is
//!   tried, smaller subsets first, then in [`PRIORITY`] order. A subset is not distinctive when
//!   some distractor d holds all of its relations to some object j of l's class.
//! * The first distinctive subset is said. None at all: KRREG is silent (`found = false`);
//!   with no distractor and no relation to any landmark: `the <label>`.
//!
//! The subsets act only when RPN gives several relations above T for one pair. A softmax RPN
//! sums to 1, so at T = 0.5 it passes at most one relation per pair and KRREG says a single
//! relation; sets appear with a lower T (e.g. 0.3) or with a multi-label (sigmoid) RPN, whose
//! relations are judged independently. The README's evaluation section measures each case.

use crate::error::Result;
use crate::expression::Expression;
use crate::nets::Networks;
use crate::options::Method;
use crate::options::Options;
use crate::relation::{Relation, COUNT};
use crate::scene::Scene;

/// Relation priority, highest first: the paper's example puts "behind" before "to the left of";
/// Kunze's "close"/"distant" are replaced by "on top of"/"at the bottom of", last.
pub const PRIORITY: [Relation; 6] = [
    Relation::Behind,
    Relation::InFrontOf,
    Relation::LeftOf,
    Relation::RightOf,
    Relation::OnTopOf,
    Relation::AtBottomOf,
];

/// Smallest centre distance used in the landmark rank (two boxes with one centre).
pub const MIN_DISTANCE: f32 = 1e-6;

/// Bit mask (by relation index) of the relations present between two boxes.
fn mask_of(p: &[f32; COUNT], th: f32) -> u8 {
    Relation::ALL
        .into_iter()
        .filter(|r| p[r.index()] > th)
        .fold(0u8, |m, r| m | (1 << r.index()))
}

/// The landmarks of `t`, best rank first.
pub fn ranked_landmarks(scene: &Scene, t: usize) -> Vec<usize> {
    let n = scene.len();
    let ct = scene.class(t);
    let mut count = vec![0usize; scene.names().len()];
    for &c in scene.classes() {
        count[c as usize] += 1;
    }
    let ctr = scene.centre(t);
    let mut ranked: Vec<(usize, f32)> = (0..n)
        .filter(|&l| scene.class(l) != ct)
        .map(|l| {
            let d = nalgebra::distance(&ctr, &scene.centre(l)).max(MIN_DISTANCE);
            (
                l,
                scene.area(l) / (d * count[scene.class(l) as usize] as f32),
            )
        })
        .collect();
    ranked.sort_by(|a, b| b.1.total_cmp(&a.1));
    ranked.into_iter().map(|(l, _)| l).collect()
}

/// Non-empty subsets of `rels` (given in priority order): smaller first, then lexicographic.
fn subsets(rels: &[Relation]) -> Vec<Vec<Relation>> {
    let k = rels.len();
    let mut all: Vec<Vec<usize>> = (1u32..(1 << k))
        .map(|m| (0..k).filter(|i| m & (1 << i) != 0).collect())
        .collect();
    all.sort_by(|a, b| a.len().cmp(&b.len()).then_with(|| a.cmp(b)));
    all.into_iter()
        .map(|s| s.into_iter().map(|i| rels[i]).collect())
        .collect()
}

/// Describes target `t` with KRREG.
pub fn describe<N: Networks>(
    net: &N,
    scene: &Scene,
    t: usize,
    opts: &Options,
) -> Result<Expression> {
    scene.check_target(t)?;
    if scene.len() == 1 {
        return Ok(Expression::bare(scene, t, true, Method::Krreg));
    }
    let th = opts.threshold;
    let ct = scene.class(t);
    let distractors: Vec<usize> = (0..scene.len())
        .filter(|&u| u != t && scene.class(u) == ct)
        .collect();
    Ok(net.with_work(scene, |w| search(net, w, scene, t, &distractors, th)))
}

/// The search for `t`'s distinctive relation set, on working memory prepared for `scene`.
fn search<N: Networks>(
    net: &N,
    w: &mut N::Work,
    scene: &Scene,
    t: usize,
    distractors: &[usize],
    th: f32,
) -> Expression {
    // Relation masks from every distractor to every object of a class, computed once per class.
    let mut by_class: Vec<Option<Vec<u8>>> = vec![None; scene.names().len()];
    let landmarks = ranked_landmarks(scene, t);
    let pairs: Vec<(usize, usize)> = landmarks.iter().map(|&l| (t, l)).collect();
    let mut to_landmarks = Vec::with_capacity(pairs.len());
    net.presence(w, scene, &pairs, &mut to_landmarks);
    let mut rows = Vec::new();
    for (&l, p) in landmarks.iter().zip(&to_landmarks) {
        let held: Vec<Relation> = PRIORITY.into_iter().filter(|r| p[r.index()] > th).collect();
        if held.is_empty() {
            continue;
        }
        let cl = scene.class(l) as usize;
        if by_class[cl].is_none() {
            let pairs: Vec<(usize, usize)> = distractors
                .iter()
                .flat_map(|&d| {
                    (0..scene.len())
                        .filter(|&j| scene.class(j) as usize == cl)
                        .map(move |j| (d, j))
                })
                .collect();
            rows.clear();
            net.presence(w, scene, &pairs, &mut rows);
            by_class[cl] = Some(rows.iter().map(|p| mask_of(p, th)).collect());
        }
        let masks = by_class[cl].as_deref().unwrap_or_default();
        for set in subsets(&held) {
            let m = set.iter().fold(0u8, |m, r| m | (1 << r.index()));
            if masks.iter().all(|dm| dm & m != m) {
                let presence = set
                    .iter()
                    .map(|r| p[r.index()])
                    .fold(f32::INFINITY, f32::min);
                return Expression::relational(
                    scene,
                    t,
                    set,
                    l,
                    presence,
                    None,
                    true,
                    Method::Krreg,
                );
            }
        }
    }
    if distractors.is_empty() {
        Expression::bare(scene, t, true, Method::Krreg)
    } else {
        Expression::none(t, Method::Krreg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::testnet::{scene, RuleNet};

    #[test]
    fn ranks_big_near_unique_landmarks_first() {
        let s = scene(
            &[
                [0.40, 0.40, 0.10, 0.10], // target cup
                [0.55, 0.40, 0.10, 0.10], // small near book
                [0.00, 0.00, 0.30, 0.30], // big far plate
                [0.60, 0.60, 0.30, 0.30], // big book (2 books: halves its rank)
            ],
            &["cup", "book", "plate", "book"],
        );
        // q: book1 0.01/(0.15*2)=0.033, plate 0.09/(0.354*1)=0.254, book3 0.09/(0.354*2)=0.127
        assert_eq!(ranked_landmarks(&s, 0), vec![2, 3, 1]);
    }

    #[test]
    fn subsets_in_size_then_priority_order() {
        let s = subsets(&[Relation::Behind, Relation::LeftOf]);
        assert_eq!(
            s,
            vec![
                vec![Relation::Behind],
                vec![Relation::LeftOf],
                vec![Relation::Behind, Relation::LeftOf]
            ]
        );
    }

    #[test]
    fn silent_when_every_relation_is_shared() {
        // Two cups side by side, both behind and on top of the same wide plate, nothing else.
        let s = scene(
            &[
                [0.2, 0.1, 0.1, 0.1],
                [0.6, 0.1, 0.1, 0.1],
                [0.0, 0.5, 1.0, 0.3],
            ],
            &["cup", "cup", "plate"],
        );
        let e = describe(&RuleNet, &s, 0, &Options::default()).unwrap();
        assert!(!e.found && e.text.is_empty());
    }

    #[test]
    fn says_the_first_distinctive_relation() {
        let s = scene(
            &[
                [0.05, 0.10, 0.10, 0.10], // cup 0
                [0.70, 0.10, 0.10, 0.10], // cup 1
                [0.30, 0.15, 0.20, 0.20], // book
            ],
            &["cup", "cup", "book"],
        );
        // cup 0: behind the book (shared with cup 1) and left of it (not shared). Priority puts
        // behind first but it is not distinctive, so "to the left of" is said.
        let e = describe(&RuleNet, &s, 0, &Options::default()).unwrap();
        assert_eq!(e.text, "the cup to the left of the book");
        assert!(e.found && e.unique && e.informativeness.is_none());
    }
}
