//! Choosing what to say: the paper's learned method and the KRREG baseline.

pub mod krreg;
pub mod learned;

use crate::error::{input_err, Result};
use crate::relation::{Relation, COUNT};
use crate::scene::BoxXywh;

/// Where relation presence and informativeness come from. [`crate::model::Model`] is the real
/// one; tests plug in others.
pub trait Networks: Sync {
    /// Per-call working memory, allocated once per call and reused for every pair.
    type Scratch;
    /// Fresh scratch space.
    fn scratch(&self) -> Self::Scratch;
    /// p(r) for every relation of "t r reference".
    fn presence(&self, s: &mut Self::Scratch, t: &BoxXywh, r: &BoxXywh) -> [f32; COUNT];
    /// c(r) of "t rel reference".
    fn informativeness(
        &self,
        s: &mut Self::Scratch,
        t: &BoxXywh,
        r: &BoxXywh,
        rel: Relation,
    ) -> f32;
}

/// Settings shared by both methods.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// A relation is present when its RPN probability is strictly above this (the paper: 0.5).
    pub threshold: f32,
}

impl Default for Options {
    fn default() -> Self {
        Options { threshold: 0.5 }
    }
}

impl Options {
    /// Options with a checked threshold.
    pub fn new(threshold: f32) -> Result<Options> {
        if !(threshold.is_finite() && (0.0..1.0).contains(&threshold)) {
            return Err(input_err!(
                "threshold must be a number in [0, 1), got {threshold}"
            ));
        }
        Ok(Options { threshold })
    }
}

/// The relations of a presence vector above the threshold, in [`Relation::ALL`] order.
#[inline]
pub(crate) fn present(p: &[f32; COUNT], threshold: f32) -> impl Iterator<Item = Relation> + '_ {
    Relation::ALL
        .into_iter()
        .filter(move |r| p[r.index()] > threshold)
}

#[cfg(test)]
pub(crate) mod testnet {
    //! A rule-based stand-in for the networks, so selection can be tested with known answers.
    use super::*;

    /// Presence 1 wherever the paper's rule holds, informativeness decreasing with the
    /// distance between box centres.
    pub struct RuleNet;

    impl Networks for RuleNet {
        type Scratch = ();
        fn scratch(&self) {}
        fn presence(&self, _: &mut (), t: &BoxXywh, r: &BoxXywh) -> [f32; COUNT] {
            Relation::ALL.map(|x| if x.rule_holds(t, r) { 1.0 } else { 0.0 })
        }
        fn informativeness(&self, _: &mut (), t: &BoxXywh, r: &BoxXywh, _: Relation) -> f32 {
            let dx = (t[0] + t[2] / 2.0) - (r[0] + r[2] / 2.0);
            let dy = (t[1] + t[3] / 2.0) - (r[1] + r[3] / 2.0);
            1.0 / (1.0 + (dx * dx + dy * dy).sqrt())
        }
    }
}
