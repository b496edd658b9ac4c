//! The strict listener's verdict on a candidate before its words are made: what
//! [`Speech::hear`] asserts against the listener, and what lets the speaker leave
//! candidates that cannot pass unmade until nothing else passes.

use super::*;
use crate::listen::proximity::{between_holds, to_objects_alone};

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
        let (scene, members) = (self.scene, self.members);
        match spec {
            Spec::Relation { r, v, .. } => self.rules_alone(t, &[(r, v)]),
            Spec::NextTo(v) => to_objects_alone(scene, members, &[v], false, t),
            Spec::Between(a, b) => self.alone(t, |o| between_holds(scene, o, &[a], &[b])),
        }
    }

    /// Whether the strict listener takes "the <K> r1 the <v1> (and r2 the <v2>)", each
    /// reference said clearly, to mean `t` alone (its relation rule, to each reference).
    pub(super) fn rules_alone(&self, t: usize, said: &[(Relation, usize)]) -> bool {
        self.alone(t, |o| {
            said.iter().all(|&(r, v)| self.ear.rules_hold(o, &[r], v))
        })
    }

    /// Whether the strict listener's scores of the class's objects single out `t`, the
    /// scores being 1 where `holds` and 0 elsewhere: `t` alone holds.
    fn alone(&self, t: usize, holds: impl Fn(usize) -> bool) -> bool {
        holds(t) && self.members.iter().all(|&o| o == t || !holds(o))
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
            assert_eq!(alone, heard, "the strict verdict on {:?}", self.text(e));
        }
    }
}
