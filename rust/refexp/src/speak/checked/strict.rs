//! The strict listener's verdict on a candidate before its words are made: what
//! [`Speech::hear`] asserts against the listener, and what lets the speaker leave
//! candidates that cannot pass unmade until nothing else passes.

use super::*;
use crate::listen::heard_rule;
use crate::listen::proximity::to_objects;

impl Spec {
    /// What a made candidate says, for the forms a spec makes.
    fn of(e: &Expression) -> Option<Spec> {
        match (e.form, &e.relations[..], &e.references[..]) {
            (Form::Relation, [r], [v]) => Some(Spec::Relation {
                r: *r,
                v: *v,
                presence: e.presence.unwrap_or(0.0),
            }),
            (Form::NextTo, _, [v]) => Some(Spec::NextTo(*v)),
            (Form::Between, _, [a, b]) => Some(Spec::Between(*a, *b)),
            _ => None,
        }
    }
}

/// The relations of a two-relation candidate, each with its reference.
fn two(e: &Expression) -> Vec<(Relation, usize)> {
    e.relations
        .iter()
        .copied()
        .zip(e.references.iter().copied())
        .collect()
}

impl<N: Networks> Speech<'_, N> {
    /// Whether the strict listener takes the words of `spec` ("the <K> to the left of the
    /// <v>", "next to the <v>", "between the <a> and the <b>"; K the target's class) to mean
    /// `t` alone, with the listener's own rules. A clear reference means its object alone to
    /// the strict listener, so this is its verdict on those words however the references are
    /// said (asserted where they are heard).
    pub(super) fn strict_alone(&self, t: usize, spec: Spec) -> bool {
        let (scene, members) = (self.scene, &self.members);
        let alone = |strict: Vec<f32>| {
            let scores: Vec<(usize, f32)> = members.iter().copied().zip(strict).collect();
            referent(&scores, 0.0) == Some(t)
        };
        match spec {
            Spec::Relation { r, v, .. } => self.rules_alone(t, &[(r, v)]),
            Spec::NextTo(v) => alone(to_objects(scene, members, &[v], false).1),
            Spec::Between(a, b) => alone(between(scene, members, &[a], &[b]).1),
        }
    }

    /// Whether the strict listener takes "the <K> r1 the <v1> (and r2 the <v2>)", each
    /// reference said clearly, to mean `t` alone: every rule holds of `t` to its reference,
    /// and not all of them of any other object of K (one's own reference never counts).
    pub(super) fn rules_alone(&self, t: usize, said: &[(Relation, usize)]) -> bool {
        let (scene, layout) = (self.scene, self.opts.view.layout);
        let fits = |o: usize| {
            said.iter()
                .all(|&(r, v)| v != o && heard_rule(scene, layout, r, o, v))
        };
        fits(t) && self.members.iter().all(|&o| o == t || !fits(o))
    }

    /// Panics unless [`Speech::strict_alone`] (or, for two relations,
    /// [`Speech::rules_alone`]) gives the verdict the strict listener gave on `e`'s words
    /// (`strict`, its scores).
    pub(super) fn assert_strict(&self, t: usize, e: &Expression, strict: &[(usize, f32)]) {
        let alone = match (e.form, Spec::of(e)) {
            (Form::Relations, _) => Some(self.rules_alone(t, &two(e))),
            (_, Some(spec)) => Some(self.strict_alone(t, spec)),
            _ => None,
        };
        if let Some(alone) = alone {
            let heard = referent(strict, 0.0) == Some(t);
            assert_eq!(alone, heard, "the strict verdict on {:?}", e.text);
        }
    }
}
