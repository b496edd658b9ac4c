//! The speaker that checks its words: every candidate expression is heard by both listeners
//! of [`crate::listen`] ([`Ear`], the same code `refexp.resolve` runs), with the speaking
//! model's RPN, before it is said.
//!
//! For a target t of class K with other objects of class K (alone in its class: "the cup"):
//! * **positions** among K: "the left cup" (two of K), "the middle cup" (three in a row),
//!   "the leftmost cup" (the extreme one of more), "the second cup from the left" (up to the
//!   third), along x and the image's vertical (in the table layout: front and back, by
//!   measured depth or the bottom edges; with measured depth in the image layout too);
//! * **one relation** "the cup to the left of the book", for every relation r and reference
//!   class c such that RPN gives p(r | t, v) > T for some v of class c; the reference is the
//!   v that grounds t best;
//! * **next to** "the cup next to the book": the object of K nearest the book, for the
//!   object of each other class nearest t;
//! * **between** "the cup between the book and the plate", for pairs of the objects nearest
//!   t (of other classes) that t lies between by the rule;
//! * **to you** "the cup nearest to you" / "farthest from you" (with measured depth, or in
//!   the table layout);
//! * **two relations** "the cup to the left of the book and behind the plate", from the
//!   [`PAIR_POOL`] one-relation candidates that fit t best, never two opposite relations to
//!   one class, and only when nothing shorter passes.
//!
//! **References are clear on their own**: a reference is the only object of its class, or it
//! is said with a position that both listeners resolve to it alone ("the bottle to the right
//! of the left banana"); a candidate whose reference is neither is not said.
//!
//! A candidate **passes** when the soft listener picks t with a lead of at least `min_lead`
//! and the strict listener picks t alone. Among those that pass, the speaker says, in this
//! order of preference (`docs/checked-speaker.md` has the measurements): the **shortest**
//! (in words); then a reference of **another class** over one of K; then a position
//! counted from the **nearer end** ("the second from the right" over "the third from the
//! left"); then the **widest soft lead**; then the more natural form (position, next to, to you, relation, between, two
//! relations) and, for relations, the higher RIN informativeness.
//!
//! When nothing passes, the words are marked `unique = false`: among the single forms whose
//! rule holds for t (the strict listener finds t among those that fit), the widest soft lead;
//! failing that, t's place counted from the left ("the second cup from the left"), which
//! `refexp.clarify` can then ask about. It never says two relations then, so it never says
//! words that contradict themselves.

use std::cell::{OnceCell, RefCell};

use crate::error::Result;
use crate::expression::Expression;
use crate::grammar::{Axis, Form, Layout, Phrase, Position, Qualifier, Style};
use crate::listen::proximity::distance;
use crate::listen::{
    fitted, heard_presence, referent, signed_lead, Ear, Hearing, Presences, Scores,
};
use crate::nets::{Candidate, Networks};
use crate::options::{Method, Options};
use crate::relation::{Relation, COUNT};
use crate::scene::Scene;
use cache::{cache, Cache};

/// How many of the target's best-fitting one-relation candidates are paired into
/// two-relation candidates.
pub const PAIR_POOL: usize = 6;

/// Highest rank a position is said at (0: "on the left", 4: "the fifth ... from the left").
pub const MAX_RANK: usize = 4;

/// How many of the objects nearest the target are tried as the ends of "between".
pub const BETWEEN_POOL: usize = 5;

/// One candidate expression and how the listeners took it.
struct Said {
    e: Expression,
    words: usize,
    same_class: bool,
    /// A position's rank: counted from the nearer end first.
    rank: usize,
    passes: bool,
    /// The target is among the objects the strict rules fit.
    fits: bool,
    /// The soft listener's lead for the target; None until it is needed when the strict
    /// listener does not pick the target alone (then the words cannot pass, and the lead
    /// matters only when nothing passes: [`Speech::choose`]).
    lead: Option<f32>,
}

