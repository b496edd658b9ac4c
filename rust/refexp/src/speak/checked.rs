//! The speaker that checks its words: every candidate expression is heard by both listeners
//! of [`crate::listen`], with the speaking model's RPN, before it is said.
//!
//! For a target t of class K:
//! 1. **Type**: when no other object has class K, "the <label>".
//! 2. **One relation** "the <label> <phrase> the <ref label>", for every relation r and
//!    reference class c such that RPN gives p(r | t, v) > T for some v of class c. The words
//!    name a class, not an object, so the listener grounds "the book" on whichever book fits
//!    best; the reference reported is the one that grounds the target.
//! 3. **Position** among class K along x or y: "on the left", "the second ... from the top", up
//!    to the third.
//! 4. **Two relations** "the <label> <phrase1> the <ref1> and <phrase2> the <ref2>", from the
//!    [`PAIR_POOL`] one-relation candidates that fit the target best.
//!
//! A candidate is **unambiguous** when the soft listener picks t with a lead above the
//! margin and the strict listener picks t alone. Among the unambiguous ones the first form in
//! the order above is said; within one relation the widest soft lead (then the higher RIN
//! informativeness), which served an outside listener better than ranking by RIN first
//! (README: "The checked speaker"); positions prefer the extreme one and then the wider lead;
//! two relations the wider lead. When nothing is unambiguous, the candidate with the widest soft lead is said
//! with `unique = false`: the method always speaks.

use crate::error::Result;
use crate::expression::Expression;
use crate::grammar::{Axis, Position};
use crate::listen::{self, Heard};
use crate::nets::{Candidate, Networks};
use crate::options::Method;
use crate::options::Options;
use crate::relation::{Relation, COUNT};
use crate::scene::Scene;

/// How many of the target's best-fitting one-relation candidates are paired into
/// two-relation candidates.
pub const PAIR_POOL: usize = 6;

/// Highest rank a position is said at (0: "on the left", 2: "the third ... from the left").
pub const MAX_RANK: usize = 2;

/// A listener's score of every member of the target's class, in member order.
type Scores = Vec<(usize, f32)>;

/// A candidate's verdicts: the soft lead (negative when another object wins) and whether both
/// listeners pick the target.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Verdict {
    lead: f32,
    passes: bool,
}

/// One-relation candidate: relation, reference class and the reference that grounds the target.
#[derive(Clone, Copy, Debug, PartialEq)]
struct OneRelation {
    relation: Relation,
    class: u32,
    reference: usize,
    presence: f32,
    verdict: Verdict,
}

