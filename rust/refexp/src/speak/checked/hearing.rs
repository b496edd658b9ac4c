//! How the checked speaker hears a candidate of its own: without building its phrase (its
//! references are said clearly, so both listeners take each to mean its one object), the
//! strict listener first for words with a relation; debug builds check every hearing
//! against the listener hearing the phrase.

use super::*;

/// The relations a candidate says, each group with its reference, as
/// [`Expression::phrase`] groups them: every relation to the one reference, or relation k to
/// reference k (at most two).
struct Said2<'e> {
    groups: [(&'e [Relation], usize); 2],
    len: usize,
}

impl<'e> Said2<'e> {
    fn as_slice(&self) -> &[(&'e [Relation], usize)] {
        &self.groups[..self.len]
    }
}

/// What a candidate of the speaker's own (one or two relations, every reference said
/// clearly, so that both listeners take each reference phrase to mean its object alone)
/// says; None for other words, which are heard from their qualifiers.
fn relations_said(e: &Expression) -> Option<Said2<'_>> {
    if !matches!(e.form, Form::Relation | Form::Relations) || e.relations.is_empty() {
        return None;
    }
    match e.references[..] {
        [v] => Some(Said2 {
            groups: [(&e.relations[..], v), (&[], v)],
            len: 1,
        }),
        [v, w] if e.relations.len() >= 2 => Some(Said2 {
            groups: [(&e.relations[..1], v), (&e.relations[1..2], w)],
            len: 2,
        }),
        _ => None,
    }
}

impl<N: Networks> Speech<'_, N> {
    /// The rendered candidate `e`, heard. Words with a relation (whose soft hearing needs
    /// presences) are heard by the strict listener first, and by the soft one too only when
    /// the strict one picks the target alone (else the words cannot pass); other words by
    /// both at once.
    pub(super) fn hear(&self, t: usize, e: Expression) -> Said {
        // Heard without a phrase: the speaker's own relations from their objects
        // (`Ear::hear_relations`), other words from their qualifiers.
        let said = relations_said(&e);
        let qualifiers = match said {
            Some(_) => Vec::new(),
            None => e.qualifiers_said(self.scene),
        };
        let listen = |soft_too: bool| match &said {
            Some(said) => self.listen_relations(&e, said, soft_too),
            None => self.listen(&e, &qualifiers, soft_too),
        };
        let relational = said.is_some()
            || qualifiers
                .iter()
                .any(|q| matches!(q, Qualifier::Relations { .. }));
        let (strict, verdict) = if relational {
            let strict = listen(false).strict;
            let verdict = (referent(&strict, 0.0) == Some(t))
                .then(|| listen(true).verdict(t, self.opts.min_lead));
            (strict, verdict)
        } else {
            let scores = listen(true);
            let verdict = scores.verdict(t, self.opts.min_lead);
            (scores.strict, Some(verdict))
        };
        let fits = strict.iter().any(|&(o, s)| o == t && s > 0.0);
        if cfg!(debug_assertions) {
            self.assert_strict(t, &e, &strict);
        }
        let (passes, lead) = match verdict {
            Some((passes, lead)) => (passes, Some(lead)),
            None => (false, None),
        };
        let same_class = e
            .references
            .iter()
            .any(|&v| self.scene.class(v) == self.scene.class(t));
        Said {
            words: word_count(&e.text),
            rank: e.position.map_or(0, |p| p.rank),
            e,
            same_class,
            passes,
            fits,
            lead,
        }
    }

    /// The soft lead of a candidate heard (the soft listener asked now if it was not yet).
    pub(super) fn lead(&self, t: usize, s: &Said) -> f32 {
        s.lead.unwrap_or_else(|| {
            let scores = match relations_said(&s.e) {
                Some(said) => self.listen_relations(&s.e, &said, true),
                None => self.listen(&s.e, &s.e.qualifiers_said(self.scene), true),
            };
            signed_lead(&scores.soft, t)
        })
    }

    /// The listeners' scores of `e`, whose words say `qualifiers` of the target (its
    /// class known: the class's objects are the candidates): both listeners' when
    /// `soft_too`, else the strict listener's (the soft scores all 0).
    fn listen(&self, e: &Expression, qualifiers: &[Qualifier], soft_too: bool) -> Scores {
        let class = self.scene.class(e.target);
        let scores = self.ear.hear_in(class, qualifiers, soft_too);
        if cfg!(debug_assertions) {
            let heard = self.ear.hear(&e.phrase(self.scene));
            if soft_too {
                assert_eq!(scores, heard, "hearing {:?}", e.text);
            } else {
                assert_eq!(scores.strict, heard.strict, "hearing {:?}", e.text);
            }
        }
        scores
    }

    /// The listeners' scores of `e`, whose words are the relations `said` to references
    /// said clearly ([`relations_said`]), without its phrase: both listeners' when
    /// `soft_too`, else the strict listener's (the soft scores all 0). Debug builds check
    /// them against the listener hearing `e`'s phrase.
    fn listen_relations(&self, e: &Expression, said: &Said2<'_>, soft_too: bool) -> Scores {
        let scores = self
            .ear
            .hear_relations(self.members, said.as_slice(), soft_too);
        if cfg!(debug_assertions) {
            let phrase = e.phrase(self.scene);
            if soft_too {
                assert_eq!(scores, self.ear.hear(&phrase), "hearing {:?}", e.text);
            } else {
                assert_eq!(
                    scores.strict,
                    self.ear.hear_strict(&phrase),
                    "hearing {:?}",
                    e.text
                );
            }
        }
        scores
    }
}