/// A candidate of the checked speaker, in the order they are made (the order decides ties).
enum Slot {
    /// Made (its words not yet made); None when its references cannot be said clearly.
    Made(Option<Expression>),
    /// Waiting to be made: how its references are said clearly (the costly part: each is
    /// heard) is found only once a length it could have is reached: `least` words, with
    /// every reference said in its fewest ([`Speech::reference_words`]).
    Pending { least: usize, spec: Spec },
    /// A candidate the strict listener cannot take for the target alone
    /// ([`Speech::strict_alone`]): it cannot pass, so it is made and heard only if nothing
    /// passes (when every candidate counts).
    Deferred(Spec),
    /// Heard: its expression moved into its [`Said`].
    Heard,
}

/// What a pending candidate says.
#[derive(Clone, Copy)]
enum Spec {
    Relation {
        r: Relation,
        v: usize,
        presence: f32,
    },
    NextTo(usize),
    Between(usize, usize),
}

/// The words in `text` (one more than its spaces: the words are joined by one space).
fn word_count(text: &str) -> usize {
    text.bytes().filter(|&b| b == b' ').count() + 1
}

/// Whether every candidate heard but the positions has at least `least` words
/// ([`Speech::least_other`]).
fn at_least(heard: &[Option<Said>], least: usize) -> bool {
    heard
        .iter()
        .flatten()
        .all(|s| s.e.form == Form::Position || s.words >= least)
}

/// The order of forms when all else ties: the lower, the more natural.
fn form_order(f: Form) -> u8 {
    match f {
        Form::Type => 0,
        Form::Position => 1,
        Form::NextTo => 2,
        Form::ToYou => 3,
        Form::Relation => 4,
        Form::Between => 5,
        Form::Relations => 6,
    }
}

/// How a reference is said so that it is clear on its own: None when nothing makes it clear,
/// Some(None) alone in its class, Some(qualifier) with a position.
type ClearReference = Option<Option<(Position, Style)>>;

/// The speaker's work for one class: the members, the presences, the listeners.
struct Speech<'a, N: Networks> {
    nets: &'a N,
    scene: &'a Scene,
    opts: &'a Options,
    ear: Ear<'a, Cache<'a, N>>,
    members: &'a [usize],
    /// How each reference is said clearly, by object, once found
    /// ([`Speech::clear_reference`]); made when first needed.
    clear: RefCell<Vec<Option<ClearReference>>>,
    /// The words in each object's label ([`Speech::label_words`]); made when first needed.
    label_words: OnceCell<Vec<usize>>,
}

