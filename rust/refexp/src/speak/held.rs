//! Words that outlive the frame they were said in (for the stateful speaker,
//! [`crate::speaker`]): what a listener hears ([`Words::phrase`], classes by key), and the
//! check of such words in a new frame, grounded again on that frame's objects.

use crate::expression::Expression;
use crate::grammar::{Form, Landmark, Phrase, Qualifier};
use crate::listen::proximity::distance;
use crate::listen::{fitted, heard_presence, Ear, Hearing, Presences};
use crate::nets::Networks;
use crate::options::Options;
use crate::scene::Scene;

/// Words as said: the phrase a listener hears and the expression they came from (whose
/// object indices belong to its own frame).
#[derive(Clone, Debug, PartialEq)]
pub struct Words {
    pub phrase: Phrase,
    said: Expression,
}

impl Words {
    /// The words of a (camera-frame) expression; None when it says nothing.
    pub fn of(e: &Expression, scene: &Scene) -> Option<Words> {
        e.found.then(|| Words {
            phrase: e.phrase(scene),
            said: e.clone(),
        })
    }

    /// Whether two are the same words (the same phrase said the same way).
    pub fn same(&self, other: &Words) -> bool {
        let style = |w: &Words| {
            let q: Vec<_> = w.said.qualifiers.iter().map(|q| q.map(|x| x.1)).collect();
            (w.said.form, w.said.style, w.said.nearest, q)
        };
        self.phrase == other.phrase && style(self) == style(other)
    }

    /// How many words they are.
    pub fn len(&self) -> usize {
        self.said.text.split(' ').count()
    }

    /// Always false: words say something.
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// The reference phrases of `phrase`, in the order of an expression's references.
fn references(phrase: &Phrase) -> Vec<&Phrase> {
    phrase
        .qualifiers
        .iter()
        .flat_map(|q| match q {
            Qualifier::Relations { reference, .. } => vec![reference.as_ref()],
            Qualifier::Nearest(Landmark::Object(p)) | Qualifier::Farthest(Landmark::Object(p)) => {
                vec![p.as_ref()]
            }
            Qualifier::Between(a, b) => vec![a.as_ref(), b.as_ref()],
            _ => Vec::new(),
        })
        .collect()
}

/// The listener check of `words` for target `t` of `scene`: the soft listener picks `t` with
/// a lead of at least `opts.min_lead`, and the strict listener picks `t` alone. Returns the
/// expression of those words in `scene` (each reference grounded on the object that fits
/// `t` best, `unique` when the check passes) and whether it passes; None when a reference
/// has no object at all.
pub fn check<N: Networks>(
    nets: &N,
    scene: &Scene,
    t: usize,
    words: &Words,
    opts: &Options,
) -> Option<(Expression, bool)> {
    let ear = Ear::new(Some(nets), scene, Hearing::robot(opts));
    let scores = ear.hear(&words.phrase);
    let (passes, lead) = scores.verdict(t, opts.min_lead);
    let mut e = words.said.clone();
    e.target = t;
    let refs = references(&words.phrase);
    let mut grounded = Vec::with_capacity(refs.len());
    for (k, r) in refs.iter().enumerate() {
        let objects: Vec<usize> = ear
            .references(r)
            .0
            .iter()
            .copied()
            .filter(|&v| v != t && !grounded.contains(&v))
            .collect();
        let v = match e.form {
            Form::Relation | Form::Relations => {
                let rels = match (&words.phrase.qualifiers.get(k), e.form) {
                    (Some(Qualifier::Relations { relations, .. }), _) => relations.clone(),
                    _ => e.relations.clone(),
                };
                let pairs: Vec<(usize, usize)> = objects.iter().map(|&v| (t, v)).collect();
                let mut p = Vec::new();
                if !pairs.is_empty() {
                    nets.presences(scene, &pairs, &mut p);
                }
                let depth = scene.depth().is_some();
                objects
                    .iter()
                    .zip(&p)
                    .map(|(&v, p)| {
                        let heard = heard_presence(*p, opts.view.layout, depth);
                        let fit: f32 = rels.iter().map(|r| fitted(heard[r.index()])).product();
                        (v, fit * (-distance(scene, t, v) / opts.sigma).exp())
                    })
                    .filter(|x| x.1 > 0.0)
                    .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
                    .map(|x| x.0)
            }
            _ => objects
                .iter()
                .copied()
                .min_by(|&a, &b| distance(scene, t, a).total_cmp(&distance(scene, t, b))),
        }?;
        grounded.push(v);
    }
    e.reference = grounded.first().copied();
    e.references = grounded;
    e.unique = passes;
    e.lead = Some(lead.max(0.0));
    e.continuity = None;
    Some((e.rendered(scene), passes))
}
