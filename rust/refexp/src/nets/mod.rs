//! The networks: where relation presence (RPN) and informativeness (RIN) come from.
//!
//! * [`Networks`]: what the speakers and listeners ask of them (a trait, so that tests plug in
//!   rule-based stand-ins);
//! * [`mlp`]: dense layers; [`model`]: RPN + RIN; [`weights`]: their file format;
//!   [`kernel`]: their batched evaluation, with the instruction set chosen at run time.

pub mod kernel;
pub mod mlp;
pub mod model;
pub mod weights;

use crate::relation::{Relation, COUNT};
use crate::scene::Scene;

/// One candidate relation "subject `relation` reference" with its scores.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    pub relation: Relation,
    pub reference: usize,
    pub presence: f32,
    pub informativeness: f32,
}

/// What [`Networks::candidates`] is asked: Eq. 1 for one subject.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Query {
    /// The subject object.
    pub subject: usize,
    /// A relation is a candidate when its presence is strictly above this.
    pub threshold: f32,
    /// The relations asked about, a bit per relation index.
    pub mask: u8,
    /// Whether to score the candidates with RIN (otherwise their informativeness is NaN).
    pub scored: bool,
}

/// Bit mask with every relation set.
pub const ALL_RELATIONS: u8 = (1 << COUNT) - 1;

/// A subject's references by relation, as sets of object indices (what
/// [`Networks::reference_sets`] gives): relation r's set is `bits[r * words..(r + 1) * words]`,
/// bit `j % 64` of word `j / 64` for object j.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RefSets {
    words: usize,
    bits: Vec<u64>,
}

impl RefSets {
    /// Every set empty, for a scene of `n` objects.
    pub fn clear(&mut self, n: usize) {
        self.words = n.div_ceil(64);
        self.bits.clear();
        self.bits.resize(COUNT * self.words, 0);
    }

    /// Relation r's set.
    pub fn of(&self, r: usize) -> &[u64] {
        &self.bits[r * self.words..(r + 1) * self.words]
    }

    /// Adds the objects of `mask` (bit l: object `j0 + l`; `j0` a multiple of 64 or the
    /// mask within one word) to relation r's set.
    pub fn add(&mut self, r: usize, j0: usize, mask: u64) {
        self.bits[r * self.words + j0 / 64] |= mask << (j0 % 64);
    }

    /// Adds object `j` to relation r's set.
    pub fn insert(&mut self, r: usize, j: usize) {
        self.bits[r * self.words + j / 64] |= 1 << (j % 64);
    }

    /// Relation r's objects in increasing order.
    pub fn iter(&self, r: usize) -> SetBits<'_> {
        let words = self.of(r);
        SetBits {
            word: words.first().copied().unwrap_or(0),
            words,
            k: 0,
        }
    }
}

/// The objects of one of [`RefSets`]' sets, in increasing order.
pub struct SetBits<'a> {
    words: &'a [u64],
    /// The index of the word being read.
    k: usize,
    /// What is left of that word.
    word: u64,
}

impl Iterator for SetBits<'_> {
    type Item = usize;

    fn next(&mut self) -> Option<usize> {
        while self.word == 0 {
            self.k += 1;
            self.word = *self.words.get(self.k)?;
        }
        let b = self.word.trailing_zeros() as usize;
        self.word &= self.word - 1;
        Some(self.k * 64 + b)
    }
}

impl Query {
    /// Every relation, for `subject`.
    pub fn all(subject: usize, threshold: f32, scored: bool) -> Query {
        Query {
            subject,
            threshold,
            mask: ALL_RELATIONS,
            scored,
        }
    }
}

/// Where relation presence and informativeness come from. [`crate::nets::model::Model`] is the real
/// one (batched kernels); tests plug in others.
pub trait Networks: Sync {
    /// Per-scene working memory: prepared once per call, then reused for every pair.
    type Work: Clone + Send + Sync;
    /// Working memory for `scene`.
    fn work(&self, scene: &Scene) -> Self::Work;
    /// Runs `f` with working memory for `scene`; implementations may reuse memory between
    /// calls (the model keeps one per thread).
    fn with_work<R>(&self, scene: &Scene, f: impl FnOnce(&mut Self::Work) -> R) -> R {
        f(&mut self.work(scene))
    }
    /// p(r) for every relation, for each pair `(a, b)` ("a r b") of `scene`; one row per pair
    /// is appended to `out`.
    fn presence(
        &self,
        w: &mut Self::Work,
        scene: &Scene,
        pairs: &[(usize, usize)],
        out: &mut Vec<[f32; COUNT]>,
    );
    /// Eq. 1 for subject `q.subject`: every (r, j) with r in `q.mask` and p(r) >
    /// `q.threshold`, appended to `out` in order of j, then r. Scored by RIN when `q.scored`;
    /// otherwise their informativeness is NaN until [`Networks::score`].
    fn candidates(&self, w: &mut Self::Work, scene: &Scene, q: Query, out: &mut Vec<Candidate>);
    /// RIN scores of candidates of subject `i` (the numbers `candidates` gives when scored).
    fn score(&self, w: &mut Self::Work, scene: &Scene, i: usize, cands: &mut [Candidate]);
    /// The references of [`Networks::candidates`] (`q.scored` is not looked at) as sets by
    /// relation, without the candidates themselves: `sets` is cleared for `scene` first.
    fn reference_sets(&self, w: &mut Self::Work, scene: &Scene, q: Query, sets: &mut RefSets) {
        sets_of_candidates(self, w, scene, q, sets);
    }
}

