//! The paper's method (Eq. 1-4 and ambiguity elimination), worded as in the data share's
//! `docs/notes.md`:
//!
//! 1. For each ordered pair (i, j), the relations r with RPN presence p(r) > T are candidates
//!    of i (Eq. 1); each gets its RIN informativeness c.
//! 2. For every object i and relation r, keep the most informative reference (Eq. 2: max c over
//!    the candidates (i, r, j); the lowest j wins a tie).
//! 3. The kept relations that do not involve the target (neither as subject nor as reference)
//!    are the distractor relations (Eq. 3). Only subjects of the target's class can make a
//!    candidate ambiguous, so only those are computed.
//! 4. A target candidate (t, r, j) is ambiguous when another object u of the target's class has
//!    a kept relation (u, r, v) with v of j's class; it is removed.
//! 5. The surviving candidate with the highest c is said (Eq. 4; ties: lowest reference index,
//!    then relation order).
//!
//! Where the paper is silent (documented choices):
//! * nothing survives: the best candidate before elimination is said, marked `unique = false`;
//! * the target has no candidate at all: `the <label>` (`unique` when its class is unique);
//! * one object alone: `the <label>`;
//! * a reference of the target's own class is allowed ("the book to the left of the book"),
//!   as in the paper's 2019 study outputs.
//!
//! What `unique = true` guarantees here, and no more: no other object of the target's class
//! keeps, as its *single most informative* reference for the relation said, an object of the
//! reference's class (step 4). Another object of the class may still fit the words through a
//! less informative reference: two cups, B left of the book (c = 0.3) and left of the plate
//! (c = 0.8); B keeps the plate, so A gets "the cup to the left of the book" with
//! `unique = true` although B is left of a book too. KRREG's `unique` checks every
//! distractor against every relation said (`krreg.rs`).

use std::cell::RefCell;
use std::collections::BinaryHeap;

use rayon::prelude::*;

use crate::error::Result;
use crate::expression::Expression;
use crate::nets::{Candidate, Networks, Query, RefSets};
use crate::options::Method;
use crate::options::Options;
use crate::relation::Relation;
use crate::relation::COUNT;
use crate::scene::Scene;

/// Eq. 2: for each relation, the candidate with the highest informativeness (first on ties).
pub fn kept(cands: &[Candidate]) -> [Option<Candidate>; COUNT] {
    let mut best: [Option<Candidate>; COUNT] = [None; COUNT];
    for c in cands {
        let slot = &mut best[c.relation.index()];
        if slot.is_none_or(|b| c.informativeness > b.informativeness) {
            *slot = Some(*c);
        }
    }
    best
}

/// The candidates `choose` can pick: per (relation, reference class), the first of the most
/// informative, kept in their original order. Blocking is decided per (relation, class), and
/// `choose` takes the first maximum in order, so it picks the same candidate from this list as
/// from the whole one. Keeps `describe_all`'s memory at O(n x classes) instead of O(n^2).
fn reduced(scene: &Scene, cands: Vec<Candidate>) -> Vec<Candidate> {
    let mut best: std::collections::HashMap<(usize, u32), usize> = Default::default();
    for (k, c) in cands.iter().enumerate() {
        let key = (c.relation.index(), scene.class(c.reference));
        match best.get(&key) {
            Some(&b) if cands[b].informativeness >= c.informativeness => {}
            _ => {
                best.insert(key, k);
            }
        }
    }
    let mut keep: Vec<usize> = best.into_values().collect();
    keep.sort_unstable();
    keep.into_iter().map(|k| cands[k]).collect()
}

/// Marks in `blocked[class]` (bit r) each kept relation of a distractor that does not
/// involve the target `t`.
fn block(scene: &Scene, t: usize, kept: &[Option<Candidate>; COUNT], blocked: &mut [u8]) {
    for k in kept.iter().flatten() {
        if k.reference != t {
            blocked[scene.class(k.reference) as usize] |= 1 << k.relation.index();
        }
    }
}

