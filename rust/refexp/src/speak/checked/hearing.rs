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

/// A candidate's words as the speaker hears them: its relations to their objects where
/// [`relations_said`] gives them, else its qualifiers.
struct Words<'e> {
    said: Option<Said2<'e>>,
    qualifiers: Vec<Qualifier>,
}

impl Words<'_> {
    /// Words with a relation: heard by the strict listener first.
    fn relational(&self) -> bool {
        self.said.is_some()
            || self
                .qualifiers
                .iter()
                .any(|q| matches!(q, Qualifier::Relations { .. }))
    }
}

impl<N: Networks> Speech<'_, N> {
    fn words<'e>(&self, e: &'e Expression) -> Words<'e> {
        let said = relations_said(e);
        let qualifiers = match said {
            Some(_) => Vec::new(),
            None => e.qualifiers_said(self.scene),
        };
        Words { said, qualifiers }
    }

    /// The candidate `e`, heard ([`Speech::hear_counted`]).
    pub(super) fn hear(&self, t: usize, e: Expression) -> Said {
        let words = e.word_count(self.scene);
        self.hear_counted(t, e, words)
    }

    /// The candidate `e` of `words` words, heard. Words with a relation (whose soft hearing
    /// needs presences) are heard by the strict listener first, and by the soft one too only
    /// when the strict one picks the target alone (else the words cannot pass); other words
    /// by both at once.
    pub(super) fn hear_counted(&self, t: usize, e: Expression, words: usize) -> Said {
        debug_assert_eq!(words, e.word_count(self.scene), "{}", self.text(&e));
        let said = self.words(&e);
        let (strict, verdict) = if said.relational() {
            let strict = self.listen(&e, &said, false).strict;
            let verdict = (referent(&strict, 0.0) == Some(t))
                .then(|| self.listen(&e, &said, true).verdict(t, self.opts.min_lead));
            (strict, verdict)
        } else {
            let scores = self.listen(&e, &said, true);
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
            words,
            rank: e.position.map_or(0, |p| p.rank),
            e,
            same_class,
            passes,
            fits,
            lead,
        }
    }

    /// `e`'s words, for a failed check's message.
    pub(super) fn text(&self, e: &Expression) -> String {
        e.clone().rendered(self.scene).text
    }

    /// The soft lead of a candidate heard (the soft listener asked now if it was not yet).
    pub(super) fn lead(&self, t: usize, s: &Said) -> f32 {
        s.lead.unwrap_or_else(|| {
            let scores = self.listen(&s.e, &self.words(&s.e), true);
            signed_lead(&scores.soft, t)
        })
    }

    /// The listeners' scores of `e`'s `words`, without its phrase: its relations from their
    /// objects (`Ear::hear_relations`), other words from the class and the qualifiers
    /// (`Ear::hear_in`); both listeners' when `soft_too`, else the strict listener's (the
    /// soft scores all 0). Debug builds check them against the listener hearing `e`'s
    /// phrase.
    fn listen(&self, e: &Expression, words: &Words<'_>, soft_too: bool) -> Scores {
        let scores = match &words.said {
            Some(said) => self
                .ear
                .hear_relations(self.members, said.as_slice(), soft_too),
            None => {
                let class = self.scene.class(e.target);
                self.ear.hear_in(class, &words.qualifiers, soft_too)
            }
        };
        if cfg!(debug_assertions) {
            let heard = self.ear.hear(&e.phrase(self.scene));
            if soft_too {
                assert_eq!(scores, heard, "hearing {:?}", self.text(e));
            } else {
                assert_eq!(scores.strict, heard.strict, "hearing {:?}", self.text(e));
            }
        }
        scores
    }
}