/// The signed lead of `t` in `scores`: its lead over the best other object, relative to the
/// larger of the two; 0 when nothing scores.
fn signed_lead(scores: &[(usize, f32)], t: usize) -> f32 {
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

/// Both listeners' verdicts.
fn verdict(soft: &[(usize, f32)], strict: Vec<(usize, f32)>, t: usize, margin: f32) -> Verdict {
    let lead = signed_lead(soft, t);
    let strict_ok = listen::decide(strict, 0.0).referent == Some(t);
    Verdict {
        lead,
        passes: strict_ok && listen::decide(soft.to_vec(), margin).referent == Some(t),
    }
}

/// Describes target `t` with the checked speaker.
pub fn describe<N: Networks>(
    nets: &N,
    scene: &Scene,
    t: usize,
    opts: &Options,
) -> Result<Expression> {
    scene.check_target(t)?;
    let ct = scene.class(t);
    let members: Vec<usize> = (0..scene.len()).filter(|&o| scene.class(o) == ct).collect();
    if members.len() == 1 {
        let mut e = Expression::bare(scene, t, true, Method::Checked);
        e.lead = Some(1.0);
        return Ok(e);
    }
    Ok(nets.with_work(scene, |w| {
        let tables = Tables::new(nets, w, scene, &members, opts);
        speak(nets, w, scene, t, &tables, opts)
    }))
}

/// What the listeners need about one class: RPN on every (member, other object) pair, the
/// soft clause scores per (member, class, relation) (max over the references of the class
/// of `p * exp(-d / sigma)`) with the reference that gives it, and the strict rule per
/// (member, class, relation). The same for every target of the class, so `describe_all`
/// computes it once per class.
struct Tables {
    members: Vec<usize>,
    classes: usize,
    n: usize,
    p: Vec<[f32; COUNT]>,
    soft: Vec<f32>,
    best_ref: Vec<usize>,
    rule: Vec<bool>,
}

impl Tables {
    fn new<N: Networks>(
        nets: &N,
        w: &mut N::Work,
        scene: &Scene,
        members: &[usize],
        opts: &Options,
    ) -> Tables {
        let n = scene.len();
        let classes = scene.names().len();
        let pairs: Vec<(usize, usize)> = members
            .iter()
            .flat_map(|&o| (0..n).filter(move |&v| v != o).map(move |v| (o, v)))
            .collect();
        let mut p = Vec::with_capacity(pairs.len());
        nets.presence(w, scene, &pairs, &mut p);
        let size = members.len() * classes * COUNT;
        let mut t = Tables {
            members: members.to_vec(),
            classes,
            n,
            p,
            soft: vec![0.0f32; size],
            best_ref: vec![usize::MAX; size],
            rule: vec![false; size],
        };
        for (m, &o) in members.iter().enumerate() {
            for v in (0..n).filter(|&v| v != o) {
                let c = scene.class(v) as usize;
                let near =
                    (-nalgebra::distance(&scene.centre(o), &scene.centre(v)) / opts.sigma).exp();
                let pv = t.p[t.row(m, v)];
                for r in Relation::ALL {
                    let k = (m * classes + c) * COUNT + r.index();
                    let s = listen::fitted(pv[r.index()]) * near;
                    if s > t.soft[k] {
                        t.soft[k] = s;
                        t.best_ref[k] = v;
                    }
                    t.rule[k] |= scene.rule_holds(r, o, v);
                }
            }
        }
        t
    }

    /// Row of the pair (member `m`, object `v`) in `p`.
    fn row(&self, m: usize, v: usize) -> usize {
        m * (self.n - 1) + if v > self.members[m] { v - 1 } else { v }
    }
}

fn speak<N: Networks>(
    nets: &N,
    w: &mut N::Work,
    scene: &Scene,
    t: usize,
    tables: &Tables,
    opts: &Options,
) -> Expression {
    let n = scene.len();
    let Tables {
        members,
        classes,
        p,
        soft,
        best_ref,
        rule,
        ..
    } = tables;
    let (members, classes) = (members.as_slice(), *classes);
    let row = |m: usize, v: usize| tables.row(m, v);
    let tm = members.iter().position(|&o| o == t).unwrap_or(0);
    let best_ref = |c: usize, r: usize| best_ref[(tm * classes + c) * COUNT + r];
    let column = |c: usize, r: Relation, strict: bool| -> Vec<(usize, f32)> {
        members
            .iter()
            .enumerate()
            .map(|(m, &o)| {
                let k = (m * classes + c) * COUNT + r.index();
                let s = if strict {
                    f32::from(u8::from(rule[k]))
                } else {
                    soft[k]
                };
                (o, s)
            })
            .collect()
    };
    // One-relation candidates: what the speaker believes present (p > T for some reference).
    let mut ones: Vec<OneRelation> = Vec::new();
    // Each candidate's scores under the soft and the strict listener, per member.
    let mut heard: Vec<(Scores, Scores)> = Vec::new();
    for c in 0..classes {
        for r in Relation::ALL {
            let present = (0..n)
                .filter(|&v| v != t && scene.class(v) as usize == c)
                .find(|&v| p[row(tm, v)][r.index()] > opts.threshold);
            let (Some(_), reference) = (present, best_ref(c, r.index())) else {
                continue;
            };
            if reference == usize::MAX {
                continue;
            }
            let (s, st) = (column(c, r, false), column(c, r, true));
            let v = verdict(&s, st.clone(), t, opts.min_lead);
            heard.push((s, st));
            ones.push(OneRelation {
                relation: r,
                class: c as u32,
                reference,
                presence: p[row(tm, reference)][r.index()],
                verdict: v,
            });
        }
    }
    // RIN on the candidates that pass, to rank them.
    let pass: Vec<&OneRelation> = ones.iter().filter(|o| o.verdict.passes).collect();
    let mut scored: Vec<Candidate> = pass
        .iter()
        .map(|o| Candidate {
            relation: o.relation,
            reference: o.reference,
            presence: o.presence,
            informativeness: f32::NAN,
        })
        .collect();
    if !scored.is_empty() {
        nets.score(w, scene, t, &mut scored);
        // The widest lead first (measured: words that win by more travel better to another
        // listener), then the higher informativeness, then the earlier candidate.
        let mut best = 0;
        for k in 1..scored.len() {
            let (a, b) = (pass[k].verdict.lead, pass[best].verdict.lead);
            if a > b || (a == b && scored[k].informativeness > scored[best].informativeness) {
                best = k;
            }
        }
        let c = scored[best];
        let mut e = Expression::clauses(
            scene,
            t,
            &[(c.relation, c.reference)],
            c.presence,
            Some(c.informativeness),
            Method::Checked,
        );
        e.unique = true;
        e.lead = Some(pass[best].verdict.lead);
        return e;
    }
    // Positions.
    let positions = position_candidates(scene, t, members, opts);
    if let Some(&(pos, v)) = positions
        .iter()
        .filter(|p| p.1.passes)
        .min_by(|a, b| a.0.rank.cmp(&b.0.rank).then(b.1.lead.total_cmp(&a.1.lead)))
    {
        let mut e = Expression::position(scene, t, pos, Method::Checked);
        e.unique = true;
        e.lead = Some(v.lead);
        return e;
    }
    // Two relations, from the candidates that fit the target best: both clauses must hold,
    // so the listeners' scores multiply.
    let mut pool: Vec<usize> = (0..ones.len()).collect();
    let fit = |k: usize| heard[k].0[tm].1;
    pool.sort_by(|&a, &b| fit(b).total_cmp(&fit(a)));
    pool.truncate(PAIR_POOL);
    let times = |a: &[(usize, f32)], b: &[(usize, f32)]| -> Scores {
        a.iter().zip(b).map(|(x, y)| (x.0, x.1 * y.1)).collect()
    };
    let mut twos: Vec<([&OneRelation; 2], Verdict)> = Vec::new();
    for (i, &a) in pool.iter().enumerate() {
        for &c in &pool[i + 1..] {
            let s = times(&heard[a].0, &heard[c].0);
            let st = times(&heard[a].1, &heard[c].1);
            twos.push(([&ones[a], &ones[c]], verdict(&s, st, t, opts.min_lead)));
        }
    }
    let two_words = |pair: [&OneRelation; 2], v: Verdict, unique: bool| {
        let mut e = Expression::clauses(
            scene,
            t,
            &[
                (pair[0].relation, pair[0].reference),
                (pair[1].relation, pair[1].reference),
            ],
            pair[0].presence.min(pair[1].presence),
            None,
            Method::Checked,
        );
        e.unique = unique;
        e.lead = Some(v.lead);
        e
    };
    if let Some(&(pair, v)) = twos
        .iter()
        .filter(|x| x.1.passes)
        .max_by(|a, b| a.1.lead.total_cmp(&b.1.lead))
    {
        return two_words(pair, v, true);
    }
    // Nothing is unambiguous: the widest soft lead, whatever its form.
    let mut fallback: Option<(f32, Expression)> = None;
    let mut offer = |lead: f32, make: &dyn Fn() -> Expression| {
        if fallback.as_ref().is_none_or(|f| lead > f.0) {
            let mut e = make();
            e.unique = false;
            e.lead = Some(lead);
            fallback = Some((lead, e));
        }
    };
    for o in &ones {
        offer(o.verdict.lead, &|| {
            Expression::clauses(
                scene,
                t,
                &[(o.relation, o.reference)],
                o.presence,
                None,
                Method::Checked,
            )
        });
    }
    for &(pos, v) in &positions {
        offer(v.lead, &|| {
            Expression::position(scene, t, pos, Method::Checked)
        });
    }
    for &(pair, v) in &twos {
        offer(v.lead, &|| two_words(pair, v, false));
    }
    match fallback {
        Some((_, e)) => e,
        None => {
            let mut e = Expression::bare(scene, t, false, Method::Checked);
            e.lead = Some(0.0);
            e
        }
    }
}

/// Every position of `t` among its class up to [`MAX_RANK`], from each side, with verdicts.
fn position_candidates(
    scene: &Scene,
    t: usize,
    members: &[usize],
    opts: &Options,
) -> Vec<(Position, Verdict)> {
    let mut out = Vec::new();
    for axis in [Axis::X, Axis::Y] {
        for from_end in [false, true] {
            let probe = Position {
                axis,
                from_end,
                rank: 0,
            };
            let rank = rank_of(scene, members, t, probe);
            if rank > MAX_RANK {
                continue;
            }
            let heard = Heard::Position(Position { rank, ..probe });
            let hear = |strict| {
                listen::scores(scene, members, &heard, opts.sigma, strict, |_, _| {
                    [0.0; COUNT]
                })
            };
            out.push((
                Position { rank, ..probe },
                verdict(&hear(false), hear(true), t, opts.min_lead),
            ));
        }
    }
    out
}

/// The rank of `t` among `members` along the position's axis (0: the first from that end).
fn rank_of(scene: &Scene, members: &[usize], t: usize, p: Position) -> usize {
    let key = |o: usize| {
        let c = scene.centre(o);
        if p.axis == Axis::X {
            c.x
        } else {
            c.y
        }
    };
    let kt = key(t);
    members
        .iter()
        .filter(|&&o| o != t)
        .filter(|&&o| {
            let ko = key(o);
            let before = ko < kt || (ko == kt && o < t);
            if p.from_end {
                !before
            } else {
                before
            }
        })
        .count()
}

/// Every object described by the checked speaker: the listeners' tables are computed once
/// per class and the working memory prepared once; `result[t] == describe(t)`.
pub fn describe_all<N: Networks>(nets: &N, scene: &Scene, opts: &Options) -> Vec<Expression> {
    let mut out: Vec<Option<Expression>> = vec![None; scene.len()];
    nets.with_work(scene, |w| {
        for c in 0..scene.names().len() as u32 {
            let members: Vec<usize> = (0..scene.len()).filter(|&o| scene.class(o) == c).collect();
            if let [only] = members.as_slice() {
                let mut e = Expression::bare(scene, *only, true, Method::Checked);
                e.lead = Some(1.0);
                out[*only] = Some(e);
                continue;
            }
            let tables = Tables::new(nets, w, scene, &members, opts);
            for &t in &members {
                out[t] = Some(speak(nets, w, scene, t, &tables, opts));
            }
        }
    });
    out.into_iter()
        .enumerate()
        .map(|(t, e)| e.unwrap_or_else(|| Expression::none(t, Method::Checked)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grammar::Form;
    use crate::listen::Clause;
    use crate::nets::testnet::{scene, RuleNet};

    fn heard(e: &Expression, scene: &Scene) -> Heard {
        match e.form {
            Form::Type => Heard::Type,
            Form::Position => Heard::Position(e.position.unwrap()),
            _ => Heard::Clauses(
                e.relations
                    .iter()
                    .zip(&e.references)
                    .map(|(&r, &v)| Clause {
                        relations: vec![r],
                        references: (0..scene.len())
                            .filter(|&u| scene.class(u) == scene.class(v))
                            .collect(),
                    })
                    .collect(),
            ),
        }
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
    fn relation_then_position_and_every_unique_answer_resolves() {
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
        for t in 0..2 {
            let e = describe(&RuleNet, &s, t, &opts).unwrap();
            assert!(e.unique, "{}", e.text);
            assert_eq!(e.form, Form::Relation, "{}", e.text);
            let members = [0, 1];
            let h = heard(&e, &s);
            let soft = listen::soft_with(&RuleNet, &s, &members, &h, opts.sigma);
            assert_eq!(
                listen::decide(soft, opts.min_lead).referent,
                Some(t),
                "{}",
                e.text
            );
            let strict = listen::scores(&s, &members, &h, opts.sigma, true, |_, _| [0.0; 6]);
            assert_eq!(listen::decide(strict, 0.0).referent, Some(t), "{}", e.text);
        }
        // Three cups in a row and nothing else to relate them to: positions.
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
        assert_eq!(texts[0], "the cup on the left");
        assert_eq!(texts[2], "the cup on the right");
        assert!(
            texts[1].starts_with("the second cup from the"),
            "{}",
            texts[1]
        );
    }

    #[test]
    fn it_always_speaks() {
        // Two identical cups: nothing can tell them apart; still words, marked not unique.
        let s = scene(
            &[[0.2, 0.2, 0.1, 0.1], [0.2, 0.2, 0.1, 0.1]],
            &["cup", "cup"],
        );
        let e = describe(&RuleNet, &s, 1, &Options::default()).unwrap();
        assert!(e.found && !e.unique && !e.text.is_empty());
    }
}