/// Steps 4 and 5 on the target's candidates, given the blocked (relation, class) pairs.
fn choose(scene: &Scene, t: usize, cands: &[Candidate], blocked: &[u8]) -> Expression {
    if scene.len() == 1 {
        return Expression::bare(scene, t, true, Method::Learned);
    }
    let best = |survivors_only: bool| {
        let mut best: Option<&Candidate> = None;
        for c in cands {
            let ambiguous =
                blocked[scene.class(c.reference) as usize] & (1 << c.relation.index()) != 0;
            if survivors_only && ambiguous {
                continue;
            }
            if best.is_none_or(|b| c.informativeness > b.informativeness) {
                best = Some(c);
            }
        }
        best.copied()
    };
    let said = |c: Candidate, unique: bool| said(scene, t, c, unique);
    if let Some(c) = best(true) {
        return said(c, true);
    }
    if let Some(c) = best(false) {
        return said(c, false);
    }
    let class_unique = (0..scene.len()).all(|u| u == t || scene.class(u) != scene.class(t));
    Expression::bare(scene, t, class_unique, Method::Learned)
}

/// Describes target `t`, evaluating RPN only on the pairs (t, j) and (u, v) for the objects u
/// of the target's class, and RIN only where it can change the answer:
///
/// * the target's candidates are tried best first (as step 5 orders them);
/// * whether a candidate (t, r, j) is ambiguous depends only on the distractors' most
///   informative candidates for relation r;
/// * so RIN scores a distractor's candidates of relation r only when a candidate of the
///   target with relation r is reached, and only when some but not all of their references
///   are of the candidate's reference class (and not the target), while no distractor is
///   known to make the candidate ambiguous; each distractor's kept reference for r is worked
///   out once. Usually the first candidate survives, and few distractors are scored;
/// * a distractor's references are kept as sets by relation (a bit per object), so "some but
///   not all" is a few word-wide ands against the set of the reference class's objects.
///
/// The result equals steps 1-5 done in full, which [`describe_all`] does (tested).
pub fn describe<N: Networks>(
    net: &N,
    scene: &Scene,
    t: usize,
    opts: &Options,
) -> Result<Expression> {
    scene.check_target(t)?;
    let th = opts.threshold;
    Ok(Scratch::with(scene.len(), |sc| {
        net.with_work(scene, |w| {
            let Scratch {
                cands,
                distractors,
                theirs,
                fit,
                kept_by,
                tmp,
                open,
                keys,
            } = sc;
            cands.clear();
            // Room for every candidate a row can give: no list grown while it is read.
            cands.reserve(scene.len() * COUNT);
            net.candidates(w, scene, Query::all(t, th, true), cands);
            let cands = &*cands;
            let mask = cands.iter().fold(0u8, |m, c| m | (1 << c.relation.index()));
            let ct = scene.class(t);
            distractors.clear();
            distractors.extend(scene.members(ct).iter().filter(|&&u| u != t));
            // Each distractor's references for the target's relations, as sets by relation
            // (none without a relation: then the target has no candidate to try).
            let used = if mask != 0 { distractors.len() } else { 0 };
            if theirs.len() < used {
                theirs.resize_with(used, RefSets::default);
            }
            for (sets, &u) in theirs[..used].iter_mut().zip(distractors.iter()) {
                let q = Query {
                    mask,
                    ..Query::all(u, th, false)
                };
                net.reference_sets(w, scene, q, sets);
            }
            let theirs = &theirs[..used];
            let mut order = Order::new(cands, keys);
            let best = order.pop();
            let mut next = best;
            // Per distractor and relation, the reference it keeps (Eq. 2; None when it has no
            // candidate of the relation), once RIN has been asked for it.
            kept_by.clear();
            kept_by.resize(distractors.len(), [None; COUNT]);
            while let Some(k) = next {
                let c = cands[k];
                let (r, class) = (c.relation.index(), scene.class(c.reference));
                // c is ambiguous when a distractor keeps, for c's relation, a reference of c's
                // reference class other than the target. A distractor none of whose references
                // for the relation is such cannot keep one, and one all of whose references are
                // such keeps one: RIN is asked only for the others, and only while no distractor
                // is known to make c ambiguous.
                let fits = |v: usize| v != t && scene.class(v) == class;
                fit.clear();
                fit.resize(scene.len().div_ceil(64), 0);
                for &v in scene.members(class).iter().filter(|&&v| v != t) {
                    fit[v / 64] |= 1 << (v % 64);
                }
                open.clear();
                let mut ambiguous = false;
                for (d, sets) in theirs.iter().enumerate() {
                    let (mut any, mut all) = (false, true);
                    for (x, f) in sets.of(r).iter().zip(fit.iter()) {
                        (any, all) = (any || x & f != 0, all && x & !f == 0);
                    }
                    if all && any {
                        ambiguous = true;
                        break;
                    }
                    if any {
                        open.push(d);
                    }
                }
                if !ambiguous {
                    ambiguous = open.iter().any(|&d| {
                        let keeps = *kept_by[d][r].get_or_insert_with(|| {
                            tmp.clear();
                            tmp.extend(theirs[d].iter(r).map(|v| Candidate {
                                relation: Relation::ALL[r],
                                reference: v,
                                presence: f32::NAN,
                                informativeness: f32::NAN,
                            }));
                            net.score(w, scene, distractors[d], tmp);
                            kept(tmp)[r].map(|b| b.reference)
                        });
                        keeps.is_some_and(fits)
                    });
                }
                if !ambiguous {
                    return said(scene, t, c, true);
                }
                next = order.pop();
            }
            match best {
                Some(k) => said(scene, t, cands[k], false),
                None => {
                    let unique = (0..scene.len()).all(|u| u == t || scene.class(u) != ct);
                    Expression::bare(scene, t, unique, Method::Learned)
                }
            }
        })
    }))
}

