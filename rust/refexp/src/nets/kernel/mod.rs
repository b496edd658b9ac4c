//! Batched evaluation of RPN and RIN: many box pairs at once, with the instruction set chosen
//! at run time.
//!
//! Both networks start with a dense layer over "target box, reference box (, one-hot
//! relation)". That layer splits into a target part and a reference part, so its
//! pre-activation for a pair (i, j) is `T[i] + R[j]`:
//! * `R[j]` is computed once per object and scene (`Net::reference_with`);
//! * `T[i]` is computed once per subject (`Net::target_with`). It holds the bias, and for
//!   RIN the one-hot relation, which selects one of six bias vectors.
//!
//! The pair's first layer is then `width` additions instead of `8 x width` multiply-adds. The
//! remaining layers run on blocks of `L` pairs ("lanes"), stored as `[unit][lane]`. Every
//! weight is broadcast against `L` pairs, and the compiler vectorises that. A mirror-tied
//! layer (weights `[[A, B], [B, A]]`, as `refexp train --mirror` makes the hidden ones) runs
//! on its inputs' sums and differences with half the multiply-adds (`tied::Tied`), and so
//! does RPN's output layer where the mirror ties it (`mirror_out::MirrorOut`); their numbers
//! differ from the plain layers' by rounding only. On the 8-lane paths RIN's candidates keep
//! their units across the vector through its tied second layer (`by_pair`), which gives the
//! same bits as the transposed way with fewer instructions.
//!
//! Each lane does the same operations in the same order whatever the block width, the block it
//! sits in or the other lanes, so a pair's result does not depend on how it was batched. The
//! instruction sets differ only in fused multiply-add:
//! * [`Isa::Avx2`] (8 lanes) and [`Isa::Avx512`] (16 lanes) use FMA and give bit-identical
//!   results;
//! * [`Isa::Portable`] (any CPU) rounds after each multiply, and differs from them by at most
//!   1e-6 (tested).
//!
//! `REFEXP_SIMD=portable|avx2|avx512` caps the choice; unsupported requests fall back to the
//! best available path.

use std::sync::atomic::{AtomicU8, Ordering};

use crate::error::Result;
use crate::geom::BoxXywh;
use crate::nets::mlp::Mlp;
use crate::nets::{Candidate, Query, RefSets};
use crate::relation::{Relation, COUNT};

/// Calls `$f` of the path's module with its token; every path's functions are compiled from
/// the same generic bodies.
macro_rules! dispatch {
    ($isa:expr, $f:ident($($arg:expr),*)) => {
        match $isa {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => match isa::avx512::Avx512::new() {
                // SAFETY: the token exists, so the CPU has the path's features.
                Some(t) => unsafe { avx512::$f(t, $($arg),*) },
                None => portable::$f(Portable, $($arg),*),
            },
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => match isa::avx2::Avx2::new() {
                // SAFETY: as above.
                Some(t) => unsafe { avx2::$f(t, $($arg),*) },
                None => portable::$f(Portable, $($arg),*),
            },
            _ => portable::$f(Portable, $($arg),*),
        }
    };
}

/// Widest block of lanes any path uses.
pub const MAX_LANES: usize = 16;
/// Outputs computed together in the dense kernel (padded with zero weights).
const OUT_BLOCK: usize = 8;

/// The largest scene whose RPN rows and RIN scores a working memory keeps once computed
/// ([`Work`]): at most 128 x 128 x 24 bytes each, 786 KB per thread together.
pub const ROW_OBJECTS: usize = 128;

/// An instruction-set path of the kernels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Isa {
    /// Any CPU; no fused multiply-add.
    Portable,
    /// x86-64 with AVX2 and FMA, 8 lanes.
    Avx2,
    /// x86-64 with AVX-512F, 16 lanes (and FMA).
    Avx512,
}

impl Isa {
    /// Paths in preference order, best first.
    pub const ALL: [Isa; 3] = [Isa::Avx512, Isa::Avx2, Isa::Portable];

    /// The name used by `REFEXP_SIMD`.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }

    /// Parses a `REFEXP_SIMD` value.
    pub fn parse(s: &str) -> Option<Isa> {
        Isa::ALL.into_iter().find(|i| i.name() == s.trim())
    }

