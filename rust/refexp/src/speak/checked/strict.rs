//! The strict listener's verdict on a candidate before its words are made: what
//! [`Speech::hear`] asserts against the listener, and what lets the speaker leave
//! candidates that cannot pass unmade until nothing else passes.

use super::*;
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
        match spec {
            Spec::Relation { r, v, .. } => self.rules_alone(t, &[(r, v)]),
            Spec::NextTo(v) => self.alone(t, to_objects(scene, members, &[v], false).1),
            Spec::Between(a, b) => self.alone(t, between(scene, members, &[a], &[b]).1),
        }
    }

    /// Whether the strict listener takes "the <K> r1 the <v1> (and r2 the <v2>)", each
    /// reference said clearly, to mean `t` alone (its relation rule, to each reference).
    pub(super) fn rules_alone(&self, t: usize, said: &[(Relation, usize)]) -> bool {
        let mut strict = vec![1.0f32; self.members.len()];
        for &(r, v) in said {
            let s = self.ear.strict_relations(self.members, &[r], &[v]);
            strict.iter_mut().zip(s).for_each(|(a, b)| *a *= b);
        }
        self.alone(t, strict)
    }

    /// Whether the strict scores of the class's objects single out `t`.
    fn alone(&self, t: usize, strict: Vec<f32>) -> bool {
        let scores: Vec<(usize, f32)> = self.members.iter().copied().zip(strict).collect();
        referent(&scores, 0.0) == Some(t)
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