/// A target candidate's place in step 5's order, one number: its informativeness as a key
/// that orders as `f32::total_cmp` does (the high half), then its index reversed (the low
/// half); the greater is tried first, so a higher informativeness, and on a tie the lower
/// index. A scene's candidates are fewer than 2^32 ([`crate::scene::MAX_OBJECTS`] objects,
/// [`COUNT`] relations each), so the index fits.
type Rank = u64;

fn rank(informativeness: f32, k: usize) -> Rank {
    let bits = informativeness.to_bits();
    // `f32::total_cmp`'s key (negative values' other bits flipped), made unsigned.
    let key = (bits ^ ((((bits as i32) >> 31) as u32) >> 1)) ^ (1 << 31);
    (u64::from(key) << 32) | u64::from(!(k as u32))
}

/// The candidate index of a rank.
fn index(r: Rank) -> usize {
    !(r as u32) as usize
}

/// The target's candidates in step 5's order, one at a time. Usually the first or second
/// survives (2.4 tried per `describe` at N = 20 on the peers' scenes, 3.1 at N = 100), so
/// the first [`Order::SCANS`] are found by a pass over the keys each, and only a target that
/// needs more gets a heap (built in linear time) of the rest.
struct Order<'a> {
    keys: &'a mut Vec<Rank>,
    scans: usize,
    heap: Option<BinaryHeap<Rank>>,
}

impl<'a> Order<'a> {
    const SCANS: usize = 4;

    /// The order of `cands`, its keys written into `keys` (a buffer kept by the caller).
    fn new(cands: &[Candidate], keys: &'a mut Vec<Rank>) -> Order<'a> {
        keys.clear();
        keys.extend(
            cands
                .iter()
                .enumerate()
                .map(|(k, c)| rank(c.informativeness, k)),
        );
        Order {
            keys,
            scans: 0,
            heap: None,
        }
    }

    /// The index of the next candidate, best first.
    fn pop(&mut self) -> Option<usize> {
        if self.scans == Order::SCANS {
            let keys = std::mem::take(self.keys);
            self.scans += 1;
            self.heap = Some(BinaryHeap::from(keys));
        }
        if let Some(heap) = &mut self.heap {
            return heap.pop().map(index);
        }
        self.scans += 1;
        // The keys are distinct (each holds its index), so the greatest is one.
        let best = *self.keys.iter().max()?;
        let at = self.keys.iter().position(|&r| r == best)?;
        Some(index(self.keys.swap_remove(at)))
    }
}

/// The buffers of [`describe`], kept per thread from call to call, so that a robot loop's
/// calls grow no list once warm. A scene of more than [`Scratch::KEEP`] objects leaves none
/// behind (memory stays bounded by the scenes of a loop).
#[derive(Default)]
struct Scratch {
    cands: Vec<Candidate>,
    distractors: Vec<usize>,
    theirs: Vec<RefSets>,
    fit: Vec<u64>,
    kept_by: Vec<[Option<Option<usize>>; COUNT]>,
    tmp: Vec<Candidate>,
    open: Vec<usize>,
    keys: Vec<Rank>,
}

thread_local! {
    // Boxed: the compiled module's thread-locals are static TLS, whose room is shared with
    // every library a process loads after it.
    static SCRATCH: RefCell<Option<Box<Scratch>>> = const { RefCell::new(None) };
}

impl Scratch {
    /// The largest scene whose buffers are kept (as the kernels keep their rows).
    const KEEP: usize = crate::nets::kernel::ROW_OBJECTS;