    /// Whether this CPU can run the path.
    pub fn supported(self) -> bool {
        match self {
            Isa::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => {
                is_x86_feature_detected!("avx512f")
                    && is_x86_feature_detected!("avx2")
                    && is_x86_feature_detected!("fma")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The paths this CPU supports, best first.
    pub fn available() -> Vec<Isa> {
        Isa::ALL.into_iter().filter(|i| i.supported()).collect()
    }

    /// The path in use: the best supported one, capped by `REFEXP_SIMD` (read once).
    pub fn current() -> Isa {
        static CHOSEN: AtomicU8 = AtomicU8::new(u8::MAX);
        let code = CHOSEN.load(Ordering::Relaxed);
        if let Some(isa) = Isa::ALL.get(code as usize) {
            return *isa;
        }
        let cap = std::env::var("REFEXP_SIMD")
            .ok()
            .and_then(|v| Isa::parse(&v))
            .unwrap_or(Isa::Avx512);
        let cap_rank = Isa::ALL.iter().position(|i| *i == cap).unwrap_or(0);
        let isa = Isa::ALL[cap_rank..]
            .iter()
            .copied()
            .find(|i| i.supported())
            .unwrap_or(Isa::Portable);
        let rank = Isa::ALL.iter().position(|i| *i == isa).unwrap_or(2);
        CHOSEN.store(rank as u8, Ordering::Relaxed);
        isa
    }

    fn checked(self) -> Isa {
        if self.supported() {
            self
        } else {
            Isa::Portable
        }
    }
}

mod body;
mod by_pair;
mod isa;
mod mirror_out;
mod net;
mod pairs;
mod simd;
mod tied;

use isa::portable::Portable;
use net::Live;
pub use net::Net;
use simd::Simd;

/// RPN and RIN prepared for batched evaluation.
#[derive(Clone, Debug)]
pub struct Engine {
    rpn: Net,
    rin: Net,
    /// Which engine a [`Work`] was prepared by: unique per [`Engine::new`] (a clone shares
    /// it, and its weights).
    id: u64,
}

/// Engines compare by their weights.
impl PartialEq for Engine {
    fn eq(&self, other: &Engine) -> bool {
        self.rpn == other.rpn && self.rin == other.rin
    }
}

/// Per-scene reference parts `R[j]` of both networks, and working memory. Reuse one per thread.
#[derive(Clone, Debug, Default)]
pub struct Work {
    /// RPN's reference parts `R[j]`, `[unit][object]`, objects padded to a multiple of
    /// [`MAX_LANES`] with zeros.
    rpn_ref_t: Vec<f32>,
    padded: usize,
    rin_ref: Vec<f32>,
    rpn_target: Vec<f32>,
    rin_target: Vec<f32>,
    lane_targets: Vec<f32>,
    scratch: Vec<f32>,
    isa: Option<Isa>,
    /// The path asked for when it was prepared (`isa` is the one it runs).
    requested: Option<Isa>,
    /// The engine it was prepared by (0: none).
    engine: u64,
    /// Whether `rin_ref` holds this scene's RIN parts (they are computed on first use).
    rin_ready: bool,
    /// Whether these boxes were asked for again after being prepared ([`Engine::ensure`]):
    /// only then are rows and scores kept (a scene seen once, the common case of a new frame
    /// per call, pays nothing for keeping them).
    again: bool,
    /// RPN's presences of subject i against every object (j = i unused), kept once computed
    /// for as long as this memory holds the scene (empty until then; only once the scene is
    /// asked for again, [`Work::again`]), as the kernel's blocks
    /// give them: `[block of LANES references][relation][lane]`. A subject's row is computed
    /// once however many calls ask for it, with the bits a fresh computation gives. Only for
    /// scenes of at most [`ROW_OBJECTS`] objects (else no rows).
    rows: Vec<Vec<f32>>,
    /// RIN's informativeness of subject i with relation r and reference j at `[j * COUNT +
    /// r]` (NaN until computed), kept as [`Work::rows`] are, for the same scenes.
    scores: Vec<Vec<f32>>,
    /// The boxes this memory was prepared for: every entry point checks them and the engine,
    /// so a stale or foreign `Work` is prepared again instead of giving wrong numbers.
    boxes: Vec<BoxXywh>,
}

impl Work {
    /// The bytes this working memory holds (docs/performance.md quotes the part that grows
    /// with the scene: 400 bytes per object with the paper's layer sizes, and the RPN rows
    /// and RIN scores kept, 24 bytes per pair each).
    pub fn bytes(&self) -> usize {
        let floats = self.rpn_ref_t.len()
            + self.rin_ref.len()
            + self.rpn_target.len()
            + self.rin_target.len()
            + self.lane_targets.len()
            + self.scratch.len();
        let rows: usize = self
            .rows
            .iter()
            .chain(&self.scores)
            .map(|r| r.capacity())
            .sum();
        (floats + rows) * std::mem::size_of::<f32>()
            + self.boxes.len() * std::mem::size_of::<BoxXywh>()
    }
}

impl Engine {
    /// Prepares RPN (8 inputs -> 6) and RIN (8 + 6 one-hot -> 1).
    pub fn new(rpn: &Mlp, rin: &Mlp) -> Result<Engine> {
        Ok(Engine {
            rpn: Net::new(rpn, 0)?,
            rin: Net::new(rin, COUNT)?,
            id: {
                static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
                NEXT.fetch_add(1, Ordering::Relaxed)
            },
        })
    }

    /// Multiply-adds per pair the kernels do for RPN and RIN: each fused first layer's
    /// width, then every later layer's, those of mirror-tied layers halved (they are computed
    /// on sums and differences).
    pub fn multiply_adds(&self) -> [usize; 2] {
        [self.rpn.multiply_adds(), self.rin.multiply_adds()]
    }

    /// Working memory for scenes of `boxes`, on the current path.
    pub fn work(&self, boxes: &[BoxXywh]) -> Work {
        self.work_on(Isa::current(), boxes)
    }

    /// Working memory for scenes of `boxes` on path `isa` (the portable one when the CPU
    /// lacks it).
    pub fn work_on(&self, isa: Isa, boxes: &[BoxXywh]) -> Work {
        let mut w = Work::default();
        self.prepare(isa, boxes, &mut w);
        w
    }

    /// Fills `w` for `boxes` on path `isa`, reusing its memory.
    pub fn prepare(&self, isa: Isa, boxes: &[BoxXywh], w: &mut Work) {
        w.requested = Some(isa);
        w.engine = self.id;
        let mut isa = isa.checked();
        // Blocks of 16 would be mostly padding: AVX2 gives the same bits with 8 lanes.
        if isa == Isa::Avx512 && boxes.len() <= 8 && Isa::Avx2.supported() {
            isa = Isa::Avx2;
        }
        w.isa = Some(isa);
        w.boxes.clear();
        w.boxes.extend_from_slice(boxes);
        let (a, b) = (self.rpn.width, self.rin.width);
        w.padded = boxes.len().div_ceil(MAX_LANES) * MAX_LANES;
        // Every value, the padding's zeros too, is written by `references` below.
        w.rpn_ref_t.resize(w.padded * a, 0.0);
        w.rin_ref.resize(boxes.len() * b, 0.0);
        w.rpn_target.resize(a, 0.0);
        w.rin_target.resize(COUNT * b, 0.0);
        w.lane_targets.resize(MAX_LANES * a.max(b), 0.0);
        let need = self.rpn.scratch_len().max(self.rin.scratch_len());
        w.scratch.resize(need, 0.0);
        w.rin_ready = false;
        w.again = false;
        w.rows.iter_mut().chain(&mut w.scores).for_each(Vec::clear);
        let rows = if boxes.len() <= ROW_OBJECTS {
            boxes.len()
        } else {
            0
        };
        w.rows.resize_with(rows, Vec::new);
        w.scores.resize_with(rows, Vec::new);
        dispatch!(isa, references(self, boxes, w));
    }

    /// `w` ready for `boxes`, on the path it was prepared for: prepared again when it was
    /// made for other boxes (never the case through [`crate::nets::Networks::with_work`],
    /// but then no caller can get numbers of another scene).
    fn ready(&self, boxes: &[BoxXywh], w: &mut Work) -> Isa {
        match w.isa {
            Some(isa) if self.holds(boxes, w) => isa,
            isa => {
                self.prepare(isa.unwrap_or_else(Isa::current), boxes, w);
                w.isa.unwrap_or(Isa::Portable)
            }
        }
    }

    /// Prepares `w` for `boxes` on path `isa` unless it already is (by this engine, for
    /// these boxes, on that path): a scene's parts are computed once, however many calls
    /// ask for them (the numbers are the same: they depend on nothing else).
    pub fn ensure(&self, isa: Isa, boxes: &[BoxXywh], w: &mut Work) {
        if w.requested == Some(isa) && self.holds(boxes, w) {
            w.again = true;
        } else {
            self.prepare(isa, boxes, w);
        }
    }

    /// Whether `w` was prepared by this engine for `boxes` (the same bits: one comparison of
    /// their bytes, which `memcmp` does a vector at a time; it runs on every kernel call, as
    /// many as 45 times in a learned `describe` at N = 100).
    fn holds(&self, boxes: &[BoxXywh], w: &Work) -> bool {
        w.isa.is_some()
            && w.engine == self.id
            && bytemuck::cast_slice::<BoxXywh, u8>(&w.boxes)
                == bytemuck::cast_slice::<BoxXywh, u8>(boxes)
    }

    /// `w` ready for RIN on `boxes` (its reference parts computed once per scene).
    fn rin_ready(&self, boxes: &[BoxXywh], w: &mut Work) -> Isa {
        let isa = self.ready(boxes, w);
        if !w.rin_ready {
            dispatch!(isa, rin_references(self, boxes, w));
        }
        isa
    }

    /// Eq. 1 for subject `q.subject`: every (r, j) with r in `q.mask` and presence above
    /// `q.threshold`, appended to `out` in order of j, then r; with their informativeness
    /// when `q.scored` (else NaN: see [`Engine::score`]). `q.subject` must index `boxes`.
    pub fn candidates(&self, boxes: &[BoxXywh], w: &mut Work, q: Query, out: &mut Vec<Candidate>) {
        debug_assert!(q.subject < boxes.len());
        if q.mask == 0 || q.subject >= boxes.len() {
            return;
        }
        let isa = if q.scored {
            self.rin_ready(boxes, w)
        } else {
            self.ready(boxes, w)
        };
        dispatch!(isa, candidates(self, boxes, w, q, out));
    }

    /// The references of [`Engine::candidates`] as sets by relation (`sets` cleared for
    /// `boxes` first; `q.scored` is not looked at). `q.subject` must index `boxes`.
    pub fn reference_sets(&self, boxes: &[BoxXywh], w: &mut Work, q: Query, sets: &mut RefSets) {
        debug_assert!(q.subject < boxes.len());
        sets.clear(boxes.len());
        if q.mask == 0 || q.subject >= boxes.len() {
            return;
        }
        let isa = self.ready(boxes, w);
        dispatch!(isa, reference_sets(self, boxes, w, q, sets));
    }

    /// Fills the informativeness of candidates of subject `i` (the same numbers `candidates`
    /// gives with `scored`). Every index must be one of `boxes`.
    pub fn score(&self, boxes: &[BoxXywh], w: &mut Work, i: usize, cands: &mut [Candidate]) {
        let n = boxes.len();
        debug_assert!(i < n && cands.iter().all(|c| c.reference < n));
        if i >= n || cands.iter().any(|c| c.reference >= n) {
            cands.iter_mut().for_each(|c| c.informativeness = f32::NAN);
            return;
        }
        let isa = self.rin_ready(boxes, w);
        dispatch!(isa, score(self, boxes, w, i, cands));
    }

    /// RPN on pairs `(a, b)` of `boxes`: `out` gets one row per pair (every index must be
    /// one of `boxes`).
    pub fn presence_of(
        &self,
        boxes: &[BoxXywh],
        w: &mut Work,
        pairs: &[(usize, usize)],
        out: &mut Vec<[f32; COUNT]>,
    ) {
        let n = boxes.len();
        debug_assert!(pairs.iter().all(|&(i, j)| i < n && j < n));
        if pairs.iter().any(|&(i, j)| i >= n || j >= n) {
            out.extend(pairs.iter().map(|_| [f32::NAN; COUNT]));
            return;
        }
        let isa = self.ready(boxes, w);
        dispatch!(isa, presence_of(self, boxes, w, pairs, out));
    }

    /// RPN on arbitrary pairs: row `k` of `out` is p(r) of `targets[k] r references[k]`.
    pub fn presence_pairs(
        &self,
        isa: Isa,
        targets: &[BoxXywh],
        references: &[BoxXywh],
        out: &mut [[f32; COUNT]],
    ) {
        let isa = isa.checked();
        dispatch!(isa, presence_pairs(self, targets, references, out));
    }

    /// RIN on arbitrary triples: `out[k]` is c of `targets[k] rels[k] references[k]`.
    pub fn informativeness_pairs(
        &self,
        isa: Isa,
        targets: &[BoxXywh],
        references: &[BoxXywh],
        rels: &[Relation],
        out: &mut [f32],
    ) {
        let isa = isa.checked();
        dispatch!(
            isa,
            informativeness_pairs(self, targets, references, rels, out)
        );
    }
}

/// One module of entry points per path: each takes the path's token and is compiled with its
/// target features, so the generic bodies inline into code that may use them.
macro_rules! path {
    ($name:ident, $token:ty $(, $feature:literal)?) => {
        mod $name {
            use super::*;

            $(#[target_feature(enable = $feature)])?
            pub fn references(s: $token, e: &Engine, boxes: &[BoxXywh], w: &mut Work) {
                body::references(s, e, boxes, w)
            }

            $(#[target_feature(enable = $feature)])?
            pub fn rin_references(s: $token, e: &Engine, boxes: &[BoxXywh], w: &mut Work) {
                body::rin_references(s, e, boxes, w)
            }

            $(#[target_feature(enable = $feature)])?
            pub fn candidates(
                s: $token,
                e: &Engine,
                boxes: &[BoxXywh],
                w: &mut Work,
                q: Query,
                out: &mut Vec<Candidate>,
            ) {
                body::candidates(s, e, boxes, w, q, out)
            }

            $(#[target_feature(enable = $feature)])?
            pub fn reference_sets(
                s: $token,
                e: &Engine,
                boxes: &[BoxXywh],
                w: &mut Work,
                q: Query,
                sets: &mut RefSets,
            ) {
                body::reference_sets(s, e, boxes, w, q, sets)
            }

            $(#[target_feature(enable = $feature)])?
            pub fn score(
                s: $token,
                e: &Engine,
                boxes: &[BoxXywh],
                w: &mut Work,
                i: usize,
                cands: &mut [Candidate],
            ) {
                body::score(s, e, boxes, w, i, cands)
            }

            $(#[target_feature(enable = $feature)])?
            pub fn presence_of(
                s: $token,
                e: &Engine,
                boxes: &[BoxXywh],
                w: &mut Work,
                pairs: &[(usize, usize)],
                out: &mut Vec<[f32; COUNT]>,
            ) {
                body::presence_of(s, e, boxes, w, pairs, out)
            }

            $(#[target_feature(enable = $feature)])?
            pub fn presence_pairs(
                s: $token,
                e: &Engine,
                targets: &[BoxXywh],
                references: &[BoxXywh],
                out: &mut [[f32; COUNT]],
            ) {
                pairs::presence_pairs(s, e, targets, references, out)
            }

            $(#[target_feature(enable = $feature)])?
            pub fn informativeness_pairs(
                s: $token,
                e: &Engine,
                targets: &[BoxXywh],
                references: &[BoxXywh],
                rels: &[Relation],
                out: &mut [f32],
            ) {
                pairs::informativeness_pairs(s, e, targets, references, rels, out)
            }
        }
    };
}

path!(portable, Portable);
#[cfg(target_arch = "x86_64")]
path!(avx2, isa::avx2::Avx2, "avx2,fma");
#[cfg(target_arch = "x86_64")]
path!(avx512, isa::avx512::Avx512, "avx512f,avx2,fma");

#[cfg(test)]
mod tests;