impl<'a, N: Networks> Speech<'a, N> {
    fn key(&self, o: usize) -> &'a str {
        self.scene.class_key(self.scene.class(o))
    }

    /// Presence as the listeners hear it, of "o r v".
    fn heard(&self, o: usize, v: usize) -> [f32; COUNT] {
        let cache = self.ear.nets.expect("the speaker's ear has the cache");
        let p = cache.get(o, v).unwrap_or([0.0; COUNT]);
        heard_presence(p, self.opts.view.layout, self.scene.depth().is_some())
    }

    /// A candidate of `form` for `t` (every caller sets its parts). A candidate's words are
    /// counted from its parts ([`Expression::word_count`]) and made for the one said alone
    /// ([`Speech::speak`]).
    fn base(&self, t: usize, form: Form) -> Expression {
        Expression {
            form,
            found: true,
            ..Expression::none(t, Method::Checked)
        }
    }
    /// The words for `t` (see the module docs), made for the candidate chosen alone.
    fn speak(&self, t: usize) -> Expression {
        self.choice(t).rendered(self.scene)
    }

    /// The candidate said for `t`, its words not made. The candidates are heard shortest
    /// first, a length at a time: once one passes, no longer one can be chosen, so the rest
    /// are not heard (the choice is the one hearing them all would make).
    fn choice(&self, t: usize) -> Expression {
        // Two ends of each axis; each slot may be heard.
        let mut cands: Vec<Expression> = Vec::with_capacity(2 * self.axes().len());
        self.positions(t, &mut cands);
        let mut slots: Vec<Slot> = cands.into_iter().map(|e| Slot::Made(Some(e))).collect();
        let (mut words, mut heard) = (Vec::new(), Vec::new());
        // Every other form has at least "the <label> behind the X" or "the <label> nearest to
        // you": three words more than the label. Positions shorter than that are heard first;
        // when one passes, nothing else can be chosen (nor need be made). This bound counts
        // the target's label alone (the common case stops here); `least_other` below is the
        // tighter one.
        let short = 3 + word_count(self.scene.label(t));
        if self.hear_by_length(t, &mut slots, &mut words, &mut heard, short) {
            return self.choose(t, heard.into_iter().flatten().collect());
        }
        // The longer positions ("the cup at the bottom") below the least the other forms can
        // have in this scene, found from the labels alone, are heard next, before any is made.
        let least = self.least_other(t);
        if least > short && self.hear_by_length(t, &mut slots, &mut words, &mut heard, least) {
            return self.choose(t, heard.into_iter().flatten().collect());
        }
        // The longer forms, made as their length is reached.
        // Every object's distance to the target, once (each of these forms reads it).
        let dist: Vec<f32> = (0..self.scene.len())
            .map(|v| distance(self.scene, t, v))
            .collect();
        // At most one candidate per relation and class, one next to per class, a between
        // per pair of its pool, two to you.
        let classes = self.scene.names().len();
        slots.reserve((COUNT + 1) * classes + BETWEEN_POOL * (BETWEEN_POOL - 1) / 2 + 2);
        let fits = self.relations(t, &dist, &mut slots);
        self.next_to(t, &dist, &mut slots);
        self.betweens(t, &dist, &mut slots);
        self.to_you(t, &mut slots);
        if self.hear_by_length(t, &mut slots, &mut words, &mut heard, usize::MAX) {
            debug_assert!(at_least(&heard, least), "a candidate under the least");
            return self.choose(t, heard.into_iter().flatten().collect());
        }
        // Nothing passes: every candidate counts, those deferred too.
        for (slot, h) in slots.iter_mut().zip(heard.iter_mut()) {
            if let Slot::Deferred(spec) = *slot {
                *h = self.make(t, spec).map(|e| self.hear(t, e));
                *slot = Slot::Heard;
            }
        }
        // The soft listener is now asked about every relation the target fits (its lead, the
        // two-relation candidates): their presences computed together.
        let refs: Vec<usize> = heard
            .iter()
            .flatten()
            .filter(|s| s.fits && s.lead.is_none() && s.e.form == Form::Relation)
            .map(|s| s.e.references[0])
            .collect();
        self.prefetch(refs);
        // Everything made and heard, nothing passes: `fits` by position among those heard.
        let mut at = vec![None; heard.len()];
        let mut k = 0;
        for (slot, h) in at.iter_mut().zip(&heard) {
            if h.is_some() {
                *slot = Some(k);
                k += 1;
            }
        }
        let fits: Vec<(usize, f32)> = fits
            .iter()
            .filter_map(|&(slot, fit)| at[slot].map(|i| (i, fit)))
            .collect();
        debug_assert!(at_least(&heard, least), "a candidate under the least");
        let mut said: Vec<Said> = heard.into_iter().flatten().collect();
        let mut twos = Vec::new();
        self.pairs(t, &said, &fits, &mut twos);
        said.extend(twos.into_iter().filter(|s| s.passes));
        self.choose(t, said)
    }

    /// Hears the candidates of `slots` a length at a time, shortest first, for the lengths
    /// below `below`; a pending one is made once a length it could have is reached. True once
    /// one passes: no longer one could then be chosen, and the candidates heard, in the order
    /// they are made, are those hearing every candidate a length at a time would hear, so the
    /// choice is the same. `words` (each slot's length once made) and `heard` follow `slots`.
    fn hear_by_length(
        &self,
        t: usize,
        slots: &mut [Slot],
        words: &mut Vec<Option<usize>>,
        heard: &mut Vec<Option<Said>>,
        below: usize,
    ) -> bool {
        let words_of = |e: &Option<Expression>| e.as_ref().map(|e| e.word_count(self.scene));
        words.reserve(slots.len() - words.len());
        for slot in &slots[words.len()..] {
            words.push(match slot {
                Slot::Made(e) => words_of(e),
                Slot::Pending { .. } | Slot::Deferred(_) | Slot::Heard => None,
            });
        }
        heard.resize_with(slots.len(), || None);
        loop {
            let next = slots
                .iter()
                .zip(heard.iter())
                .zip(words.iter())
                .filter_map(|((s, h), w)| match s {
                    Slot::Made(Some(_)) if h.is_none() => *w,
                    Slot::Pending { least, .. } => Some(*least),
                    Slot::Made(_) | Slot::Deferred(_) | Slot::Heard => None,
                })
                .min()
                .filter(|&n| n < below);
            let Some(n) = next else { return false };
            for (slot, w) in slots.iter_mut().zip(words.iter_mut()) {
                if let Slot::Pending { least, spec } = *slot {
                    if least > n {
                        continue;
                    }
                    if !self.strict_alone(t, spec) {
                        *slot = Slot::Deferred(spec);
                        continue;
                    }
                    let e = self.make(t, spec);
                    *w = words_of(&e);
                    debug_assert!(w.is_none_or(|w| w >= least), "made under its least");
                    *slot = Slot::Made(e);
                }
            }
            // Before this length none passed (else it would have returned).
            let mut passed = false;
            for (k, slot) in slots.iter_mut().enumerate() {
                let ready = matches!(slot, Slot::Made(Some(_))) && words[k] == Some(n);
                if ready && heard[k].is_none() {
                    if let Slot::Made(Some(e)) = std::mem::replace(slot, Slot::Heard) {
                        let s = self.hear_counted(t, e, n);
                        passed |= s.passes;
                        heard[k] = Some(s);
                    }
                }
            }
            if passed {
                return true;
            }
        }
    }

    /// Computes together (in full blocks of the networks' lanes) the presences the soft
    /// listener asks for when it hears words with a relation to one of `refs`: every member
    /// of the class against each. They are kept in the table, so the hearings read them; the
    /// numbers are those computed one hearing at a time.
    fn prefetch(&self, mut refs: Vec<usize>) {
        let Some(cache) = self.ear.nets else { return };
        refs.sort_unstable();
        refs.dedup();
        let pairs: Vec<(usize, usize)> = self
            .members
            .iter()
            .flat_map(|&o| refs.iter().filter(move |&&v| v != o).map(move |&v| (o, v)))
            .collect();
        let mut out = Vec::with_capacity(pairs.len());
        cache.presences(self.scene, &pairs, &mut out);
    }

    fn choose(&self, t: usize, mut said: Vec<Said>) -> Expression {
        // The order of preference: shortest, another class's reference, counted from the
        // nearer end, widest lead, form.
        let order = |a: &Said, b: &Said| {
            a.words
                .cmp(&b.words)
                .then(a.same_class.cmp(&b.same_class))
                .then(a.rank.cmp(&b.rank))
                .then(b.lead.unwrap_or(0.0).total_cmp(&a.lead.unwrap_or(0.0)))
                .then(form_order(a.e.form).cmp(&form_order(b.e.form)))
        };
        if let Some(first) = said.iter().filter(|s| s.passes).min_by(|a, b| order(a, b)) {
            let tied = |s: &&Said| s.passes && order(s, first).is_eq();
            // Usually the first is the only one (no list made then).
            let mut e = if said.iter().filter(tied).count() == 1 {
                self.informative(t, &[first])
            } else {
                self.informative(t, &said.iter().filter(tied).collect::<Vec<_>>())
            };
            e.unique = true;
            return e;
        }
        // Nothing passes: a single form whose rule holds for the target, widest lead first.
        let leads: Vec<Option<f32>> = said
            .iter()
            .map(|s| (s.fits && s.e.form != Form::Relations).then(|| self.lead(t, s)))
            .collect();
        for (s, lead) in said.iter_mut().zip(leads) {
            s.lead = lead.or(s.lead);
        }
        let fallback = said
            .iter()
            .filter(|s| s.fits && s.e.form != Form::Relations)
            .max_by(|a, b| {
                a.lead
                    .unwrap_or(0.0)
                    .total_cmp(&b.lead.unwrap_or(0.0))
                    .then(b.words.cmp(&a.words))
            });
        let mut e = match fallback {
            Some(s) => {
                let mut e = s.e.clone();
                e.lead = s.lead;
                e
            }
            None => {
                // The ordinal from the left, when there is a word for it; else the class.
                let rank = self.rank(t, Axis::X, false);
                let mut e = self.base(t, Form::Position);
                e.position = Some(Position {
                    axis: Axis::X,
                    from_end: false,
                    rank,
                });
                if rank > MAX_RANK {
                    e = self.base(t, Form::Type);
                }
                let s = self.hear(t, e);
                let lead = self.lead(t, &s);
                let mut e = s.e;
                e.lead = Some(lead);
                e
            }
        };
        e.unique = false;
        e
    }

    /// Of tied candidates, the one with the highest RIN informativeness (relations), else the
    /// first; its lead set.
    fn informative(&self, t: usize, tied: &[&Said]) -> Expression {
        let mut best = tied[0];
        if tied.len() > 1 && tied.iter().all(|s| s.e.form == Form::Relation) {
            let mut cands: Vec<Candidate> = tied
                .iter()
                .map(|s| Candidate {
                    relation: s.e.relations[0],
                    reference: s.e.references[0],
                    presence: s.e.presence.unwrap_or(0.0),
                    informativeness: f32::NAN,
                })
                .collect();
            self.nets.with_work(self.scene, |w| {
                self.nets.score(w, self.scene, t, &mut cands)
            });
            let k = (0..cands.len())
                .reduce(|a, b| {
                    if cands[b].informativeness > cands[a].informativeness {
                        b
                    } else {
                        a
                    }
                })
                .unwrap_or(0);
            best = tied[k];
            let mut e = best.e.clone();
            e.informativeness = Some(cands[k].informativeness);
            e.lead = best.lead;
            return e;
        }
        let mut e = best.e.clone();
        e.lead = best.lead;
        e
    }
}

