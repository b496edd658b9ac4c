//! The checked speaker's table of RPN presences for its class.

use std::cell::{OnceCell, RefCell};

use crate::listen::Presences;
use crate::nets::Networks;
use crate::relation::COUNT;
use crate::scene::Scene;

/// RPN on the (member of the class, other object) pairs, computed when a listener first
/// needs them (positions need none: most targets are said without any): the target's
/// relations need its whole row, computed at once; the listeners' soft scores need a member
/// against the few objects a reference phrase means, computed for those pairs alone and kept
/// for the next phrase. Other pairs are asked of the networks. A pair's presences have the
/// same bits however they are computed (a row, a block of pairs: tested in the kernels).
pub(super) struct Cache<'a, N: Networks> {
    nets: &'a N,
    scene: &'a Scene,
    members: &'a [usize],
    rows: Vec<OnceCell<Vec<[f32; COUNT]>>>,
    /// Pairs computed one by one: member slot by object (members x objects), made when
    /// first needed.
    pairs: RefCell<Vec<Option<[f32; COUNT]>>>,
}

impl<N: Networks> Cache<'_, N> {
    /// p(r) of "o r v" when `o` is a member (and not `v`), from its row.
    pub(super) fn get(&self, o: usize, v: usize) -> Option<[f32; COUNT]> {
        let m = self.members.iter().position(|&x| x == o)?;
        if v == o {
            return None;
        }
        let row = self.rows[m].get_or_init(|| {
            let pairs: Vec<(usize, usize)> = (0..self.scene.len())
                .filter(|&x| x != o)
                .map(|x| (o, x))
                .collect();
            let mut p = Vec::with_capacity(pairs.len());
            self.nets.presences(self.scene, &pairs, &mut p);
            p
        });
        Some(row[row_at(o, v)])
    }

    /// p(r) of "o r v" when `o` is a member (and not `v`) and it is known: its row computed,
    /// or the pair; and where the pair's slot is, to keep it once computed.
    fn known(&self, table: &[Option<[f32; COUNT]>], o: usize, v: usize) -> Known {
        let Some(m) = self.members.iter().position(|&x| x == o).filter(|_| v != o) else {
            return Known::Other;
        };
        if let Some(row) = self.rows[m].get() {
            return Known::Is(row[row_at(o, v)]);
        }
        let slot = m * self.scene.len() + v;
        match table[slot] {
            Some(p) => Known::Is(p),
            None => Known::Missing(slot),
        }
    }
}

/// Where object `v` is in member `o`'s row (every object but `o`, in order).
fn row_at(o: usize, v: usize) -> usize {
    if v > o {
        v - 1
    } else {
        v
    }
}

/// A pair's presences in a [`Cache`]: known, to be computed and kept at a slot, or to be
/// computed (not a member's pair).
enum Known {
    Is([f32; COUNT]),
    Missing(usize),
    Other,
}

impl<N: Networks> Presences for Cache<'_, N> {
    fn presences(&self, scene: &Scene, pairs: &[(usize, usize)], out: &mut Vec<[f32; COUNT]>) {
        let mut table = self.pairs.borrow_mut();
        if table.is_empty() {
            table.resize(self.members.len() * scene.len(), None);
        }
        let known: Vec<Known> = pairs
            .iter()
            .map(|&(o, v)| self.known(&table, o, v))
            .collect();
        let missing: Vec<(usize, usize)> = pairs
            .iter()
            .zip(&known)
            .filter(|(_, k)| !matches!(k, Known::Is(_)))
            .map(|(p, _)| *p)
            .collect();
        let mut extra = Vec::with_capacity(missing.len());
        if !missing.is_empty() {
            self.nets.presences(scene, &missing, &mut extra);
        }
        let mut rest = extra.into_iter();
        for k in known {
            let p = match k {
                Known::Is(p) => p,
                Known::Missing(slot) => {
                    let p = rest.next().unwrap_or([0.0; COUNT]);
                    table[slot] = Some(p);
                    p
                }
                Known::Other => rest.next().unwrap_or([0.0; COUNT]),
            };
            out.push(p);
        }
    }
}

pub(super) fn cache<'a, N: Networks>(
    nets: &'a N,
    scene: &'a Scene,
    members: &'a [usize],
) -> Cache<'a, N> {
    Cache {
        nets,
        scene,
        members,
        rows: members.iter().map(|_| OnceCell::new()).collect(),
        pairs: RefCell::new(Vec::new()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::testnet::{scene, RuleNet};
    use crate::nets::{Candidate, Query};
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Presences that name their pair (`[a, b, 0, ...]`), counting the pairs computed.
    struct Tagged(AtomicUsize);

    impl Networks for Tagged {
        type Work = ();
        fn work(&self, _: &Scene) {}
        fn presence(
            &self,
            _: &mut (),
            _: &Scene,
            pairs: &[(usize, usize)],
            out: &mut Vec<[f32; COUNT]>,
        ) {
            self.0.fetch_add(pairs.len(), Ordering::Relaxed);
            out.extend(pairs.iter().map(|&(a, b)| {
                let mut p = [0.0; COUNT];
                (p[0], p[1]) = (a as f32, b as f32);
                p
            }));
        }
        fn candidates(&self, w: &mut (), s: &Scene, q: Query, out: &mut Vec<Candidate>) {
            RuleNet.candidates(w, s, q, out)
        }
        fn score(&self, w: &mut (), s: &Scene, i: usize, c: &mut [Candidate]) {
            RuleNet.score(w, s, i, c)
        }
    }

    #[test]
    fn pairs_and_rows_give_each_pair_its_own_presences_computed_once() {
        let b = [0.1, 0.1, 0.1, 0.1];
        let s = scene(&[b; 6], &["cup", "book", "cup", "cup", "plate", "book"]);
        let nets = Tagged(AtomicUsize::new(0));
        let members = s.members(s.class(0));
        let c = cache(&nets, &s, members);
        let tag = |a: usize, b: usize| [a as f32, b as f32, 0.0, 0.0, 0.0, 0.0];
        // Members' pairs, a pair twice, a pair of another class's object, a member with itself.
        let pairs = [(2, 4), (3, 1), (2, 4), (2, 1), (1, 3), (0, 5), (3, 3)];
        let want: Vec<[f32; COUNT]> = pairs.iter().map(|&(a, b)| tag(a, b)).collect();
        let mut out = Vec::new();
        c.presences(&s, &pairs, &mut out);
        assert_eq!(out, want);
        assert_eq!(nets.0.load(Ordering::Relaxed), pairs.len());
        // Asked again: the members' pairs are kept, the others computed again.
        out.clear();
        c.presences(&s, &pairs, &mut out);
        assert_eq!(out, want);
        assert_eq!(nets.0.load(Ordering::Relaxed), pairs.len() + 2);
        // A member's row: every other object, computed at once; then its pairs come from it.
        assert_eq!(c.get(0, 4), Some(tag(0, 4)));
        assert_eq!(c.get(0, 0), None);
        assert_eq!(c.get(1, 0), None);
        let before = nets.0.load(Ordering::Relaxed);
        out.clear();
        c.presences(&s, &[(0, 1), (0, 5)], &mut out);
        assert_eq!(out, vec![tag(0, 1), tag(0, 5)]);
        assert_eq!(nets.0.load(Ordering::Relaxed), before);
    }
}