/// [`Networks::reference_sets`] made from [`Networks::candidates`].
pub fn sets_of_candidates<N: Networks + ?Sized>(
    net: &N,
    w: &mut N::Work,
    scene: &Scene,
    q: Query,
    sets: &mut RefSets,
) {
    sets.clear(scene.len());
    let mut c = Vec::new();
    net.candidates(w, scene, Query { scored: false, ..q }, &mut c);
    for c in &c {
        sets.insert(c.relation.index(), c.reference);
    }
}

#[cfg(test)]
pub(crate) mod testnet {
    //! A rule-based stand-in for the networks, so selection can be tested with known answers.
    use super::*;
    use crate::geom::BoxXywh;

    /// The relations of a presence vector above the threshold, in [`Relation::ALL`] order.
    #[inline]
    fn present(p: &[f32; COUNT], threshold: f32) -> impl Iterator<Item = Relation> + '_ {
        Relation::ALL
            .into_iter()
            .filter(move |r| p[r.index()] > threshold)
    }

    /// A scene of normalised `(x, y, w, h)` boxes, for tests.
    pub fn scene(boxes: &[[f32; 4]], labels: &[&str]) -> Scene {
        Scene::new(boxes, crate::geom::BoxFormat::Xywh, None, labels).expect("a valid scene")
    }

    /// Presence 1 wherever the paper's rule holds, informativeness decreasing with the
    /// distance between box centres.
    pub struct RuleNet;

    fn presence_of(scene: &Scene, t: usize, r: usize) -> [f32; COUNT] {
        Relation::ALL.map(|x| f32::from(u8::from(scene.rule_holds(x, t, r))))
    }

    fn informativeness_of(t: &BoxXywh, r: &BoxXywh) -> f32 {
        let dx = (t[0] + t[2] / 2.0) - (r[0] + r[2] / 2.0);
        let dy = (t[1] + t[3] / 2.0) - (r[1] + r[3] / 2.0);
        1.0 / (1.0 + (dx * dx + dy * dy).sqrt())
    }

    impl Networks for RuleNet {
        type Work = ();
        fn work(&self, _: &Scene) {}
        fn presence(
            &self,
            _: &mut (),
            scene: &Scene,
            pairs: &[(usize, usize)],
            out: &mut Vec<[f32; COUNT]>,
        ) {
            out.extend(pairs.iter().map(|&(i, j)| presence_of(scene, i, j)));
        }
        fn candidates(&self, _: &mut (), scene: &Scene, q: Query, out: &mut Vec<Candidate>) {
            let (i, threshold, mask, scored) = (q.subject, q.threshold, q.mask, q.scored);
            let b = scene.boxes();
            for j in (0..scene.len()).filter(|&j| j != i) {
                let p = presence_of(scene, i, j);
                for r in present(&p, threshold).filter(|r| mask & (1 << r.index()) != 0) {
                    out.push(Candidate {
                        relation: r,
                        reference: j,
                        presence: p[r.index()],
                        informativeness: if scored {
                            informativeness_of(&b[i], &b[j])
                        } else {
                            f32::NAN
                        },
                    });
                }
            }
        }
        fn score(&self, _: &mut (), scene: &Scene, i: usize, cands: &mut [Candidate]) {
            let b = scene.boxes();
            for c in cands {
                c.informativeness = informativeness_of(&b[i], &b[c.reference]);
            }
        }
    }
}

#[cfg(test)]
mod set_tests {
    use super::*;

    #[test]
    fn a_sets_objects_come_in_order_across_its_words() {
        let mut sets = RefSets::default();
        sets.clear(200);
        let objects = [0usize, 5, 63, 64, 130, 191, 199];
        for &j in &objects {
            sets.insert(2, j);
        }
        sets.add(4, 128, 0b101);
        assert_eq!(sets.iter(2).collect::<Vec<_>>(), objects);
        assert_eq!(sets.iter(4).collect::<Vec<_>>(), [128, 130]);
        assert_eq!(sets.iter(0).count(), 0);
        sets.clear(0);
        assert_eq!(sets.iter(2).count(), 0);
    }
}