    /// Runs `f` with this thread's buffers (fresh ones if they are in use), for a scene of
    /// `n` objects.
    fn with<R>(n: usize, f: impl FnOnce(&mut Scratch) -> R) -> R {
        SCRATCH.with(|cell| match cell.try_borrow_mut() {
            Ok(mut slot) => {
                let r = f(slot.get_or_insert_with(Box::default));
                if n > Scratch::KEEP {
                    *slot = None;
                }
                r
            }
            Err(_) => f(&mut Scratch::default()),
        })
    }
}

fn said(scene: &Scene, t: usize, c: Candidate, unique: bool) -> Expression {
    Expression::relational(
        scene,
        t,
        vec![c.relation],
        c.reference,
        c.presence,
        Some(c.informativeness),
        unique,
        Method::Learned,
    )
}

/// Describes every object, sharing the all-pairs work; equals `describe(t)` for each t.
pub fn describe_all<N: Networks>(net: &N, scene: &Scene, opts: &Options) -> Vec<Expression> {
    let n = scene.len();
    let per_object = |w: &mut N::Work, i: usize| {
        let mut c = Vec::new();
        net.candidates(w, scene, Query::all(i, opts.threshold, true), &mut c);
        let k = kept(&c);
        (reduced(scene, c), k)
    };
    let rows: Vec<(Vec<Candidate>, [Option<Candidate>; COUNT])> =
        if crate::parallel::enabled() && n >= 32 {
            crate::parallel::install(|| {
                (0..n)
                    .into_par_iter()
                    // One working memory per worker thread and call.
                    .map_init(|| net.work(scene), per_object)
                    .collect()
            })
        } else {
            // The calling thread's own working memory, as `describe` uses it.
            net.with_work(scene, |w| (0..n).map(|i| per_object(w, i)).collect())
        };
    let mut blocked = vec![0u8; scene.names().len()];
    (0..n)
        .map(|t| {
            blocked.iter_mut().for_each(|b| *b = 0);
            let ct = scene.class(t);
            for (u, (_, k)) in rows.iter().enumerate() {
                if u != t && scene.class(u) == ct {
                    block(scene, t, k, &mut blocked);
                }
            }
            choose(scene, t, &rows[t].0, &blocked)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::model::tests::toy_model;
    use crate::nets::testnet::{scene, RuleNet};
    use crate::relation::Relation;

    #[test]
    fn picks_a_relation_only_the_target_has() {
        // Two cups; only cup 0 is left of the book; both cups are behind the plate.
        let s = scene(
            &[
                [0.05, 0.10, 0.10, 0.10], // cup 0
                [0.70, 0.10, 0.10, 0.10], // cup 1
                [0.30, 0.15, 0.20, 0.20], // book
                [0.05, 0.60, 0.90, 0.30], // plate
            ],
            &["cup", "cup", "book", "plate"],
        );
        let e = describe(&RuleNet, &s, 0, &Options::default()).unwrap();
        assert_eq!(e.text, "the cup to the left of the book");
        assert!(e.unique && e.found);
        assert_eq!(e.reference, Some(2));
        let e1 = describe(&RuleNet, &s, 1, &Options::default()).unwrap();
        assert_eq!(e1.text, "the cup to the right of the book");
    }

    #[test]
    fn falls_back_to_the_best_candidate_when_all_are_ambiguous() {
        // Two identical cups in a row above one plate: everything cup 0 has, cup 1 has too
        // (relative to the plate), except relations to each other.
        let s = scene(
            &[
                [0.1, 0.1, 0.1, 0.1],
                [0.1, 0.1, 0.1, 0.1],
                [0.0, 0.5, 1.0, 0.3],
            ],
            &["cup", "cup", "plate"],
        );
        let e = describe(&RuleNet, &s, 0, &Options::default()).unwrap();
        assert!(!e.unique);
        assert_eq!(e.reference, Some(2));
        // on_top_of and behind tie on c; the relation order breaks the tie
        assert_eq!(e.relation(), Some(Relation::OnTopOf));
    }

    #[test]
    fn single_object_and_no_candidates() {
        let one = scene(&[[0.1, 0.1, 0.1, 0.1]], &["cup"]);
        let e = describe(&RuleNet, &one, 0, &Options::default()).unwrap();
        assert_eq!(e.text, "the cup");
        assert!(e.unique);
        // identical boxes: no rule holds, no candidate
        let same = scene(
            &[[0.1, 0.1, 0.1, 0.1], [0.1, 0.1, 0.1, 0.1]],
            &["cup", "book"],
        );
        let e = describe(&RuleNet, &same, 0, &Options::default()).unwrap();
        assert_eq!(e.text, "the cup");
        assert!(e.unique && e.relations.is_empty());
        assert!(describe(&RuleNet, &same, 2, &Options::default()).is_err());
    }

    #[test]
    fn ranks_pop_in_step_5s_order() {
        // Ties (and NaNs, zeros of both signs, negative values) among few values: popped best
        // first, the lower index on a tie, as a stable sort by informativeness (descending,
        // `total_cmp`) gives them; past `Order::SCANS` pops, from the heap.
        let mut state = 11u32;
        for round in 0..200 {
            let len = 1 + round % 30;
            let values: Vec<f32> = (0..len)
                .map(|_| {
                    state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    match state >> 28 {
                        0 => f32::NAN,
                        1 => -f32::NAN,
                        2 => -0.0,
                        3 => 0.0,
                        v if v % 2 == 1 => -(v as f32) / 8.0,
                        v => (v % 6) as f32 / 8.0,
                    }
                })
                .collect();
            let mut sorted: Vec<usize> = (0..len).collect();
            sorted.sort_by(|&a, &b| values[b].total_cmp(&values[a]));
            let cands: Vec<Candidate> = values
                .iter()
                .map(|&v| Candidate {
                    relation: Relation::LeftOf,
                    reference: 0,
                    presence: 1.0,
                    informativeness: v,
                })
                .collect();
            let mut keys = Vec::new();
            let mut order = Order::new(&cands, &mut keys);
            let popped: Vec<usize> = std::iter::from_fn(|| order.pop()).collect();
            assert_eq!(popped, sorted, "{values:?}");
        }
    }

    #[test]
    fn the_buffers_are_kept_for_a_loops_scenes_only() {
        let m = toy_model();
        let kept = || SCRATCH.with(|c| c.borrow().as_ref().map_or(0, |s| s.cands.capacity()));
        for (n, keeps) in [(12usize, true), (Scratch::KEEP + 1, false), (5, true)] {
            let boxes: Vec<[f32; 4]> = (0..n)
                .map(|i| [(i % 10) as f32 * 0.09, (i / 10) as f32 * 0.06, 0.05, 0.04])
                .collect();
            let labels: Vec<&str> = (0..n).map(|i| ["cup", "book"][i % 2]).collect();
            let s = scene(&boxes, &labels);
            describe(&m, &s, 0, &Options::default()).unwrap();
            assert_eq!(kept() > 0, keeps, "{n} objects");
        }
    }

    #[test]
    fn describe_all_equals_describe_for_every_target() {
        let m = toy_model();
        let mut state = 7u32;
        let mut rnd = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 8) as f32 / (1u32 << 24) as f32
        };
        for n in [2usize, 5, 12, 40] {
            let boxes: Vec<[f32; 4]> = (0..n)
                .map(|_| {
                    let (x, y) = (rnd() * 0.8, rnd() * 0.8);
                    [x, y, rnd() * (1.0 - x), rnd() * (1.0 - y)]
                })
                .collect();
            let names = ["cup", "book", "cup", "plate"];
            let labels: Vec<&str> = (0..n).map(|i| names[i % 4]).collect();
            let s = scene(&boxes, &labels);
            // And with measured depth (the networks' presences then go through the rule).
            let depth: Vec<f32> = (0..n).map(|_| 0.5 + 3.0 * rnd()).collect();
            for s in [s.clone(), s.with_depth(&depth).unwrap()] {
                let all = describe_all(&m, &s, &Options::default());
                for (t, e) in all.iter().enumerate() {
                    assert_eq!(e, &describe(&m, &s, t, &Options::default()).unwrap());
                }
            }
        }
    }
}