/// The speech for the class of `members`: presences of every (member, other) pair.
fn speech<'a, N: Networks>(
    nets: &'a N,
    scene: &'a Scene,
    opts: &'a Options,
    members: &'a [usize],
    cache: &'a Cache<'a, N>,
) -> Speech<'a, N> {
    Speech {
        nets,
        scene,
        opts,
        ear: Ear::new(Some(cache), scene, Hearing::robot(opts)),
        members,
        clear: RefCell::new(Vec::new()),
        label_words: OnceCell::new(),
    }
}

/// The bare class name for a target alone in its class.
fn alone(scene: &Scene, t: usize) -> Expression {
    let mut e = Expression::bare(scene, t, true, Method::Checked);
    e.lead = Some(1.0);
    e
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
    let members = scene.members(ct);
    if members.len() == 1 {
        return Ok(alone(scene, t));
    }
    let c = cache(nets, scene, members);
    Ok(speech(nets, scene, opts, members, &c).speak(t))
}

/// Every object described by the checked speaker: the presences are computed once per class;
/// `result[t] == describe(t)`.
pub fn describe_all<N: Networks>(nets: &N, scene: &Scene, opts: &Options) -> Vec<Expression> {
    let mut out: Vec<Option<Expression>> = vec![None; scene.len()];
    for c in 0..scene.names().len() as u32 {
        let members = scene.members(c);
        if let [only] = members {
            out[*only] = Some(alone(scene, *only));
            continue;
        }
        let cached = cache(nets, scene, members);
        let s = speech(nets, scene, opts, members, &cached);
        for &t in members {
            out[t] = Some(s.speak(t));
        }
    }
    out.into_iter()
        .enumerate()
        .map(|(t, e)| e.unwrap_or_else(|| Expression::none(t, Method::Checked)))
        .collect()
}

mod cache;
mod candidates;
mod hearing;
mod strict;

#[cfg(test)]
mod tests;
